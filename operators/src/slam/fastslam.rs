//! FastSLAM 1.0 on point landmarks, as 002_3bd69f195c20e491.txt uses it (Section III, after
//! Montemerlo et al. and Tim Bailey's implementation):
//!
//! - eq. (2): the path posterior as particles, each with its own map of landmarks, one 2-D EKF
//!   per landmark;
//! - eq. (3): motion s_t = s_{t−1} + ε, a random walk whose covariance comes from the largest
//!   speed (and turn rate) the vehicle may have over the time step: no odometry;
//! - eq. (4): range-bearing point observations z = h(s, θ) + δ;
//! - nearest-neighbour data association within a distance gate, not mutually exclusive (many
//!   points of one wall may update one landmark); a new landmark where nothing is near;
//! - importance weights in the log domain, normalised by log-sum-exp; stratified resampling
//!   when the effective sample size falls below a fraction of the particles;
//! - landmark maps shared between particles copy-on-write (`Arc`), each with a grid index for
//!   the nearest-landmark search; a seeded generator, so a run is reproducible.
//!
//! Frames: north-east, heading clockwise from north, bearings clockwise from the heading.

use crate::sim::rng::Rng;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::Arc;

/// A 2×2 symmetric matrix [[a, b], [b, d]].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sym2 {
    pub a: f64,
    pub b: f64,
    pub d: f64,
}

impl Sym2 {
    fn det(&self) -> f64 {
        self.a * self.d - self.b * self.b
    }
}

/// A landmark's EKF: mean (north, east) and covariance; how often it was observed.
#[derive(Clone, Debug, PartialEq)]
pub struct Landmark {
    pub mean: [f64; 2],
    pub cov: Sym2,
    pub hits: u32,
}

/// A particle's map with a grid index (cells of the association gate) for the nearest search.
#[derive(Clone, Debug, Default)]
pub struct Map {
    pub landmarks: Vec<Landmark>,
    cell_m: f64,
    index: HashMap<(i64, i64), Vec<u32>>,
}

impl Map {
    fn new(cell_m: f64) -> Self {
        Map {
            landmarks: Vec::new(),
            cell_m,
            index: HashMap::new(),
        }
    }

    fn cell(&self, p: [f64; 2]) -> (i64, i64) {
        (
            (p[0] / self.cell_m).floor() as i64,
            (p[1] / self.cell_m).floor() as i64,
        )
    }

    /// The landmark nearest `p` within `gate` metres.
    pub fn nearest(&self, p: [f64; 2], gate: f64) -> Option<usize> {
        let (ci, cj) = self.cell(p);
        let mut best = None;
        let mut best_d2 = gate * gate;
        for di in -1..=1 {
            for dj in -1..=1 {
                let Some(ids) = self.index.get(&(ci + di, cj + dj)) else {
                    continue;
                };
                for &id in ids {
                    let m = self.landmarks[id as usize].mean;
                    let d2 = (m[0] - p[0]).powi(2) + (m[1] - p[1]).powi(2);
                    if d2 <= best_d2 {
                        best_d2 = d2;
                        best = Some(id as usize);
                    }
                }
            }
        }
        best
    }

    fn add(&mut self, lm: Landmark) {
        let id = self.landmarks.len() as u32;
        let c = self.cell(lm.mean);
        self.index.entry(c).or_default().push(id);
        self.landmarks.push(lm);
    }

    fn set_mean(&mut self, id: usize, mean: [f64; 2]) {
        let (old, new) = (self.cell(self.landmarks[id].mean), self.cell(mean));
        if old != new {
            if let Some(v) = self.index.get_mut(&old) {
                v.retain(|&k| k as usize != id);
            }
            self.index.entry(new).or_default().push(id as u32);
        }
        self.landmarks[id].mean = mean;
    }
}

/// One hypothesis: pose (north, east, heading rad), log weight, and its map.
#[derive(Clone, Debug)]
pub struct Particle {
    pub pose: [f64; 3],
    pub log_w: f64,
    pub map: Arc<Map>,
}

/// Parameters; the defaults are the paper's where it gives them (2000 particles).
#[derive(Clone, Debug, PartialEq)]
pub struct FastSlamConfig {
    pub particles: usize,
    /// Largest speed over ground, m/s: the motion noise is this times the time step.
    pub max_speed_m_s: f64,
    /// Largest turn rate, rad/s (heading noise per step).
    pub max_turn_rad_s: f64,
    /// Range and bearing noise of an observed point (1σ).
    pub range_sigma_m: f64,
    pub bearing_sigma_rad: f64,
    /// Association gate: a point farther than this from every landmark makes a new one.
    pub gate_m: f64,
    /// Resample when N_eff falls below this fraction of the particles.
    pub resample_fraction: f64,
    pub seed: u64,
}

impl Default for FastSlamConfig {
    fn default() -> Self {
        FastSlamConfig {
            particles: 2000,
            max_speed_m_s: 0.5,
            max_turn_rad_s: 0.05,
            range_sigma_m: 0.3,
            bearing_sigma_rad: 1.5f64.to_radians(),
            gate_m: 1.5,
            resample_fraction: 0.5,
            seed: 1,
        }
    }
}

/// A range-bearing point, relative to the vehicle (bearing clockwise from the heading).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointObs {
    pub range_m: f64,
    pub bearing_rad: f64,
}

/// The filter.
pub struct FastSlam {
    pub config: FastSlamConfig,
    pub particles: Vec<Particle>,
    rng: Rng,
    pub resamplings: u64,
}

/// log Σ exp(xᵢ), stable for very negative values.
pub fn log_sum_exp(x: &[f64]) -> f64 {
    let m = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + x.iter().map(|v| (v - m).exp()).sum::<f64>().ln()
}

/// Stratified resampling: one uniform draw in each of n equal strata of the cumulative
/// weights. Returns the chosen index for each new particle.
pub fn stratified_resample(weights: &[f64], rng: &mut Rng) -> Vec<usize> {
    let n = weights.len();
    let mut out = Vec::with_capacity(n);
    let mut cum = 0.0;
    let mut i = 0;
    let total: f64 = weights.iter().sum();
    for k in 0..n {
        let u = (k as f64 + rng.uniform()) / n as f64 * total;
        while i + 1 < n && cum + weights[i] < u {
            cum += weights[i];
            i += 1;
        }
        out.push(i);
    }
    out
}

fn wrap(a: f64) -> f64 {
    let mut a = (a + PI).rem_euclid(2.0 * PI) - PI;
    if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

impl FastSlam {
    /// All particles at `pose`, with empty maps.
    pub fn new(config: FastSlamConfig, pose: [f64; 3]) -> Self {
        let map = Arc::new(Map::new(config.gate_m.max(0.1)));
        let n = config.particles.max(1);
        FastSlam {
            particles: (0..n)
                .map(|_| Particle {
                    pose,
                    log_w: -(n as f64).ln(),
                    map: map.clone(),
                })
                .collect(),
            rng: Rng::new(config.seed),
            config,
            resamplings: 0,
        }
    }

    /// eq. (3): every pose moves by a random step of the size the vehicle could have made
    /// in `dt_s`.
    pub fn predict(&mut self, dt_s: f64) {
        let s_xy = self.config.max_speed_m_s * dt_s;
        let s_psi = self.config.max_turn_rad_s * dt_s;
        for p in &mut self.particles {
            p.pose[0] += s_xy * self.rng.normal();
            p.pose[1] += s_xy * self.rng.normal();
            p.pose[2] = wrap(p.pose[2] + s_psi * self.rng.normal());
        }
    }

    /// Observes a group of points (one wall's cloud) and resamples if needed.
    pub fn observe(&mut self, points: &[PointObs]) {
        let c = self.config.clone();
        let (sr2, sb2) = (c.range_sigma_m.powi(2), c.bearing_sigma_rad.powi(2));
        // The weight of a point that starts a landmark: the likelihood of an innovation at
        // the gate's edge, so new landmarks are neither free nor forbidden.
        let new_log_lik = -0.5 * (c.gate_m * c.gate_m / sr2) - (2.0 * PI * c.range_sigma_m).ln();
        for p in &mut self.particles {
            let map = Arc::make_mut(&mut p.map);
            let [n, e, psi] = p.pose;
            for z in points {
                let a = psi + z.bearing_rad;
                let w = [n + z.range_m * a.cos(), e + z.range_m * a.sin()];
                match map.nearest(w, c.gate_m) {
                    Some(id) => {
                        let lm = &map.landmarks[id];
                        let (dn, de) = (lm.mean[0] - n, lm.mean[1] - e);
                        let q = dn * dn + de * de;
                        let r = q.sqrt().max(1e-6);
                        // eq. (4): predicted range and bearing, and the Jacobian H of
                        // h(θ) = (√q, atan2(de, dn) − ψ) with respect to the landmark.
                        let zr = r;
                        let zb = wrap(de.atan2(dn) - psi);
                        let h = [[dn / r, de / r], [-de / q, dn / q]];
                        let pc = lm.cov;
                        // HP (2×2) and S = H P Hᵀ + R.
                        let hp = [
                            [
                                h[0][0] * pc.a + h[0][1] * pc.b,
                                h[0][0] * pc.b + h[0][1] * pc.d,
                            ],
                            [
                                h[1][0] * pc.a + h[1][1] * pc.b,
                                h[1][0] * pc.b + h[1][1] * pc.d,
                            ],
                        ];
                        let s = Sym2 {
                            a: hp[0][0] * h[0][0] + hp[0][1] * h[0][1] + sr2,
                            b: hp[0][0] * h[1][0] + hp[0][1] * h[1][1],
                            d: hp[1][0] * h[1][0] + hp[1][1] * h[1][1] + sb2,
                        };
                        let det = s.det().max(1e-300);
                        let si = Sym2 {
                            a: s.d / det,
                            b: -s.b / det,
                            d: s.a / det,
                        };
                        let nu = [z.range_m - zr, wrap(z.bearing_rad - zb)];
                        // K = P Hᵀ S⁻¹ = (HP)ᵀ S⁻¹.
                        let k = [
                            [
                                hp[0][0] * si.a + hp[1][0] * si.b,
                                hp[0][0] * si.b + hp[1][0] * si.d,
                            ],
                            [
                                hp[0][1] * si.a + hp[1][1] * si.b,
                                hp[0][1] * si.b + hp[1][1] * si.d,
                            ],
                        ];
                        let mean = [
                            lm.mean[0] + k[0][0] * nu[0] + k[0][1] * nu[1],
                            lm.mean[1] + k[1][0] * nu[0] + k[1][1] * nu[1],
                        ];
                        // P ← P − K H P (kept symmetric).
                        let kh_p = [
                            [
                                k[0][0] * hp[0][0] + k[0][1] * hp[1][0],
                                k[0][0] * hp[0][1] + k[0][1] * hp[1][1],
                            ],
                            [
                                k[1][0] * hp[0][0] + k[1][1] * hp[1][0],
                                k[1][0] * hp[0][1] + k[1][1] * hp[1][1],
                            ],
                        ];
                        let cov = Sym2 {
                            a: pc.a - kh_p[0][0],
                            b: pc.b - 0.5 * (kh_p[0][1] + kh_p[1][0]),
                            d: pc.d - kh_p[1][1],
                        };
                        let maha = nu[0] * (si.a * nu[0] + si.b * nu[1])
                            + nu[1] * (si.b * nu[0] + si.d * nu[1]);
                        p.log_w += -0.5 * maha - 0.5 * (4.0 * PI * PI * det).ln();
                        let lm = &mut map.landmarks[id];
                        lm.cov = cov;
                        lm.hits += 1;
                        map.set_mean(id, mean);
                    }
                    None => {
                        // A new landmark at the observed point, its covariance the
                        // observation noise carried through the inverse model: G R Gᵀ.
                        let (ca, sa) = (a.cos(), a.sin());
                        let rr = z.range_m;
                        let g = [[ca, -rr * sa], [sa, rr * ca]];
                        let cov = Sym2 {
                            a: g[0][0] * g[0][0] * sr2 + g[0][1] * g[0][1] * sb2,
                            b: g[0][0] * g[1][0] * sr2 + g[0][1] * g[1][1] * sb2,
                            d: g[1][0] * g[1][0] * sr2 + g[1][1] * g[1][1] * sb2,
                        };
                        map.add(Landmark {
                            mean: w,
                            cov,
                            hits: 1,
                        });
                        p.log_w += new_log_lik;
                    }
                }
            }
        }
        self.normalise_and_resample();
    }

    /// Normalised weights (they sum to one).
    pub fn weights(&self) -> Vec<f64> {
        let logs: Vec<f64> = self.particles.iter().map(|p| p.log_w).collect();
        let z = log_sum_exp(&logs);
        logs.iter().map(|l| (l - z).exp()).collect()
    }

    /// The effective sample size 1 / Σ wᵢ².
    pub fn n_eff(&self) -> f64 {
        1.0 / self.weights().iter().map(|w| w * w).sum::<f64>()
    }

    fn normalise_and_resample(&mut self) {
        let w = self.weights();
        for (p, wi) in self.particles.iter_mut().zip(&w) {
            p.log_w = wi.ln();
        }
        let n = self.particles.len();
        let n_eff = 1.0 / w.iter().map(|x| x * x).sum::<f64>();
        if n_eff < self.config.resample_fraction * n as f64 {
            let picks = stratified_resample(&w, &mut self.rng);
            let old = std::mem::take(&mut self.particles);
            self.particles = picks
                .into_iter()
                .map(|i| Particle {
                    pose: old[i].pose,
                    log_w: -(n as f64).ln(),
                    map: old[i].map.clone(), // shared until written
                })
                .collect();
            self.resamplings += 1;
        }
    }

    /// The weighted mean pose and the covariance of (north, east).
    pub fn mean_pose(&self) -> ([f64; 3], Sym2) {
        let w = self.weights();
        let (mut n, mut e, mut s, mut c) = (0.0, 0.0, 0.0, 0.0);
        for (p, wi) in self.particles.iter().zip(&w) {
            n += wi * p.pose[0];
            e += wi * p.pose[1];
            s += wi * p.pose[2].sin();
            c += wi * p.pose[2].cos();
        }
        let mut cov = Sym2 {
            a: 0.0,
            b: 0.0,
            d: 0.0,
        };
        for (p, wi) in self.particles.iter().zip(&w) {
            let (dn, de) = (p.pose[0] - n, p.pose[1] - e);
            cov.a += wi * dn * dn;
            cov.b += wi * dn * de;
            cov.d += wi * de * de;
        }
        ([n, e, s.atan2(c)], cov)
    }

    /// The particle of largest weight.
    pub fn best(&self) -> &Particle {
        let mut best = &self.particles[0];
        for p in &self.particles {
            if p.log_w > best.log_w {
                best = p;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sum_exp_is_stable() {
        assert!((log_sum_exp(&[0.0, 0.0]) - 2f64.ln()).abs() < 1e-15);
        let v = log_sum_exp(&[-1000.0, -1000.0]);
        assert!((v - (-1000.0 + 2f64.ln())).abs() < 1e-12);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY]), f64::NEG_INFINITY);
    }

    #[test]
    fn stratified_resampling_follows_the_weights() {
        let mut rng = Rng::new(3);
        let picks = stratified_resample(&[0.5, 0.0, 0.5, 0.0], &mut rng);
        assert_eq!(picks.iter().filter(|&&i| i == 0).count(), 2);
        assert_eq!(picks.iter().filter(|&&i| i == 2).count(), 2);
        let picks = stratified_resample(&[0.0, 1.0, 0.0], &mut rng);
        assert_eq!(picks, [1, 1, 1]);
        // Each stratum holds one draw: counts stay within one of n·w.
        let many: Vec<f64> = (0..1000)
            .map(|k| if k % 4 == 0 { 3.0 } else { 1.0 })
            .collect();
        let picks = stratified_resample(&many, &mut rng);
        let heavy = picks.iter().filter(|&&i| i % 4 == 0).count();
        assert!((heavy as i64 - 500).abs() <= 1, "{heavy}");
    }

    fn walls() -> Vec<[f64; 2]> {
        // Points along two walls of a corner: north wall at n = 20 and east wall at e = 15.
        let mut v = Vec::new();
        for k in -20..=20 {
            v.push([20.0, k as f64 * 0.75]);
            v.push([k as f64 * 0.75, 15.0]);
        }
        v
    }

    fn observe_from(pose: [f64; 3], world: &[[f64; 2]], rng: &mut Rng) -> Vec<PointObs> {
        world
            .iter()
            .filter_map(|w| {
                let (dn, de) = (w[0] - pose[0], w[1] - pose[1]);
                let r = (dn * dn + de * de).sqrt();
                (r < 30.0).then(|| PointObs {
                    range_m: r + 0.1 * rng.normal(),
                    bearing_rad: wrap(de.atan2(dn) - pose[2]) + 0.01 * rng.normal(),
                })
            })
            .collect()
    }

    fn run(seed: u64) -> Vec<[f64; 3]> {
        let cfg = FastSlamConfig {
            particles: 200,
            seed,
            ..FastSlamConfig::default()
        };
        let mut slam = FastSlam::new(cfg, [0.0, 0.0, 0.0]);
        let world = walls();
        let mut rng = Rng::new(seed + 100);
        let mut out = Vec::new();
        for t in 0..40 {
            let truth = [0.25 * t as f64, 0.1 * t as f64, 0.0];
            slam.predict(1.0);
            slam.observe(&observe_from(truth, &world, &mut rng));
            let w: f64 = slam.weights().iter().sum();
            assert!((w - 1.0).abs() < 1e-9, "weights sum to {w}");
            out.push(slam.mean_pose().0);
        }
        out
    }

    #[test]
    fn the_filter_follows_a_vehicle_past_a_corner_without_odometry() {
        let path = run(7);
        let errors: Vec<f64> = path
            .iter()
            .enumerate()
            .map(|(t, p)| {
                let truth = [0.25 * t as f64, 0.1 * t as f64];
                ((p[0] - truth[0]).powi(2) + (p[1] - truth[1]).powi(2)).sqrt()
            })
            .collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let worst = errors.iter().copied().fold(0.0, f64::max);
        // Without the walls the estimate would stay where it started while the vehicle
        // moves 10.8 m; with them it follows.
        println!("mean position error {mean:.2} m, largest {worst:.2} m");
        assert!(mean < 0.6, "mean position error {mean:.2} m: {errors:.2?}");
        assert!(
            worst < 1.5,
            "largest position error {worst:.2} m: {errors:.2?}"
        );
        assert!(errors[39] < 1.5, "final error {:.2} m", errors[39]);
    }

    #[test]
    fn the_same_seed_gives_the_same_trajectory() {
        assert_eq!(run(11), run(11));
        assert_ne!(run(11), run(12));
    }

    #[test]
    fn maps_are_shared_until_written() {
        let mut slam = FastSlam::new(
            FastSlamConfig {
                particles: 8,
                ..FastSlamConfig::default()
            },
            [0.0; 3],
        );
        let first = Arc::as_ptr(&slam.particles[0].map);
        assert!(slam.particles.iter().all(|p| Arc::as_ptr(&p.map) == first));
        slam.observe(&[PointObs {
            range_m: 5.0,
            bearing_rad: 0.0,
        }]);
        assert!(slam.particles.iter().all(|p| p.map.landmarks.len() == 1));
        let m = &slam.particles[0].map.landmarks[0];
        assert!((m.mean[0] - 5.0).abs() < 1e-12 && m.mean[1].abs() < 1e-12);
        // Range noise along north, bearing noise (r·σ_b) along east.
        assert!((m.cov.a - 0.09).abs() < 1e-12);
        assert!((m.cov.d - (5.0 * 1.5f64.to_radians()).powi(2)).abs() < 1e-12);
    }
}
