//! `slam.fastslam`: FastSLAM 1.0 (see [`super::fastslam`]) on wall observations, the sink of
//! the FastSLAM-on-walls paper's pipeline. Each observation group is one update: the particles
//! move by the random walk of the time since the last update (eq. 3), then take the group's
//! points (eq. 4). The filter starts at the pose given (the paper starts at the first GPS
//! fix). Outputs the pose estimate (weighted mean or best particle) with the covariance of
//! its position after every update.

use super::fastslam::{FastSlam, FastSlamConfig, Motion, PointObs};
use crate::geo::LocalFrame;
use crate::msg::{MapPoint, NavState, ParticleCloud, PointMap, WallObservation};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received, Timestamp,
};

/// Parameters of `slam.fastslam`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Particles. Default 2000 (the paper's).
    #[serde(default = "particles")]
    pub particles: usize,
    /// "velocity" (default: a random walk on surge speed and turn rate) or "random_walk"
    /// (the paper's eq. 3, a random walk on the pose). Neither uses odometry.
    #[serde(default = "velocity")]
    pub motion: String,
    /// Largest speed over ground, m/s. Default 0.5.
    #[serde(default = "speed")]
    pub max_speed_m_s: f64,
    /// Largest turn rate, deg/s. Default 4.
    #[serde(default = "turn")]
    pub max_turn_deg_s: f64,
    /// Random step of the surge speed per second (velocity walk), m/s². Default 0.05.
    #[serde(default = "accel")]
    pub accel_m_s2: f64,
    /// Random step of the turn rate per second (velocity walk), deg/s². Default 0.3.
    #[serde(default = "yaw_accel")]
    pub yaw_accel_deg_s2: f64,
    /// Random drift of the position per second (velocity walk), m/s. Default 0.05.
    #[serde(default = "drift")]
    pub drift_m_s: f64,
    /// Range noise of a wall point (1σ), m. Default 0.3.
    #[serde(default = "range_sigma")]
    pub range_sigma_m: f64,
    /// Bearing noise (1σ), degrees. Default 1.5.
    #[serde(default = "bearing_sigma")]
    pub bearing_sigma_deg: f64,
    /// Along-wall spread of a point, as a fraction of the spacing to its neighbours.
    /// Default 0.5.
    #[serde(default = "footprint")]
    pub footprint_fraction: f64,
    /// The sonar's step between beams, degrees. Default 6.
    #[serde(default = "step")]
    pub step_deg: f64,
    /// Association gate, m. Default 1.5.
    #[serde(default = "gate")]
    pub gate_m: f64,
    /// Association acceptance, squared Mahalanobis distance. Default 9.
    #[serde(default = "chi2")]
    pub gate_chi2: f64,
    /// A group of n points weighs n^(−tempering) times the sum of its log likelihoods.
    /// Default 0.7.
    #[serde(default = "tempering")]
    pub tempering: f64,
    /// Resample below this fraction of effective particles. Default 0.5.
    #[serde(default = "half")]
    pub resample_fraction: f64,
    /// Start pose: north, east (m) and heading (deg). Default 10, 10, 0 (the harbour route).
    #[serde(default = "start")]
    pub start: [f64; 3],
    /// "mean" (default: the weighted mean) or "best" (the heaviest particle).
    #[serde(default = "mean")]
    pub estimate: String,
    /// Send the particle cloud (poses and weights) after every update on `particles`.
    /// Default false.
    #[serde(default)]
    pub send_particles: bool,
    /// Seed of the particle filter. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
    /// Geographic origin of the local frame (north 0, east 0), degrees, for the estimate's
    /// latitude and longitude. Default: the simulator's (53.8695 N, 10.7035 E).
    #[serde(default = "origin")]
    pub origin_deg: [f64; 2],
}

fn origin() -> [f64; 2] {
    [53.8695, 10.7035]
}

fn d() -> FastSlamConfig {
    FastSlamConfig::default()
}
fn particles() -> usize {
    d().particles
}
fn velocity() -> String {
    "velocity".into()
}
fn speed() -> f64 {
    d().max_speed_m_s
}
fn turn() -> f64 {
    4.0
}
fn accel() -> f64 {
    d().accel_m_s2
}
fn yaw_accel() -> f64 {
    0.3
}
fn drift() -> f64 {
    d().drift_m_s
}
fn range_sigma() -> f64 {
    d().range_sigma_m
}
fn bearing_sigma() -> f64 {
    1.5
}
fn footprint() -> f64 {
    d().footprint_fraction
}
fn step() -> f64 {
    6.0
}
fn gate() -> f64 {
    d().gate_m
}
fn chi2() -> f64 {
    d().gate_chi2
}
fn tempering() -> f64 {
    d().tempering
}
fn half() -> f64 {
    d().resample_fraction
}
fn start() -> [f64; 3] {
    [10.0, 10.0, 0.0]
}
fn mean() -> String {
    "mean".into()
}
fn one() -> u64 {
    1
}

/// The points of an observation as the filter takes them.
pub fn points_of(o: &WallObservation) -> Vec<PointObs> {
    o.points
        .iter()
        .map(|&[range_m, bearing_rad, age_s]| PointObs {
            range_m,
            bearing_rad,
            age_s,
        })
        .collect()
}

pub struct SlamNode {
    slam: FastSlam,
    frame: LocalFrame,
    best: bool,
    send_particles: bool,
    last: Option<Timestamp>,
}

const OBSERVATIONS: In<WallObservation> = In::new("observations", "wall point groups");
const POSE: Out<NavState> = Out::new(
    "pose",
    "the estimate after each update, with its position covariance",
);
const MAP: Out<PointMap> = Out::new("map", "the heaviest particle's landmarks, at the end");
const PARTICLES: Out<ParticleCloud> = Out::new(
    "particles",
    "every particle after each update (with `send_particles`)",
);

/// The most particles a filter may hold (each carries its own map).
const MAX_PARTICLES: usize = 100_000;

impl Operator for SlamNode {
    const NAME: &'static str = "slam.fastslam";
    const SUMMARY: &'static str = "FastSLAM 1.0 on wall point clouds: pose estimate and map";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![OBSERVATIONS.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![POSE.spec(), MAP.spec(), PARTICLES.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::count_in("particles", c.particles, 1, MAX_PARTICLES)?;
        let positives = [
            ("max_speed_m_s", c.max_speed_m_s),
            ("max_turn_deg_s", c.max_turn_deg_s),
            ("range_sigma_m", c.range_sigma_m),
            ("bearing_sigma_deg", c.bearing_sigma_deg),
            ("step_deg", c.step_deg),
            ("gate_m", c.gate_m),
            ("gate_chi2", c.gate_chi2),
        ];
        for (key, v) in positives {
            check::positive(key, v)?;
        }
        let non_negative = [
            ("accel_m_s2", c.accel_m_s2),
            ("yaw_accel_deg_s2", c.yaw_accel_deg_s2),
            ("drift_m_s", c.drift_m_s),
            ("footprint_fraction", c.footprint_fraction),
        ];
        for (key, v) in non_negative {
            check::non_negative(key, v)?;
        }
        check::in_range("tempering", c.tempering, 0.0, 1.0)?;
        check::in_range("resample_fraction", c.resample_fraction, 0.0, 1.0)?;
        for v in c.start {
            check::finite("start", v)?;
        }
        check::in_range("origin_deg", c.origin_deg[0], -90.0, 90.0)?;
        check::in_range("origin_deg", c.origin_deg[1], -180.0, 360.0)?;
        let best = match c.estimate.as_str() {
            "mean" => false,
            "best" => true,
            other => {
                return Err(ConfigError::key(
                    "estimate",
                    format!("is \"mean\" or \"best\", not \"{other}\""),
                ))
            }
        };
        let motion = match c.motion.as_str() {
            "velocity" => Motion::Velocity,
            "random_walk" => Motion::RandomWalk,
            other => {
                return Err(ConfigError::key(
                    "motion",
                    format!("is \"velocity\" or \"random_walk\", not \"{other}\""),
                ))
            }
        };
        let cfg = FastSlamConfig {
            particles: c.particles,
            motion,
            max_speed_m_s: c.max_speed_m_s,
            max_turn_rad_s: c.max_turn_deg_s.to_radians(),
            accel_m_s2: c.accel_m_s2,
            yaw_accel_rad_s2: c.yaw_accel_deg_s2.to_radians(),
            drift_m_s: c.drift_m_s,
            range_sigma_m: c.range_sigma_m,
            bearing_sigma_rad: c.bearing_sigma_deg.to_radians(),
            gate_m: c.gate_m,
            gate_chi2: c.gate_chi2,
            footprint_fraction: c.footprint_fraction,
            step_rad: c.step_deg.to_radians(),
            tempering: c.tempering,
            resample_fraction: c.resample_fraction,
            linear_search: false,
            seed: c.seed,
        };
        let start = [c.start[0], c.start[1], c.start[2].to_radians()];
        Ok(NodeImpl::Process(Box::new(SlamNode {
            slam: FastSlam::new(cfg, start),
            frame: LocalFrame::new(c.origin_deg[0], c.origin_deg[1]),
            best,
            send_particles: c.send_particles,
            last: None,
        })))
    }
}

#[async_trait]
impl Process for SlamNode {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let o = msg.as_ref(&OBSERVATIONS)?;
        let dt = self.last.map_or(0.0, |t| (o.time.0 - t.0) as f64 * 1e-9);
        self.last = Some(o.time);
        self.slam.predict(dt.max(0.0));
        self.slam.observe(&points_of(o));
        let (mean, cov) = self.slam.mean_pose();
        let pose = if self.best {
            self.slam.best().pose
        } else {
            mean
        };
        let (lat, lon, _) = self.frame.to_geodetic([pose[0], pose[1], 0.0]);
        let mut nav = NavState::at(o.time, lat, lon, pose[0], pose[1]);
        nav.heading_deg = Some(pose[2].to_degrees().rem_euclid(360.0));
        nav.position_cov_m2 = Some([cov.a, cov.b, cov.b, cov.d]);
        out.send(&POSE, o.time, nav).await;
        if self.send_particles {
            let cloud = ParticleCloud {
                time: o.time,
                poses: self
                    .slam
                    .particles
                    .iter()
                    .map(|p| [p.pose[0], p.pose[1], p.pose[2].to_degrees()])
                    .collect(),
                weights: self.slam.weights(),
            };
            out.send(&PARTICLES, o.time, cloud).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        let Some(time) = self.last else {
            return Ok(());
        };
        let map = PointMap {
            time,
            landmarks: self
                .slam
                .best()
                .map
                .landmarks()
                .map(|l| MapPoint {
                    north_m: l.mean[0],
                    east_m: l.mean[1],
                    cov_m2: [l.cov.a, l.cov.b, l.cov.d],
                    hits: l.hits,
                })
                .collect(),
        };
        out.send(&MAP, time, map).await;
        Ok(())
    }
}
