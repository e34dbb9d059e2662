//! Poses in the plane for the submap SLAM: (north, east, heading ψ clockwise from north,
//! radians), composed as p ⊕ q = (t_p + R(ψ_p) t_q, ψ_p + ψ_q), R(ψ) turning the body
//! (forward, starboard) into (north, east); the inverse composition and the observation of a
//! point, each with its Jacobians.

use nalgebra::{DMatrix, Matrix2, Matrix3, Vector2, Vector3};

/// R(ψ): body (forward, starboard) to (north, east).
pub fn rot(psi: f64) -> Matrix2<f64> {
    let (s, c) = psi.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// ∂R(ψ)/∂ψ.
pub fn drot(psi: f64) -> Matrix2<f64> {
    let (s, c) = psi.sin_cos();
    Matrix2::new(-s, -c, c, -s)
}

pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

/// p ⊕ q and its Jacobians with respect to p and q (3 × 3 each).
pub fn compose(p: Vector3<f64>, q: Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let r = rot(p.z);
    let t = r * Vector2::new(q.x, q.y);
    let dt = drot(p.z) * Vector2::new(q.x, q.y);
    let out = Vector3::new(p.x + t.x, p.y + t.y, wrap(p.z + q.z));
    let jp = Matrix3::new(1.0, 0.0, dt.x, 0.0, 1.0, dt.y, 0.0, 0.0, 1.0);
    let mut jq = Matrix3::identity();
    jq.fixed_view_mut::<2, 2>(0, 0).copy_from(&r);
    (out, jp, jq)
}

/// p⁻¹ ⊕ q (q seen from p) and its Jacobians with respect to p and q.
pub fn between(p: Vector3<f64>, q: Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let rt = rot(p.z).transpose();
    let d = Vector2::new(q.x - p.x, q.y - p.y);
    let t = rt * d;
    let dt = drot(p.z).transpose() * d;
    let out = Vector3::new(t.x, t.y, wrap(q.z - p.z));
    let mut jp = Matrix3::zeros();
    jp.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-rt));
    jp[(0, 2)] = dt.x;
    jp[(1, 2)] = dt.y;
    jp[(2, 2)] = -1.0;
    let mut jq = Matrix3::identity();
    jq.fixed_view_mut::<2, 2>(0, 0).copy_from(&rt);
    (out, jp, jq)
}

/// A point l seen from pose p: R(ψ)ᵀ (l − t), with its Jacobians (2 × 3 wrt p, 2 × 2 wrt l).
pub fn observe(p: Vector3<f64>, l: Vector2<f64>) -> (Vector2<f64>, DMatrix<f64>, Matrix2<f64>) {
    let rt = rot(p.z).transpose();
    let d = l - Vector2::new(p.x, p.y);
    let z = rt * d;
    let dpsi = drot(p.z).transpose() * d;
    let mut jp = DMatrix::zeros(2, 3);
    jp.view_mut((0, 0), (2, 2)).copy_from(&(-rt));
    jp[(0, 2)] = dpsi.x;
    jp[(1, 2)] = dpsi.y;
    (z, jp, rt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composing_with_the_inverse_gives_the_identity() {
        let p = Vector3::new(3.0, -2.0, 0.7);
        let q = Vector3::new(-1.0, 4.0, -2.0);
        let (pq, _, _) = compose(p, q);
        let (back, _, _) = between(p, pq);
        assert!((back - q).norm() < 1e-12, "{back} vs {q}");
    }

    #[test]
    fn the_jacobians_match_finite_differences() {
        let p = Vector3::new(3.0, -2.0, 0.7);
        let q = Vector3::new(-1.0, 4.0, -0.2);
        let eps = 1e-6;
        let (_, jp, jq) = between(p, q);
        for c in 0..3 {
            let mut d = Vector3::zeros();
            d[c] = eps;
            let (a, _, _) = between(p + d, q);
            let (b, _, _) = between(p - d, q);
            let num = (a - b) / (2.0 * eps);
            assert!((num - jp.column(c)).norm() < 1e-6, "∂/∂p{c}");
            let (a, _, _) = between(p, q + d);
            let (b, _, _) = between(p, q - d);
            let num = (a - b) / (2.0 * eps);
            assert!((num - jq.column(c)).norm() < 1e-6, "∂/∂q{c}");
        }
        let l = Vector2::new(5.0, 1.0);
        let (_, jo, _) = observe(p, l);
        for c in 0..3 {
            let mut d = Vector3::zeros();
            d[c] = eps;
            let num = (observe(p + d, l).0 - observe(p - d, l).0) / (2.0 * eps);
            assert!((num - jo.column(c)).norm() < 1e-6);
        }
    }

    /// A landmark dead ahead of a vehicle heading east lies east of it.
    #[test]
    fn a_point_ahead_of_a_vehicle_heading_east_lies_east() {
        let p = Vector3::new(10.0, 0.0, std::f64::consts::FRAC_PI_2);
        let (z, _, _) = observe(p, Vector2::new(10.0, 5.0));
        assert!((z - Vector2::new(5.0, 0.0)).norm() < 1e-12, "{z}");
    }
}
