//! FastSLAM 1.0 on point landmarks, as *Sonar-based FastSLAM in an Underwater Environment Using
//! Walls as Features* uses it (Section III, after Montemerlo et al. and Tim Bailey's
//! implementation):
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
//! - landmark maps shared between particles copy-on-write (`Arc`), in tiles that are shared
//!   on their own and serve as the spatial index of the nearest-landmark search
//!   ([`super::landmark_map`]); a seeded generator, so a run is reproducible.
//!
//! Where this departs from the textbook filter, and why (each measured on the simulator's
//! harbour, 2000 particles, SVM-classified walls; docs/pipelines/msis-fastslam.md has the figures):
//!
//! 1. **Motion.** eq. (3)'s pose random walk ([`Motion::RandomWalk`]) has zero mean, so the
//!    filter can follow a vehicle moving steadily at 0.3 m/s only by selecting, at every
//!    update, the particles that happened to step forward; it lags, and the heading noise
//!    it needs for the turns rotates the early map. The default [`Motion::Velocity`] puts
//!    the random walk on the surge speed and turn rate instead: still no odometry, and the
//!    velocity is estimated from the walls alone. It also lets each point of a group be
//!    taken from the pose of its own time (the motion during a revolution).
//! 2. **Wall points.** A point is a sample of a wall, not an object: R gets a variance along
//!    the wall's local tangent ([`observation_noise`]); otherwise the fixed 6° beam pattern
//!    makes the stationary hypothesis fit each revolution best.
//! 3. **Correlated points.** A group's log likelihood is tempered by n^(−τ)
//!    ([`FastSlamConfig::tempering`], in [`super::config`]): with the product over 5-25 points the effective
//!    sample size fell to 1-10 of 2000 at each update and the filter degenerated.
//!
//! Association: the nearest landmark within `gate_m` (through the tiles), accepted when
//! the innovation's squared Mahalanobis distance is at most `gate_chi2`; otherwise the point
//! starts a landmark and scores the likelihood of an innovation on the gate's edge.
//!
//! Frames: north-east, heading clockwise from north, bearings clockwise from the heading.

pub use super::config::{FastSlamConfig, Motion};
pub use super::landmark_map::{Cov2, Landmark, LandmarkRef, Map, PackedCov, TILE_MIN_M};
use super::observation::{congruence, wrap};
pub use super::observation::{ekf_update, observation_noise, EkfUpdate, PointNoise, PointObs};
use crate::rng::Rng;
use std::sync::Arc;

/// One hypothesis: pose (north, east, heading rad), log weight, and its map.
#[derive(Clone, Debug)]
pub struct Particle {
    pub pose: [f64; 3],
    /// Surge speed (m/s) and turn rate (rad/s): zero under the random walk.
    pub vel: [f64; 2],
    pub log_w: f64,
    pub map: Arc<Map>,
}

/// The filter.
pub struct FastSlam {
    pub config: FastSlamConfig,
    pub particles: Vec<Particle>,
    rng: Rng,
    pub resamplings: u64,
    /// The effective sample size before the last update's resampling.
    pub last_n_eff: f64,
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

/// The pose `age_s` seconds before `pose` at surge speed and turn rate `vel`.
fn back(pose: [f64; 3], vel: [f64; 2], age_s: f64) -> [f64; 3] {
    if age_s == 0.0 || vel == [0.0; 2] {
        return pose;
    }
    let psi_mid = pose[2] - 0.5 * vel[1] * age_s;
    [
        pose[0] - vel[0] * age_s * psi_mid.cos(),
        pose[1] - vel[0] * age_s * psi_mid.sin(),
        pose[2] - vel[1] * age_s,
    ]
}

impl FastSlam {
    /// All particles at `pose`, with empty maps.
    pub fn new(config: FastSlamConfig, pose: [f64; 3]) -> Self {
        let map = Arc::new(Map::new(config.gate_m.max(TILE_MIN_M)));
        let n = config.particles.max(1);
        FastSlam {
            particles: (0..n)
                .map(|_| Particle {
                    pose,
                    vel: [0.0; 2],
                    log_w: -(n as f64).ln(),
                    map: map.clone(),
                })
                .collect(),
            rng: Rng::new(config.seed),
            config,
            resamplings: 0,
            last_n_eff: n as f64,
        }
    }

    /// A copy of the filter in its current state (maps shared until written), to run
    /// alternatives from one state.
    pub fn clone_filter(&self) -> FastSlam {
        FastSlam {
            config: self.config.clone(),
            particles: self.particles.clone(),
            rng: self.rng.clone(),
            resamplings: self.resamplings,
            last_n_eff: self.last_n_eff,
        }
    }

    /// All particles at `pose`, sharing a prior map (localisation against known walls).
    pub fn with_map(config: FastSlamConfig, pose: [f64; 3], landmarks: Vec<Landmark>) -> Self {
        let mut f = FastSlam::new(config, pose);
        let mut map = Map::new(f.config.gate_m.max(TILE_MIN_M));
        for lm in landmarks {
            map.add(lm);
        }
        let map = Arc::new(map);
        for p in &mut f.particles {
            p.map = map.clone();
        }
        f
    }

    /// eq. (3): every pose moves by a random step of the size the vehicle could have made
    /// in `dt_s`.
    pub fn predict(&mut self, dt_s: f64) {
        let c = &self.config;
        if c.motion == Motion::Velocity {
            let (su, sw) = (c.accel_m_s2 * dt_s, c.yaw_accel_rad_s2() * dt_s);
            let s_xy = c.drift_m_s * dt_s;
            for p in &mut self.particles {
                p.vel[0] =
                    (p.vel[0] + su * self.rng.normal()).clamp(-c.max_speed_m_s, c.max_speed_m_s);
                p.vel[1] = (p.vel[1] + sw * self.rng.normal())
                    .clamp(-c.max_turn_rad_s(), c.max_turn_rad_s());
                let psi_mid = p.pose[2] + 0.5 * p.vel[1] * dt_s;
                p.pose[0] += p.vel[0] * dt_s * psi_mid.cos() + s_xy * self.rng.normal();
                p.pose[1] += p.vel[0] * dt_s * psi_mid.sin() + s_xy * self.rng.normal();
                p.pose[2] = wrap(p.pose[2] + p.vel[1] * dt_s);
            }
            return;
        }
        let s_xy = c.max_speed_m_s * dt_s;
        let s_psi = c.max_turn_rad_s() * dt_s;
        for p in &mut self.particles {
            p.pose[0] += s_xy * self.rng.normal();
            p.pose[1] += s_xy * self.rng.normal();
            p.pose[2] = wrap(p.pose[2] + s_psi * self.rng.normal());
        }
    }

    /// Observes a group of points (one wall's cloud, in scan order) and resamples if needed.
    pub fn observe(&mut self, points: &[PointObs]) {
        let c = self.config.clone();
        let noise = observation_noise(points, &c);
        let temper = (points.len().max(1) as f64).powf(-c.tempering);
        for p in &mut self.particles {
            let map = Arc::make_mut(&mut p.map);
            let mut log_w = 0.0;
            for (z, r) in points.iter().zip(&noise) {
                // The pose when the point was seen, back along the particle's own motion.
                let [n, e, psi] = back(p.pose, p.vel, z.age_s);
                let a = psi + z.bearing_rad;
                let w = [n + z.range_m * a.cos(), e + z.range_m * a.sin()];
                let near = if c.linear_search {
                    map.nearest_linear(w, c.gate_m)
                } else {
                    map.nearest(w, c.gate_m)
                };
                let update = near.and_then(|id| {
                    let lm = map.get(id);
                    ekf_update(lm, [n, e, psi], z, r, c.gate_chi2).map(|u| (id, lm.hits, u))
                });
                match update {
                    Some((id, hits, u)) => {
                        log_w += u.log_lik;
                        map.set(
                            id,
                            Landmark {
                                mean: u.mean,
                                cov: u.cov.into(),
                                hits: hits + 1,
                            },
                        );
                    }
                    None => {
                        // A new landmark at the observed point, its covariance the
                        // observation noise carried through the inverse model: G R Gᵀ.
                        let (ca, sa) = (a.cos(), a.sin());
                        let rr = z.range_m;
                        let g = nalgebra::Matrix2::new(ca, -rr * sa, sa, rr * ca);
                        map.add(Landmark {
                            mean: w,
                            cov: congruence(g, r.cov).into(),
                            hits: 1,
                        });
                        log_w += r.new_log_lik;
                    }
                }
            }
            p.log_w += temper * log_w;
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
        self.last_n_eff = n_eff;
        if n_eff < self.config.resample_fraction * n as f64 {
            let picks = stratified_resample(&w, &mut self.rng);
            let old = std::mem::take(&mut self.particles);
            self.particles = picks
                .into_iter()
                .map(|i| Particle {
                    pose: old[i].pose,
                    vel: old[i].vel,
                    log_w: -(n as f64).ln(),
                    map: old[i].map.clone(), // shared until written
                })
                .collect();
            self.resamplings += 1;
        }
    }

    /// The weighted mean pose and the covariance of (north, east).
    pub fn mean_pose(&self) -> ([f64; 3], Cov2) {
        let w = self.weights();
        let (mut n, mut e, mut s, mut c) = (0.0, 0.0, 0.0, 0.0);
        for (p, wi) in self.particles.iter().zip(&w) {
            n += wi * p.pose[0];
            e += wi * p.pose[1];
            s += wi * p.pose[2].sin();
            c += wi * p.pose[2].cos();
        }
        let (mut a, mut b, mut d) = (0.0, 0.0, 0.0);
        for (p, wi) in self.particles.iter().zip(&w) {
            let (dn, de) = (p.pose[0] - n, p.pose[1] - e);
            a += wi * dn * dn;
            b += wi * dn * de;
            d += wi * de * de;
        }
        ([n, e, s.atan2(c)], Cov2::new(a, b, b, d))
    }

    /// The particle of largest weight; among equals (all of them, just after a
    /// resampling) the one nearest the weighted mean.
    pub fn best(&self) -> &Particle {
        let (mean, _) = self.mean_pose();
        let d2 = |p: &Particle| (p.pose[0] - mean[0]).powi(2) + (p.pose[1] - mean[1]).powi(2);
        let top = self
            .particles
            .iter()
            .map(|p| p.log_w)
            .fold(f64::NEG_INFINITY, f64::max);
        self.particles
            .iter()
            .filter(|p| p.log_w >= top - 1e-9)
            .min_by(|a, b| d2(a).total_cmp(&d2(b)))
            .unwrap_or(&self.particles[0])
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

    fn walls() -> [Vec<[f64; 2]>; 2] {
        // Points along two walls of a corner, each in scan order: the north wall at n = 20
        // and the east wall at e = 15.
        let k = -20..=20;
        [
            k.clone().map(|k| [20.0, k as f64 * 0.75]).collect(),
            k.map(|k| [k as f64 * 0.75, 15.0]).collect(),
        ]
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
                    age_s: 0.0,
                })
            })
            .collect()
    }

    fn run(seed: u64) -> Vec<[f64; 3]> {
        run_with(seed, Motion::Velocity)
    }

    fn run_with(seed: u64, motion: Motion) -> Vec<[f64; 3]> {
        let cfg = FastSlamConfig {
            particles: 200,
            motion,
            seed,
            ..FastSlamConfig::default()
        };
        // The vehicle moves along its heading (north-north-east), as a vehicle does.
        let heading = 0.1f64.atan2(0.25);
        let mut slam = FastSlam::new(cfg, [0.0, 0.0, heading]);
        let world = walls();
        let mut rng = Rng::new(seed + 100);
        let mut out = Vec::new();
        for t in 0..40 {
            let truth = [0.25 * t as f64, 0.1 * t as f64, heading];
            // One group per wall, as the chain sends them.
            for (k, wall) in world.iter().enumerate() {
                slam.predict(0.5 * k as f64 + 0.5);
                slam.observe(&observe_from(truth, wall, &mut rng));
            }
            let w: f64 = slam.weights().iter().sum();
            assert!((w - 1.0).abs() < 1e-9, "weights sum to {w}");
            out.push(slam.mean_pose().0);
        }
        out
    }

    #[test]
    fn the_filter_follows_a_vehicle_past_a_corner_without_odometry() {
        for motion in [Motion::Velocity, Motion::RandomWalk] {
            follows(motion);
        }
    }

    fn follows(motion: Motion) {
        let path = run_with(7, motion);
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
        println!("{motion:?}: mean position error {mean:.2} m, largest {worst:.2} m");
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
    fn a_known_map_localises_from_the_first_update() {
        // Every wall point a landmark known to 10 cm; the filter starts 1 m off.
        let cov = Cov2::identity() * 0.01;
        let known: Vec<Landmark> = walls()
            .concat()
            .into_iter()
            .map(|mean| Landmark {
                mean,
                cov: cov.into(),
                hits: 50,
            })
            .collect();
        let heading = 0.1f64.atan2(0.25);
        let config = FastSlamConfig {
            particles: 300,
            motion: Motion::RandomWalk,
            seed: 3,
            ..FastSlamConfig::default()
        };
        let mut slam = FastSlam::with_map(config, [1.0, -0.5, heading], known);
        let mut rng = Rng::new(4);
        let truth = [0.0, 0.0, heading];
        let start = slam.particles[0].map.len();
        for _ in 0..5 {
            slam.predict(1.0);
            for wall in walls() {
                slam.observe(&observe_from(truth, &wall, &mut rng));
            }
        }
        let (m, _) = slam.mean_pose();
        let err = (m[0] - truth[0]).hypot(m[1] - truth[1]);
        assert!(err < 0.3, "error {err:.2} m after 5 updates, at {m:?}");
        assert_eq!(start, 82);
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
            age_s: 0.0,
        }]);
        assert!(slam.particles.iter().all(|p| p.map.len() == 1));
        let m = slam.particles[0].map.landmarks().next().unwrap();
        assert!((m.mean[0] - 5.0).abs() < 1e-12 && m.mean[1].abs() < 1e-12);
        // Range noise along north; across the beam, bearing noise (r·σ_b) and the piece of
        // wall a lone point stands for (half of r·Δθ, the sonar's step).
        let [a, _, d] = m.cov.upper();
        assert!((a - 0.09).abs() < 1e-12);
        let across = (5.0 * 1.5f64.to_radians()).powi(2) + (0.5 * 5.0 * 6f64.to_radians()).powi(2);
        assert!((d - across).abs() < 1e-12, "{d} vs {across}");
    }
}
