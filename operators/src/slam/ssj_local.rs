//! The EKF of the submap SLAM's current submap (see [`super::ssj`]): the vehicle's pose and
//! the point landmarks in the frame where the submap began.

use super::jcbb::Prediction;
use super::pose2::{compose, drot, observe, rot, wrap};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector2, Vector3};

/// One observed landmark: its position in the vehicle frame (forward, starboard) and the
/// covariance of that, from the detector.
#[derive(Clone, Copy, Debug)]
pub struct PointObservation {
    pub z: Vector2<f64>,
    pub r: Matrix2<f64>,
    /// The detection's own id (for the association log).
    pub id: u64,
}

/// The EKF of the current submap.
pub(crate) struct LocalMap {
    pub(crate) x: DVector<f64>,
    pub(crate) p: DMatrix<f64>,
    pub(crate) ids: Vec<u64>,
    pub(crate) travelled_m: f64,
}

impl LocalMap {
    pub(crate) fn new() -> LocalMap {
        LocalMap {
            x: DVector::zeros(3),
            p: DMatrix::zeros(3, 3),
            ids: Vec::new(),
            travelled_m: 0.0,
        }
    }

    pub(crate) fn pose(&self) -> Vector3<f64> {
        Vector3::new(self.x[0], self.x[1], self.x[2])
    }

    pub(crate) fn landmark(&self, j: usize) -> Vector2<f64> {
        Vector2::new(self.x[3 + 2 * j], self.x[4 + 2 * j])
    }

    pub(crate) fn n_landmarks(&self) -> usize {
        self.ids.len()
    }

    /// The odometry step u = (forward, starboard, Δψ) with covariance q.
    pub(crate) fn predict(&mut self, u: Vector3<f64>, q: Matrix3<f64>) {
        let (x, jp, ju) = compose(self.pose(), u);
        self.x.fixed_rows_mut::<3>(0).copy_from(&x);
        let n = self.x.len();
        let pvv = self.p.fixed_view::<3, 3>(0, 0).into_owned();
        let new_vv = jp * pvv * jp.transpose() + ju * q * ju.transpose();
        self.p.fixed_view_mut::<3, 3>(0, 0).copy_from(&new_vv);
        if n > 3 {
            let pvm = self.p.view((0, 3), (3, n - 3)).into_owned();
            let new_vm = jp * pvm;
            self.p.view_mut((0, 3), (3, n - 3)).copy_from(&new_vm);
            self.p
                .view_mut((3, 0), (n - 3, 3))
                .copy_from(&new_vm.transpose());
        }
        self.travelled_m += (u.x * u.x + u.y * u.y).sqrt();
    }

    /// The predicted observation of landmark j and its Jacobian over the whole state.
    pub(crate) fn prediction(&self, j: usize) -> Prediction {
        let n = self.x.len();
        let (z, jp, jl) = observe(self.pose(), self.landmark(j));
        let mut h = DMatrix::zeros(2, n);
        h.view_mut((0, 0), (2, 3)).copy_from(&jp);
        h.view_mut((0, 3 + 2 * j), (2, 2)).copy_from(&jl);
        Prediction {
            h: DVector::from_column_slice(z.as_slice()),
            jacobian: h,
        }
    }

    /// The EKF update with the pairs (observation, landmark index), stacked (Joseph form).
    pub(crate) fn update(&mut self, pairs: &[(PointObservation, usize)]) {
        if pairs.is_empty() {
            return;
        }
        let n = self.x.len();
        let k = pairs.len();
        let mut nu = DVector::zeros(2 * k);
        let mut h = DMatrix::zeros(2 * k, n);
        let mut r = DMatrix::zeros(2 * k, 2 * k);
        for (a, (o, j)) in pairs.iter().enumerate() {
            let pr = self.prediction(*j);
            nu.rows_mut(2 * a, 2)
                .copy_from(&(DVector::from_column_slice(o.z.as_slice()) - &pr.h));
            h.view_mut((2 * a, 0), (2, n)).copy_from(&pr.jacobian);
            r.view_mut((2 * a, 2 * a), (2, 2)).copy_from(&o.r);
        }
        ekf_update(&mut self.x, &mut self.p, &nu, &h, &r);
        self.x[2] = wrap(self.x[2]);
    }

    /// A new landmark from an observation: l = t + R(ψ) z, its covariance and its
    /// cross-covariance with the state through the vehicle pose.
    pub(crate) fn add(&mut self, o: &PointObservation, id: u64) {
        let p = self.pose();
        let r = rot(p.z);
        let l = Vector2::new(p.x, p.y) + r * o.z;
        let mut gv = DMatrix::zeros(2, 3);
        gv[(0, 0)] = 1.0;
        gv[(1, 1)] = 1.0;
        let dz = drot(p.z) * o.z;
        gv[(0, 2)] = dz.x;
        gv[(1, 2)] = dz.y;
        let n = self.x.len();
        let mut x = DVector::zeros(n + 2);
        x.rows_mut(0, n).copy_from(&self.x);
        x[n] = l.x;
        x[n + 1] = l.y;
        let mut pn = DMatrix::zeros(n + 2, n + 2);
        pn.view_mut((0, 0), (n, n)).copy_from(&self.p);
        let p_v_all = self.p.view((0, 0), (3, n)).into_owned();
        let cross = &gv * p_v_all; // 2 × n
        pn.view_mut((n, 0), (2, n)).copy_from(&cross);
        pn.view_mut((0, n), (n, 2)).copy_from(&cross.transpose());
        let pvv = self.p.view((0, 0), (3, 3)).into_owned();
        let ll = &gv * pvv * gv.transpose() + r * o.r * r.transpose();
        pn.view_mut((n, n), (2, 2)).copy_from(&ll);
        self.x = x;
        self.p = pn;
        self.ids.push(id);
    }
}

/// x ← x + K ν, P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ, K = P Hᵀ (H P Hᵀ + R)⁻¹.
pub fn ekf_update(
    x: &mut DVector<f64>,
    p: &mut DMatrix<f64>,
    nu: &DVector<f64>,
    h: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> bool {
    let s = h * &*p * h.transpose() + r;
    let Some(ch) = s.cholesky() else {
        return false;
    };
    let pht = &*p * h.transpose();
    let k = ch.solve(&pht.transpose()).transpose();
    *x += &k * nu;
    let i_kh = DMatrix::identity(p.nrows(), p.nrows()) - &k * h;
    *p = &i_kh * &*p * i_kh.transpose() + &k * r * k.transpose();
    // Keep it symmetric against rounding.
    *p = (&*p + p.transpose()) * 0.5;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known-answer EKF update: one landmark, the vehicle at rest, an observation 0.2 m off
    /// with equal variances on both sides: the estimate moves halfway.
    #[test]
    fn an_update_with_equal_variances_moves_halfway() {
        let mut m = LocalMap::new();
        let o = PointObservation {
            z: Vector2::new(10.0, 0.0),
            r: Matrix2::identity(),
            id: 0,
        };
        m.add(&o, 0);
        // Vehicle certain, landmark variance 1 (from R): a second observation with variance 1
        // at 10.2 moves the landmark to 10.1 and halves its variance.
        let o2 = PointObservation {
            z: Vector2::new(10.2, 0.0),
            r: Matrix2::identity(),
            id: 1,
        };
        m.update(&[(o2, 0)]);
        assert!((m.landmark(0).x - 10.1).abs() < 1e-12);
        assert!((m.p[(3, 3)] - 0.5).abs() < 1e-12);
    }
}
