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
//! Where this departs from the textbook filter, and why (each measured on the simulator's
//! harbour, 2000 particles, SVM-classified walls; the README has the figures):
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
//!    ([`FastSlamConfig::tempering`]): with the product over 5-25 points the effective
//!    sample size fell to 1-10 of 2000 at each update and the filter degenerated.
//!
//! Association: the nearest landmark within `gate_m` (through the grid index), accepted when
//! the innovation's squared Mahalanobis distance is at most `gate_chi2`; otherwise the point
//! starts a landmark and scores the likelihood of an innovation on the gate's edge.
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

/// A hasher for tile keys: one multiply per word (the default SipHash was a fifth of the
/// filter's time, in the nearest-landmark search's nine tile lookups per point).
#[derive(Clone, Copy, Debug, Default)]
pub struct TileHasher(u64);

impl std::hash::Hasher for TileHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    fn write_i32(&mut self, v: i32) {
        self.write_u64(v as u32 as u64);
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

type Tiles = HashMap<(i32, i32), Arc<Vec<Landmark>>, std::hash::BuildHasherDefault<TileHasher>>;

/// Where a landmark is in a [`Map`]: its tile and its place in the tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LandmarkRef {
    tile: (i32, i32),
    index: u32,
}

/// A particle's map: landmarks in square tiles at least as wide as the association gate, each
/// tile shared copy-on-write (`Arc`) on its own. The tiles are the spatial index (the nearest
/// landmark within the gate lies in the point's tile or one of its 8 neighbours), and a
/// particle that changes a few landmarks copies only their tiles: copying a whole map after
/// each resampling would cost every particle O(landmarks) per update.
#[derive(Clone, Debug, Default)]
pub struct Map {
    tile_m: f64,
    tiles: Tiles,
    len: usize,
}

impl Map {
    /// An empty map with tiles `tile_m` wide (at least the association gate).
    pub fn new(tile_m: f64) -> Self {
        Map {
            tile_m,
            tiles: Tiles::default(),
            len: 0,
        }
    }

    fn tile(&self, p: [f64; 2]) -> (i32, i32) {
        let t = |x: f64| (x / self.tile_m).floor().clamp(-1e9, 1e9) as i32;
        (t(p[0]), t(p[1]))
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Every landmark (in no particular order).
    pub fn landmarks(&self) -> impl Iterator<Item = &Landmark> {
        self.tiles.values().flat_map(|t| t.iter())
    }

    pub fn get(&self, r: LandmarkRef) -> &Landmark {
        &self.tiles[&r.tile][r.index as usize]
    }

    /// The landmark nearest `p` within `gate` metres (`gate` at most the tile width).
    pub fn nearest(&self, p: [f64; 2], gate: f64) -> Option<LandmarkRef> {
        let (ci, cj) = self.tile(p);
        let mut best = None;
        let mut best_d2 = gate * gate;
        for di in -1..=1 {
            for dj in -1..=1 {
                let key = (ci + di, cj + dj);
                let Some(tile) = self.tiles.get(&key) else {
                    continue;
                };
                for (k, lm) in tile.iter().enumerate() {
                    let d2 = (lm.mean[0] - p[0]).powi(2) + (lm.mean[1] - p[1]).powi(2);
                    if d2 <= best_d2 {
                        best_d2 = d2;
                        best = Some(LandmarkRef {
                            tile: key,
                            index: k as u32,
                        });
                    }
                }
            }
        }
        best
    }

    /// [`Map::nearest`] by scanning every landmark (the benchmark's baseline).
    pub fn nearest_linear(&self, p: [f64; 2], gate: f64) -> Option<LandmarkRef> {
        let mut best = None;
        let mut best_d2 = gate * gate;
        for (key, tile) in &self.tiles {
            for (k, lm) in tile.iter().enumerate() {
                let d2 = (lm.mean[0] - p[0]).powi(2) + (lm.mean[1] - p[1]).powi(2);
                if d2 <= best_d2 {
                    best_d2 = d2;
                    best = Some(LandmarkRef {
                        tile: *key,
                        index: k as u32,
                    });
                }
            }
        }
        best
    }

    pub fn add(&mut self, lm: Landmark) {
        let key = self.tile(lm.mean);
        Arc::make_mut(self.tiles.entry(key).or_default()).push(lm);
        self.len += 1;
    }

    /// Replaces a landmark (moving it to another tile if its mean left its own).
    pub fn set(&mut self, r: LandmarkRef, lm: Landmark) {
        let key = self.tile(lm.mean);
        let Some(tile) = self.tiles.get_mut(&r.tile) else {
            return;
        };
        let tile = Arc::make_mut(tile);
        if key == r.tile {
            tile[r.index as usize] = lm;
            return;
        }
        tile.swap_remove(r.index as usize);
        if tile.is_empty() {
            self.tiles.remove(&r.tile);
        }
        self.len -= 1;
        self.add(lm);
    }
}

/// The narrowest tile: a few landmarks of a wall each (they lie 1-3 m apart).
const TILE_MIN_M: f64 = 4.0;

/// One hypothesis: pose (north, east, heading rad), log weight, and its map.
#[derive(Clone, Debug)]
pub struct Particle {
    pub pose: [f64; 3],
    /// Surge speed (m/s) and turn rate (rad/s): zero under the random walk.
    pub vel: [f64; 2],
    pub log_w: f64,
    pub map: Arc<Map>,
}

/// How a particle moves between updates. Neither uses odometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// The paper's eq. (3): the pose itself takes a random step as large as the vehicle
    /// could have moved (σ = largest speed · Δt, largest turn rate · Δt).
    RandomWalk,
    /// A random walk one level down: each particle carries a surge speed and a turn rate,
    /// which take random steps (σ = `accel_m_s2` · Δt, `yaw_accel_rad_s2` · Δt) bounded by
    /// the largest speed and turn rate, and the pose integrates them, plus a small drift
    /// (`drift_m_s` · Δt) for sway and current. The vehicle's velocity is then estimated from
    /// the walls alone, and each point is taken from the pose of its own time.
    Velocity,
}

/// Parameters; the defaults are the paper's where it gives them (2000 particles) and ours,
/// measured on the simulator (see the README), where it does not.
#[derive(Clone, Debug, PartialEq)]
pub struct FastSlamConfig {
    pub particles: usize,
    pub motion: Motion,
    /// Largest speed over ground, m/s (eq. 3's step under the random walk; the bound of the
    /// speed under the velocity walk). Default 0.5.
    pub max_speed_m_s: f64,
    /// Largest turn rate, rad/s. Default 0.07 (4°/s).
    pub max_turn_rad_s: f64,
    /// Random steps of the surge speed and the turn rate per second (velocity walk).
    pub accel_m_s2: f64,
    pub yaw_accel_rad_s2: f64,
    /// Random drift of the position per second (velocity walk).
    pub drift_m_s: f64,
    /// Range and bearing noise of an observed point (1σ).
    pub range_sigma_m: f64,
    pub bearing_sigma_rad: f64,
    /// Association gate: the nearest landmark within this distance is the candidate.
    pub gate_m: f64,
    /// Acceptance of the candidate: the innovation's squared Mahalanobis distance at most
    /// this (9: 3σ). A point with no accepted landmark starts one.
    pub gate_chi2: f64,
    /// Along-wall spread of a point, as a fraction of the spacing to its neighbours (see
    /// [`observation_noise`]).
    pub footprint_fraction: f64,
    /// The sonar's step between beams, rad (a lone point's piece of wall).
    pub step_rad: f64,
    /// The points of one group are not independent (they share the pose, and one wall's
    /// map errors): a group of n points adds n^(−τ) times the sum of its points' log
    /// likelihoods to a particle's weight. 0 treats them as independent (the textbook
    /// product), 1 as one observation. Default 0.7.
    pub tempering: f64,
    /// Resample when N_eff falls below this fraction of the particles.
    pub resample_fraction: f64,
    /// Find the nearest landmark by scanning the whole map instead of the grid index (the
    /// benchmark's baseline; same results).
    pub linear_search: bool,
    pub seed: u64,
}

impl Default for FastSlamConfig {
    fn default() -> Self {
        FastSlamConfig {
            particles: 2000,
            motion: Motion::Velocity,
            max_speed_m_s: 0.5,
            max_turn_rad_s: 4f64.to_radians(),
            accel_m_s2: 0.05,
            yaw_accel_rad_s2: 0.005,
            drift_m_s: 0.05,
            range_sigma_m: 0.3,
            bearing_sigma_rad: 1.5f64.to_radians(),
            gate_m: 1.5,
            gate_chi2: 9.0,
            footprint_fraction: 0.5,
            step_rad: 6f64.to_radians(),
            tempering: 0.7,
            resample_fraction: 0.5,
            linear_search: false,
            seed: 1,
        }
    }
}

/// A range-bearing point, relative to the vehicle (bearing clockwise from the heading).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointObs {
    pub range_m: f64,
    pub bearing_rad: f64,
    /// How long before the update's time the point was seen, s.
    pub age_s: f64,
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

fn wrap(a: f64) -> f64 {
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
    pub cov: Sym2,
    pub new_log_lik: f64,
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

/// G A Gᵀ for a 2×2 G and symmetric A.
fn congruence(g: [[f64; 2]; 2], a: Sym2) -> Sym2 {
    let ga = [
        [g[0][0] * a.a + g[0][1] * a.b, g[0][0] * a.b + g[0][1] * a.d],
        [g[1][0] * a.a + g[1][1] * a.b, g[1][0] * a.b + g[1][1] * a.d],
    ];
    Sym2 {
        a: ga[0][0] * g[0][0] + ga[0][1] * g[0][1],
        b: ga[0][0] * g[1][0] + ga[0][1] * g[1][1],
        d: ga[1][0] * g[1][0] + ga[1][1] * g[1][1],
    }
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
    let (sr2, sb2) = (c.range_sigma_m.powi(2), c.bearing_sigma_rad.powi(2));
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
                    ([-sb * r * c.step_rad, cb * r * c.step_rad], 1.0)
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
            let cov = Sym2 {
                a: sr2 + s2 * jt[0] * jt[0],
                b: s2 * jt[0] * jt[1],
                d: sb2 + s2 * jt[1] * jt[1],
            };
            // The likelihood of an innovation on the gate's edge (Mahalanobis² = gate_chi2)
            // for a landmark as uncertain as the point itself: new landmarks are neither
            // free nor forbidden.
            let det2 = 4.0 * cov.det().max(1e-300);
            let new_log_lik = -0.5 * c.gate_chi2 - 0.5 * (4.0 * PI * PI * det2).ln();
            PointNoise { cov, new_log_lik }
        })
        .collect()
}

/// One landmark's EKF update by an observed point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EkfUpdate {
    pub mean: [f64; 2],
    pub cov: Sym2,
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
    let h = [[dn / rr, de / rr], [-de / q, dn / q]];
    let pc = lm.cov;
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
    // S = H P Hᵀ + R.
    let s = Sym2 {
        a: hp[0][0] * h[0][0] + hp[0][1] * h[0][1] + r.cov.a,
        b: hp[0][0] * h[1][0] + hp[0][1] * h[1][1] + r.cov.b,
        d: hp[1][0] * h[1][0] + hp[1][1] * h[1][1] + r.cov.d,
    };
    let det = s.det().max(1e-300);
    let si = Sym2 {
        a: s.d / det,
        b: -s.b / det,
        d: s.a / det,
    };
    let nu = [z.range_m - rr, wrap(z.bearing_rad - zb)];
    let maha = nu[0] * (si.a * nu[0] + si.b * nu[1]) + nu[1] * (si.b * nu[0] + si.d * nu[1]);
    if maha > gate_chi2 {
        return None;
    }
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
    let khp = [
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
        a: pc.a - khp[0][0],
        b: pc.b - 0.5 * (khp[0][1] + khp[1][0]),
        d: pc.d - khp[1][1],
    };
    // The importance weight: the innovation's Gaussian likelihood.
    let log_lik = -0.5 * maha - 0.5 * (4.0 * PI * PI * det).ln();
    Some(EkfUpdate { mean, cov, log_lik })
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
            let (su, sw) = (c.accel_m_s2 * dt_s, c.yaw_accel_rad_s2 * dt_s);
            let s_xy = c.drift_m_s * dt_s;
            for p in &mut self.particles {
                p.vel[0] =
                    (p.vel[0] + su * self.rng.normal()).clamp(-c.max_speed_m_s, c.max_speed_m_s);
                p.vel[1] =
                    (p.vel[1] + sw * self.rng.normal()).clamp(-c.max_turn_rad_s, c.max_turn_rad_s);
                let psi_mid = p.pose[2] + 0.5 * p.vel[1] * dt_s;
                p.pose[0] += p.vel[0] * dt_s * psi_mid.cos() + s_xy * self.rng.normal();
                p.pose[1] += p.vel[0] * dt_s * psi_mid.sin() + s_xy * self.rng.normal();
                p.pose[2] = wrap(p.pose[2] + p.vel[1] * dt_s);
            }
            return;
        }
        let s_xy = c.max_speed_m_s * dt_s;
        let s_psi = c.max_turn_rad_s * dt_s;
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
                                cov: u.cov,
                                hits: hits + 1,
                            },
                        );
                    }
                    None => {
                        // A new landmark at the observed point, its covariance the
                        // observation noise carried through the inverse model: G R Gᵀ.
                        let (ca, sa) = (a.cos(), a.sin());
                        let rr = z.range_m;
                        let g = [[ca, -rr * sa], [sa, rr * ca]];
                        map.add(Landmark {
                            mean: w,
                            cov: congruence(g, r.cov),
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
    fn the_grid_index_finds_what_a_full_scan_finds() {
        let mut rng = Rng::new(9);
        let mut map = Map::new(4.0);
        for _ in 0..500 {
            map.add(Landmark {
                mean: [rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)],
                cov: Sym2 {
                    a: 1.0,
                    b: 0.0,
                    d: 1.0,
                },
                hits: 1,
            });
        }
        // Move some, some of them to other tiles.
        for _ in 0..70 {
            let p = [rng.range(-20.0, 20.0), rng.range(-20.0, 20.0)];
            if let Some(r) = map.nearest(p, 4.0) {
                let lm = map.get(r).clone();
                let mean = [lm.mean[0] + rng.range(-3.0, 3.0), lm.mean[1]];
                map.set(r, Landmark { mean, ..lm });
            }
        }
        assert_eq!((map.len(), map.landmarks().count()), (500, 500));
        let mut found = 0;
        for _ in 0..2000 {
            let p = [rng.range(-22.0, 22.0), rng.range(-22.0, 22.0)];
            let (a, b) = (map.nearest(p, 1.5), map.nearest_linear(p, 1.5));
            let d = |id: Option<LandmarkRef>| {
                id.map(|i| {
                    let m = map.get(i).mean;
                    (m[0] - p[0]).hypot(m[1] - p[1])
                })
            };
            assert_eq!(d(a), d(b), "at {p:?}");
            found += a.is_some() as usize;
        }
        assert!(found > 500, "{found} of 2000 queries near a landmark");
    }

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
        assert!((m.cov.a - 0.09).abs() < 1e-12);
        let across = (5.0 * 1.5f64.to_radians()).powi(2) + (0.5 * 5.0 * 6f64.to_radians()).powi(2);
        assert!((m.cov.d - across).abs() < 1e-12, "{} vs {across}", m.cov.d);
    }
}
