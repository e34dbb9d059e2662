//! The observation model of FastSLAM (see [`super::fastslam`]): a wall point's noise in
//! range and bearing, and one landmark's EKF update by a point (eq. 4).

use super::config::FastSlamConfig;
use super::landmark_map::{Cov2, Landmark};
use nalgebra::{Matrix2, Vector2};
use std::f64::consts::PI;

/// A range-bearing point, relative to the vehicle (bearing clockwise from the heading).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointObs {
    pub range_m: f64,
    pub bearing_rad: f64,
    /// How long before the update's time the point was seen, s.
    pub age_s: f64,
}

/// An angle wrapped into (−π, π].
pub fn wrap(a: f64) -> f64 {
    let mut a = (a + PI).rem_euclid(2.0 * PI) - PI;
    if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

/// The noise of one observed point in (range, bearing) and the log likelihood given to a
/// point that starts a landmark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointNoise {
    pub cov: Cov2,
    pub new_log_lik: f64,
}

/// G A Gᵀ for a 2×2 G and symmetric A, exactly symmetric (the upper triangle, as computed,
/// mirrored).
pub fn congruence(g: Matrix2<f64>, a: Cov2) -> Cov2 {
    let mut c = g * a * g.transpose();
    c.fill_lower_triangle_with_upper_triangle();
    c
}

/// The observation noise R of each point of a group (eq. 4's δ).
///
/// A wall point is not a point object: the sonar steps `Δθ` between beams, so each point
/// stands for the piece of wall between its neighbours, and where along that piece the next
/// revolution's beam lands is not known. So R is the range and bearing noise plus a
/// variance along the wall, `(f · spacing)²` on the wall's tangent, the tangent and the
/// spacing taken from the point's neighbours in the group (half the distance between them;
/// one neighbour at the ends; a lone point uses `range · step`). Without this term, the point
/// landmarks on a wall sampled every 1-3 m penalise the true pose for the along-wall offset
/// of its samples as much as a wrong pose, and the filter prefers to stay where its map was
/// made.
pub fn observation_noise(points: &[PointObs], c: &FastSlamConfig) -> Vec<PointNoise> {
    let xy: Vec<[f64; 2]> = points
        .iter()
        .map(|z| {
            [
                z.range_m * z.bearing_rad.cos(),
                z.range_m * z.bearing_rad.sin(),
            ]
        })
        .collect();
    let (sr2, sb2) = (c.range_sigma_m.powi(2), c.bearing_sigma_rad().powi(2));
    (0..points.len())
        .map(|i| {
            let z = points[i];
            let r = z.range_m.max(1e-3);
            let (prev, next) = (i.checked_sub(1).map(|k| xy[k]), xy.get(i + 1).copied());
            let (t, spacing) = match (prev, next) {
                (Some(p), Some(q)) => ([q[0] - p[0], q[1] - p[1]], 0.5),
                (Some(p), None) => ([xy[i][0] - p[0], xy[i][1] - p[1]], 1.0),
                (None, Some(q)) => ([q[0] - xy[i][0], q[1] - xy[i][1]], 1.0),
                (None, None) => {
                    let (cb, sb) = (z.bearing_rad.cos(), z.bearing_rad.sin());
                    ([-sb * r * c.step_rad(), cb * r * c.step_rad()], 1.0)
                }
            };
            let len = (t[0] * t[0] + t[1] * t[1]).sqrt();
            let sigma_t = c.footprint_fraction * spacing * len;
            // The tangent in (range, bearing): J t with J = ∂(r, θ)/∂(x, y) at the point.
            let (cb, sb) = (z.bearing_rad.cos(), z.bearing_rad.sin());
            let jt = if len > 0.0 {
                let u = [t[0] / len, t[1] / len];
                [cb * u[0] + sb * u[1], (-sb * u[0] + cb * u[1]) / r]
            } else {
                [0.0, 0.0]
            };
            let s2 = sigma_t * sigma_t;
            let b = s2 * jt[0] * jt[1];
            let cov = Cov2::new(sr2 + s2 * jt[0] * jt[0], b, b, sb2 + s2 * jt[1] * jt[1]);
            // The likelihood of an innovation on the gate's edge (Mahalanobis² = gate_chi2)
            // for a landmark as uncertain as the point itself: new landmarks are neither
            // free nor forbidden.
            let det2 = 4.0 * cov.determinant().max(1e-300);
            let new_log_lik = -0.5 * c.gate_chi2 - 0.5 * (4.0 * PI * PI * det2).ln();
            PointNoise { cov, new_log_lik }
        })
        .collect()
}

/// One landmark's EKF update by an observed point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EkfUpdate {
    pub mean: [f64; 2],
    pub cov: Cov2,
    pub log_lik: f64,
}

/// The EKF update of landmark `lm` by point `z` seen from `pose` with noise `r`, or None when
/// the innovation's squared Mahalanobis distance exceeds `gate_chi2`.
pub fn ekf_update(
    lm: &Landmark,
    pose: [f64; 3],
    z: &PointObs,
    r: &PointNoise,
    gate_chi2: f64,
) -> Option<EkfUpdate> {
    let [n, e, psi] = pose;
    let (dn, de) = (lm.mean[0] - n, lm.mean[1] - e);
    let q = (dn * dn + de * de).max(1e-12);
    let rr = q.sqrt();
    // eq. (4): predicted range and bearing, and the Jacobian H of
    // h(θ) = (√q, atan2(de, dn) − ψ) with respect to the landmark.
    let zb = wrap(de.atan2(dn) - psi);
    let h = Matrix2::new(dn / rr, de / rr, -de / q, dn / q);
    let pc = lm.cov.matrix();
    let hp = h * pc;
    // S = H P Hᵀ + R, its upper triangle mirrored (exactly symmetric).
    let mut s = hp * h.transpose() + r.cov;
    s.fill_lower_triangle_with_upper_triangle();
    let det = s.determinant().max(1e-300);
    // S⁻¹ by the adjugate, with the determinant kept off zero (where `try_inverse` fails).
    let si = Matrix2::new(s[(1, 1)], -s[(0, 1)], -s[(1, 0)], s[(0, 0)]) / det;
    let nu = Vector2::new(z.range_m - rr, wrap(z.bearing_rad - zb));
    let maha = nu.dot(&(si * nu));
    if maha > gate_chi2 {
        return None;
    }
    // K = P Hᵀ S⁻¹ = (HP)ᵀ S⁻¹.
    let k = hp.transpose() * si;
    // x ← x + K ν, each row's terms added to the mean in turn.
    let mean = [
        lm.mean[0] + k[(0, 0)] * nu[0] + k[(0, 1)] * nu[1],
        lm.mean[1] + k[(1, 0)] * nu[0] + k[(1, 1)] * nu[1],
    ];
    // P ← P − K H P, kept exactly symmetric.
    let khp = k * hp;
    let cov = pc - (khp + khp.transpose()) * 0.5;
    // The importance weight: the innovation's Gaussian likelihood.
    let log_lik = -0.5 * maha - 0.5 * (4.0 * PI * PI * det).ln();
    Some(EkfUpdate { mean, cov, log_lik })
}
