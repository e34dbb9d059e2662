//! The parameters of FastSLAM and of `slam.fastslam`, one struct for both: the defaults are the
//! paper's where it gives them (2000 particles) and ours, measured on the simulator, where it
//! does not. Angles are in degrees here, as a graph file writes them; the filter reads them in
//! radians through the methods below.

use schemars::JsonSchema;
use serde::Deserialize;

/// How a particle moves between updates. Neither uses odometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// The paper's eq. (3): the pose itself takes a random step as large as the vehicle
    /// could have moved (σ = largest speed · Δt, largest turn rate · Δt).
    RandomWalk,
    /// A random walk one level down: each particle carries a surge speed and a turn rate,
    /// which take random steps (σ = `accel_m_s2` · Δt, `yaw_accel_deg_s2` · Δt) bounded by
    /// the largest speed and turn rate, and the pose integrates them, plus a small drift
    /// (`drift_m_s` · Δt) for sway and current. The vehicle's velocity is then estimated from
    /// the walls alone, and each point is taken from the pose of its own time.
    Velocity,
}

/// Which pose `slam.fastslam` reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Estimate {
    /// The weighted mean of the particles.
    Mean,
    /// The heaviest particle.
    Best,
}

/// Parameters of FastSLAM and `slam.fastslam`.
#[derive(Clone, Debug, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct FastSlamConfig {
    /// Particles, in [1, 100000]. Default 2000 (the paper's).
    pub particles: usize,
    /// "velocity" (default: a random walk on surge speed and turn rate) or "random_walk"
    /// (the paper's eq. 3, a random walk on the pose). Neither uses odometry.
    pub motion: Motion,
    /// Largest speed over ground, m/s (eq. 3's step under the random walk; the bound of the
    /// speed under the velocity walk). Default 0.5.
    pub max_speed_m_s: f64,
    /// Largest turn rate, deg/s. Default 4.
    pub max_turn_deg_s: f64,
    /// Random step of the surge speed per second (velocity walk), m/s². Default 0.05.
    pub accel_m_s2: f64,
    /// Random step of the turn rate per second (velocity walk), deg/s². Default 0.3.
    pub yaw_accel_deg_s2: f64,
    /// Random drift of the position per second (velocity walk), m/s. Default 0.05.
    pub drift_m_s: f64,
    /// Range noise of an observed point (1σ), m. Default 0.3.
    pub range_sigma_m: f64,
    /// Bearing noise of an observed point (1σ), degrees. Default 1.5.
    pub bearing_sigma_deg: f64,
    /// Association gate: the nearest landmark within this distance is the candidate, m.
    /// Default 1.5.
    pub gate_m: f64,
    /// Acceptance of the candidate: the innovation's squared Mahalanobis distance at most
    /// this (9: 3σ). A point with no accepted landmark starts one. Default 9.
    pub gate_chi2: f64,
    /// Along-wall spread of a point, as a fraction of the spacing to its neighbours (a
    /// variance along the wall's local tangent). Default 0.5.
    pub footprint_fraction: f64,
    /// The sonar's step between beams, degrees (a lone point's piece of wall). Default 6.
    pub step_deg: f64,
    /// The points of one group are not independent (they share the pose, and one wall's
    /// map errors): a group of n points adds n^(−τ) times the sum of its points' log
    /// likelihoods to a particle's weight. 0 treats them as independent (the textbook
    /// product), 1 as one observation. In [0, 1]; default 0.7.
    pub tempering: f64,
    /// Resample when N_eff falls below this fraction of the particles, in [0, 1]. Default 0.5.
    pub resample_fraction: f64,
    /// Seed of the particle filter. Default 1.
    pub seed: u64,
    /// Start pose of `slam.fastslam`: north, east (m) and heading (deg). Default 10, 10, 0
    /// (the harbour route).
    pub start: [f64; 3],
    /// What `slam.fastslam` reports: "mean" (default) or "best".
    pub estimate: Estimate,
    /// `slam.fastslam` sends the particle cloud (poses and weights) after every update on
    /// `particles`. Default false.
    pub send_particles: bool,
    /// Geographic origin of the local frame (north 0, east 0), degrees, for the estimate's
    /// latitude and longitude. Default: the simulator's (53.8695 N, 10.7035 E).
    pub origin_deg: [f64; 2],
    /// Find the nearest landmark by scanning the whole map instead of the tiles (the
    /// benchmark's baseline; same results). Not a graph parameter.
    #[serde(skip)]
    pub linear_search: bool,
}

impl Default for FastSlamConfig {
    fn default() -> Self {
        FastSlamConfig {
            particles: 2000,
            motion: Motion::Velocity,
            max_speed_m_s: 0.5,
            max_turn_deg_s: 4.0,
            accel_m_s2: 0.05,
            yaw_accel_deg_s2: 0.3,
            drift_m_s: 0.05,
            range_sigma_m: 0.3,
            bearing_sigma_deg: 1.5,
            gate_m: 1.5,
            gate_chi2: 9.0,
            footprint_fraction: 0.5,
            step_deg: 6.0,
            tempering: 0.7,
            resample_fraction: 0.5,
            seed: 1,
            start: [10.0, 10.0, 0.0],
            estimate: Estimate::Mean,
            send_particles: false,
            origin_deg: [53.8695, 10.7035],
            linear_search: false,
        }
    }
}

impl FastSlamConfig {
    /// Largest turn rate, rad/s.
    pub fn max_turn_rad_s(&self) -> f64 {
        self.max_turn_deg_s.to_radians()
    }
    /// Random step of the turn rate per second, rad/s².
    pub fn yaw_accel_rad_s2(&self) -> f64 {
        self.yaw_accel_deg_s2.to_radians()
    }
    /// Bearing noise (1σ), rad.
    pub fn bearing_sigma_rad(&self) -> f64 {
        self.bearing_sigma_deg.to_radians()
    }
    /// The step between beams, rad.
    pub fn step_rad(&self) -> f64 {
        self.step_deg.to_radians()
    }
}
