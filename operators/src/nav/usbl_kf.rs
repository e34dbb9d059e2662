//! The pier ROV's position estimate of *Underwater feature extraction and pillar mapping*,
//! Section II-B: two linear Kalman filters, position x_P = [ẋ ẏ x y]ᵀ and orientation
//! x_O = [ψ̇ θ̇ γ̇ ψ θ γ]ᵀ (eq. 10), with USBL and compass updates shifted by a bias that
//! the sonar's (ICP) corrections move (eqs. 19-34).
//!
//! Misprints and gaps resolved:
//! - Eq. 11 puts σ²_ψ₀ in x_O,0's heading slot: a state holds the heading ψ₀ (the first
//!   compass reading), its variance belongs in P_O,0 (eq. 12).
//! - Eq. 12's P_P,0 = [0₂ₓ₂] is not 4×4: it is 0₄ₓ₄ (at rest at the origin of L).
//! - Eq. 15's ω_P drives only the positions, so the velocity states would never change: the
//!   process noise is the discrete white-acceleration one, G·σ²·Gᵀ with G = [dt; dt²/2] per
//!   axis (the same for the orientation's rates, eq. 16).
//! - Eq. 23, H_USBL, is missing: it picks the positions, [0 0 1 0; 0 0 0 1] (eq. 30 sets
//!   H_SP = H_USBL, which fixes what it must be).
//! - Eqs. 31-32 swap the names: H_βO (eq. 33) has the position filter's four columns and
//!   H_βP (eq. 34) the orientation filter's six. The position bias takes the matrix of eq. 33,
//!   the yaw bias that of eq. 34, whatever their names.
//! - Eq. 25's translation column reads (tx, tx): the second is ty. The sonar measurement here
//!   is the corrected pose itself (x', y', θ') of eqs. 26-27.
//! - The compass reports roll and pitch as well as heading; when it does, they update θ and γ
//!   the way eq. 24 updates ψ (the paper's H_C picks ψ alone, leaving θ and γ unobserved).

use super::dr_ekf::wrap;
use nalgebra::{SMatrix, SVector};

/// Noise settings (1σ): white acceleration of the position and the attitude, and the
/// compass's and the sonar's measurement noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    pub accel_m_s2: f64,
    pub angular_accel_rad_s2: f64,
    pub compass_rad: f64,
    pub tilt_rad: f64,
    pub sonar_m: f64,
    pub sonar_rad: f64,
    /// σ_ψ₀, σ_θ₀, σ_γ₀ of eq. 12.
    pub initial_attitude_rad: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub struct UsblKf {
    pub xp: SVector<f64, 4>,
    pub pp: SMatrix<f64, 4, 4>,
    pub xo: SVector<f64, 6>,
    pub po: SMatrix<f64, 6, 6>,
    /// β_P and β_O of eq. 19.
    pub bias_p: [f64; 2],
    pub bias_o: f64,
    pub noise: Noise,
}

fn kalman<const N: usize, const M: usize>(
    x: &mut SVector<f64, N>,
    p: &mut SMatrix<f64, N, N>,
    y: SVector<f64, M>,
    h: SMatrix<f64, M, N>,
    r: SMatrix<f64, M, M>,
) -> bool {
    let s = h * *p * h.transpose() + r;
    let Some(si) = s.try_inverse() else {
        return false;
    };
    let k = *p * h.transpose() * si;
    *x += k * y;
    let ikh = SMatrix::<f64, N, N>::identity() - k * h;
    *p = ikh * *p * ikh.transpose() + k * r * k.transpose();
    true
}

/// H_USBL = H_SP (eqs. 23, 30).
fn h_position() -> SMatrix<f64, 2, 4> {
    let mut h = SMatrix::<f64, 2, 4>::zeros();
    h[(0, 2)] = 1.0;
    h[(1, 3)] = 1.0;
    h
}

impl UsblKf {
    /// Eqs. 11-12: at `start` (north, east), at rest, heading ψ₀.
    pub fn new(start: [f64; 2], psi0: f64, noise: Noise) -> UsblKf {
        let mut xo = SVector::<f64, 6>::zeros();
        xo[3] = wrap(psi0);
        let mut po = SMatrix::<f64, 6, 6>::zeros();
        for k in 0..3 {
            po[(3 + k, 3 + k)] = noise.initial_attitude_rad[k].powi(2);
        }
        UsblKf {
            xp: SVector::<f64, 4>::new(0.0, 0.0, start[0], start[1]),
            pp: SMatrix::<f64, 4, 4>::zeros(),
            xo,
            po,
            bias_p: [0.0, 0.0],
            bias_o: 0.0,
            noise,
        }
    }

    /// Eqs. 13-18 over `dt` seconds.
    pub fn predict(&mut self, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let (g1, g2) = (dt, dt * dt / 2.0);
        let mut ap = SMatrix::<f64, 4, 4>::identity();
        ap[(2, 0)] = dt;
        ap[(3, 1)] = dt;
        let mut gp = SMatrix::<f64, 4, 2>::zeros();
        gp[(0, 0)] = g1;
        gp[(1, 1)] = g1;
        gp[(2, 0)] = g2;
        gp[(3, 1)] = g2;
        let qa = self.noise.accel_m_s2.powi(2);
        self.xp = ap * self.xp;
        self.pp = ap * self.pp * ap.transpose() + gp * gp.transpose() * qa;
        let mut ao = SMatrix::<f64, 6, 6>::identity();
        let mut go = SMatrix::<f64, 6, 3>::zeros();
        for k in 0..3 {
            ao[(3 + k, k)] = dt;
            go[(k, k)] = g1;
            go[(3 + k, k)] = g2;
        }
        let qo = self.noise.angular_accel_rad_s2.powi(2);
        self.xo = ao * self.xo;
        self.xo[3] = wrap(self.xo[3]);
        self.po = ao * self.po * ao.transpose() + go * go.transpose() * qo;
    }

    /// Eq. 21: a USBL fix (north, east) with its 1σ, shifted by the bias.
    pub fn update_usbl(&mut self, z: [f64; 2], sigma_m: f64) -> bool {
        let h = h_position();
        let zb = SVector::<f64, 2>::new(z[0] + self.bias_p[0], z[1] + self.bias_p[1]);
        let y = zb - h * self.xp;
        let r = SMatrix::<f64, 2, 2>::identity() * sigma_m.powi(2);
        kalman(&mut self.xp, &mut self.pp, y, h, r)
    }

    /// Eqs. 22 and 24: the compass heading (shifted by the yaw bias), and roll and pitch
    /// where the compass gives them.
    pub fn update_compass(&mut self, psi: f64, tilt: Option<[f64; 2]>) -> bool {
        let n = self.noise;
        let mut h1 = SMatrix::<f64, 1, 6>::zeros();
        h1[(0, 3)] = 1.0;
        let y = SVector::<f64, 1>::new(wrap(psi + self.bias_o - self.xo[3]));
        let r = SMatrix::<f64, 1, 1>::new(n.compass_rad.powi(2));
        let mut ok = kalman(&mut self.xo, &mut self.po, y, h1, r);
        if let Some([pitch, roll]) = tilt {
            let mut h2 = SMatrix::<f64, 2, 6>::zeros();
            h2[(0, 4)] = 1.0;
            h2[(1, 5)] = 1.0;
            let y = SVector::<f64, 2>::new(pitch - self.xo[4], roll - self.xo[5]);
            let r = SMatrix::<f64, 2, 2>::identity() * n.tilt_rad.powi(2);
            ok &= kalman(&mut self.xo, &mut self.po, y, h2, r);
        }
        self.xo[3] = wrap(self.xo[3]);
        ok
    }

    /// Eqs. 26-34: the sonar's corrected pose (north, east, heading) updates both filters
    /// (H_SP = H_USBL, H_SO = H_C), and what the update moved goes into the biases, so the
    /// next USBL and compass readings agree with the sonar's frame.
    pub fn update_sonar(&mut self, pose: [f64; 3]) -> bool {
        let n = self.noise;
        let before_p = self.xp;
        let before_o = self.xo;
        let h = h_position();
        let y = SVector::<f64, 2>::new(pose[0] - self.xp[2], pose[1] - self.xp[3]);
        let r = SMatrix::<f64, 2, 2>::identity() * n.sonar_m.powi(2);
        let mut ok = kalman(&mut self.xp, &mut self.pp, y, h, r);
        let mut h1 = SMatrix::<f64, 1, 6>::zeros();
        h1[(0, 3)] = 1.0;
        let y = SVector::<f64, 1>::new(wrap(pose[2] - self.xo[3]));
        let r = SMatrix::<f64, 1, 1>::new(n.sonar_rad.powi(2));
        ok &= kalman(&mut self.xo, &mut self.po, y, h1, r);
        self.xo[3] = wrap(self.xo[3]);
        // Eq. 31 with eq. 33's matrix (the positions of x_P), eq. 32 with eq. 34's (ψ).
        self.bias_p[0] += self.xp[2] - before_p[2];
        self.bias_p[1] += self.xp[3] - before_p[3];
        self.bias_o = wrap(self.bias_o + wrap(self.xo[3] - before_o[3]));
        ok
    }

    /// (north, east, heading rad) now.
    pub fn pose(&self) -> [f64; 3] {
        [self.xp[2], self.xp[3], self.xo[3]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise() -> Noise {
        Noise {
            accel_m_s2: 0.05,
            angular_accel_rad_s2: 0.01,
            compass_rad: 0.02,
            tilt_rad: 0.02,
            sonar_m: 0.1,
            sonar_rad: 0.01,
            initial_attitude_rad: [0.05; 3],
        }
    }

    #[test]
    fn a_usbl_fix_pulls_the_position_by_the_kalman_gain() {
        let mut f = UsblKf::new([0.0, 0.0], 0.0, noise());
        f.pp[(2, 2)] = 1.0;
        f.pp[(3, 3)] = 1.0;
        f.update_usbl([2.0, -2.0], 1.0);
        // P = R = 1: half way.
        assert!((f.xp[2] - 1.0).abs() < 1e-12 && (f.xp[3] + 1.0).abs() < 1e-12);
        assert!((f.pp[(2, 2)] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_sonar_correction_moves_the_bias_so_later_fixes_agree_with_it() {
        let mut f = UsblKf::new([0.0, 0.0], 0.0, noise());
        f.pp[(2, 2)] = 1.0;
        f.pp[(3, 3)] = 1.0;
        f.update_sonar([1.0, 0.0, 0.0]);
        let moved = f.xp[2];
        assert!(moved > 0.95, "{moved}");
        assert!((f.bias_p[0] - moved).abs() < 1e-12);
        // A fix at the old place now means the corrected one: the state stays.
        f.update_usbl([0.0, 0.0], 0.5);
        assert!((f.xp[2] - moved).abs() < 1e-9, "{}", f.xp[2]);
    }

    #[test]
    fn constant_velocity_is_learnt_from_fixes() {
        let mut f = UsblKf::new([0.0, 0.0], 0.0, noise());
        for k in 1..=200 {
            f.predict(1.0);
            f.update_usbl([0.1 * k as f64, 0.0], 0.2);
        }
        assert!((f.xp[0] - 0.1).abs() < 0.01, "{}", f.xp[0]);
        assert!((f.xp[2] - 20.0).abs() < 0.2);
    }
}
