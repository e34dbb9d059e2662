//! The marina ROV's dead reckoning of *Underwater feature extraction and pillar mapping*,
//! Section II-A (after Ribas et al.): a constant-velocity EKF on
//! x = [x y z ψ u v w r]ᵀ (eq. 1; x north, y east, z depth, ψ heading clockwise from north,
//! u v w body velocities forward, starboard, down, r the yaw rate) with DVL and compass
//! updates.
//!
//! Misprints resolved:
//! - Eq. 3's P₀ is printed with a last block row 0₃ₓ₃ 0₄ₓ₁ 0₄ₓ₄, which is not 8×8: it is
//!   0₄ₓ₃ 0₄ₓ₁ 0₄ₓ₄, so P₀ holds σ²_ψ₀ alone.
//! - Eq. 6 lists the DVL's measurement as [u v w r]ᵀ, while eq. 8's H picks u, v, w and z, and
//!   the text says the DVL "provides velocity and depth measurements". A DVL measures no yaw
//!   rate: the fourth component is the depth z, eq. 8 as printed.
//! - Eq. 9's H_C has seven columns for an eight-state filter: it is [0 0 0 1 0 0 0 0].
//! - The compass innovation is wrapped to (−π, π] (the paper does not say; without it a
//!   heading crossing north would be pulled the long way round).

use nalgebra::{SMatrix, SVector};
use std::f64::consts::{PI, TAU};

pub type State = SVector<f64, 8>;
pub type Cov = SMatrix<f64, 8, 8>;

/// Wraps an angle to (−π, π].
pub fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

/// Noise settings: the acceleration noise s of eq. 4 (1σ, m/s² and rad/s²) and the
/// measurement noise (1σ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    pub accel_m_s2: [f64; 3],
    pub yaw_accel_rad_s2: f64,
    pub dvl_m_s: f64,
    pub depth_m: f64,
    pub compass_rad: f64,
    /// σ_ψ₀ of eq. 3.
    pub initial_heading_rad: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct DrEkf {
    pub x: State,
    pub p: Cov,
    pub noise: Noise,
}

impl DrEkf {
    /// Eqs. 2-3: at `start` (north, east) with heading ψ₀ from the first compass reading, at
    /// rest; only the heading is uncertain.
    pub fn new(start: [f64; 2], psi0: f64, noise: Noise) -> DrEkf {
        let mut x = State::zeros();
        x[0] = start[0];
        x[1] = start[1];
        x[3] = wrap(psi0);
        let mut p = Cov::zeros();
        p[(3, 3)] = noise.initial_heading_rad.powi(2);
        DrEkf { x, p, noise }
    }

    /// Eqs. 4-5 over `t` seconds.
    pub fn predict(&mut self, t: f64) {
        if t <= 0.0 {
            return;
        }
        let x = self.x;
        let (s, c) = x[3].sin_cos();
        let (u, v) = (x[4], x[5]);
        let mut n = x;
        // Eq. 4 with s = 0 (the noise's mean).
        n[0] = x[0] + u * t * c - v * t * s;
        n[1] = x[1] + u * t * s + v * t * c;
        n[2] = x[2] + x[6] * t;
        n[3] = wrap(x[3] + x[7] * t);
        let mut fx = Cov::identity();
        fx[(0, 3)] = -u * t * s - v * t * c;
        fx[(0, 4)] = t * c;
        fx[(0, 5)] = -t * s;
        fx[(1, 3)] = u * t * c - v * t * s;
        fx[(1, 4)] = t * s;
        fx[(1, 5)] = t * c;
        fx[(2, 6)] = t;
        fx[(3, 7)] = t;
        let h = t * t / 2.0;
        let mut fs = SMatrix::<f64, 8, 4>::zeros();
        fs[(0, 0)] = h * c;
        fs[(0, 1)] = -h * s;
        fs[(1, 0)] = h * s;
        fs[(1, 1)] = h * c;
        fs[(2, 2)] = h;
        fs[(3, 3)] = h;
        for k in 0..4 {
            fs[(4 + k, k)] = t;
        }
        let a = self.noise.accel_m_s2;
        let q = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::<f64, 4>::new(
            a[0] * a[0],
            a[1] * a[1],
            a[2] * a[2],
            self.noise.yaw_accel_rad_s2.powi(2),
        ));
        self.x = n;
        // Eq. 5.
        self.p = fx * self.p * fx.transpose() + fs * q * fs.transpose();
    }

    /// The standard Kalman update with measurement z = Hx + w, w ~ N(0, R); `angle` marks
    /// the rows whose innovation is an angle.
    fn update<const M: usize>(
        &mut self,
        z: SVector<f64, M>,
        h: SMatrix<f64, M, 8>,
        r: SMatrix<f64, M, M>,
        angle: [bool; M],
    ) -> bool {
        let mut y = z - h * self.x;
        for (k, a) in angle.iter().enumerate() {
            if *a {
                y[k] = wrap(y[k]);
            }
        }
        let s = h * self.p * h.transpose() + r;
        let Some(si) = s.try_inverse() else {
            return false;
        };
        let k = self.p * h.transpose() * si;
        self.x += k * y;
        self.x[3] = wrap(self.x[3]);
        // Joseph form: stays symmetric and positive.
        let ikh = Cov::identity() - k * h;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        true
    }

    /// Eqs. 6-8: DVL body velocities (u, v, w) and the depth.
    pub fn update_dvl(&mut self, uvw: [f64; 3], depth: f64) -> bool {
        let z = SVector::<f64, 4>::new(uvw[0], uvw[1], uvw[2], depth);
        let mut h = SMatrix::<f64, 4, 8>::zeros();
        h[(0, 4)] = 1.0;
        h[(1, 5)] = 1.0;
        h[(2, 6)] = 1.0;
        h[(3, 2)] = 1.0;
        let (sv, sd) = (self.noise.dvl_m_s.powi(2), self.noise.depth_m.powi(2));
        let r = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::<f64, 4>::new(sv, sv, sv, sd));
        self.update(z, h, r, [false; 4])
    }

    /// Eqs. 6-7 and 9: the compass heading, radians.
    pub fn update_compass(&mut self, psi: f64) -> bool {
        let mut h = SMatrix::<f64, 1, 8>::zeros();
        h[(0, 3)] = 1.0;
        let r = SMatrix::<f64, 1, 1>::new(self.noise.compass_rad.powi(2));
        self.update(SVector::<f64, 1>::new(psi), h, r, [true])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise() -> Noise {
        Noise {
            accel_m_s2: [0.05; 3],
            yaw_accel_rad_s2: 0.01,
            dvl_m_s: 0.02,
            depth_m: 0.05,
            compass_rad: 0.02,
            initial_heading_rad: 0.05,
        }
    }

    #[test]
    fn the_prediction_moves_along_the_heading_and_grows_the_covariance() {
        let mut f = DrEkf::new([0.0, 0.0], PI / 2.0, noise());
        f.x[4] = 1.0; // 1 m/s forward, heading east
        f.x[5] = 0.5; // 0.5 m/s to starboard: south
        f.predict(2.0);
        assert!((f.x[0] + 1.0).abs() < 1e-12 && (f.x[1] - 2.0).abs() < 1e-12);
        // The heading's uncertainty moves into the position across the track.
        assert!(f.p[(0, 0)] > 0.0 && f.p[(1, 1)] > 0.0);
        assert!(f.p[(4, 4)] > 0.0 && (f.p - f.p.transpose()).abs().max() < 1e-12);
    }

    #[test]
    fn a_dvl_update_is_the_known_answer_of_a_scalar_kalman_gain() {
        let mut f = DrEkf::new([0.0, 0.0], 0.0, noise());
        f.p[(4, 4)] = 0.03f64.powi(2);
        f.update_dvl([1.0, 0.0, 0.0], 0.0);
        // Independent states: u = P/(P+R) · 1 with P = 0.03², R = 0.02².
        let k = 0.0009 / (0.0009 + 0.0004);
        assert!((f.x[4] - k).abs() < 1e-12, "{}", f.x[4]);
        assert!((f.p[(4, 4)] - (1.0 - k) * 0.0009).abs() < 1e-12);
        // The depth row picks z (eq. 8): P_zz was 0, so the depth stays.
        assert_eq!(f.x[2], 0.0);
    }

    #[test]
    fn the_compass_update_takes_the_short_way_round_north() {
        let mut f = DrEkf::new([0.0, 0.0], 359f64.to_radians(), noise());
        f.update_compass(1f64.to_radians());
        let deg = f.x[3].to_degrees().rem_euclid(360.0);
        assert!(!(2.0..358.0).contains(&deg), "{deg}");
    }
}
