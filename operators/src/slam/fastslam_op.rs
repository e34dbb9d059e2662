//! `slam.fastslam`: FastSLAM 1.0 (see [`super::fastslam`]) on wall observations, the sink of
//! 002_3bd69f195c20e491.txt's pipeline. Each observation group is one update: the particles
//! move by the random walk of the time since the last update (eq. 3), then take the group's
//! points (eq. 4). The filter starts at the pose given (the paper starts at the first GPS
//! fix). Outputs the pose estimate (weighted mean or best particle) with the covariance of
//! its position after every update.

use super::fastslam::{FastSlam, FastSlamConfig, PointObs};
use crate::geo::LocalFrame;
use crate::msg::{NavState, WallObservation};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, NodeImpl, OpError, Operator, Outputs, Packet, PortSpec, Process, Timestamp,
};

/// Parameters of `slam.fastslam`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Particles. Default 2000 (the paper's).
    #[serde(default = "particles")]
    pub particles: usize,
    /// Largest speed over ground, m/s: the motion noise per second. Default 0.5.
    #[serde(default = "speed")]
    pub max_speed_m_s: f64,
    /// Largest turn rate, deg/s. Default 3.
    #[serde(default = "turn")]
    pub max_turn_deg_s: f64,
    /// Range noise of a wall point (1σ), m. Default 0.3.
    #[serde(default = "range_sigma")]
    pub range_sigma_m: f64,
    /// Bearing noise (1σ), degrees. Default 1.5.
    #[serde(default = "bearing_sigma")]
    pub bearing_sigma_deg: f64,
    /// Association gate, m. Default 1.5.
    #[serde(default = "gate")]
    pub gate_m: f64,
    /// Resample below this fraction of effective particles. Default 0.5.
    #[serde(default = "half")]
    pub resample_fraction: f64,
    /// Start pose: north, east (m) and heading (deg). Default 10, 10, 0 (the harbour route).
    #[serde(default = "start")]
    pub start: [f64; 3],
    /// "mean" (default: the weighted mean) or "best" (the heaviest particle).
    #[serde(default = "mean")]
    pub estimate: String,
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

fn particles() -> usize {
    2000
}
fn speed() -> f64 {
    0.5
}
fn turn() -> f64 {
    3.0
}
fn range_sigma() -> f64 {
    0.3
}
fn bearing_sigma() -> f64 {
    1.5
}
fn gate() -> f64 {
    1.5
}
fn half() -> f64 {
    0.5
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

pub struct SlamNode {
    slam: FastSlam,
    frame: LocalFrame,
    best: bool,
    last: Option<Timestamp>,
}

impl Operator for SlamNode {
    const NAME: &'static str = "slam.fastslam";
    const SUMMARY: &'static str = "FastSLAM 1.0 on wall point clouds: pose estimate and map";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<WallObservation>(
            "observations",
            "wall point groups",
        )]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<NavState>(
            "pose",
            "the estimate after each update, with its position covariance",
        )]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        if c.particles == 0 {
            return Err("`particles` must be at least 1".into());
        }
        let best = match c.estimate.as_str() {
            "mean" => false,
            "best" => true,
            other => {
                return Err(format!(
                    "`estimate` is \"mean\" or \"best\", not \"{other}\""
                ))
            }
        };
        let cfg = FastSlamConfig {
            particles: c.particles,
            max_speed_m_s: c.max_speed_m_s,
            max_turn_rad_s: c.max_turn_deg_s.to_radians(),
            range_sigma_m: c.range_sigma_m,
            bearing_sigma_rad: c.bearing_sigma_deg.to_radians(),
            gate_m: c.gate_m,
            resample_fraction: c.resample_fraction,
            seed: c.seed,
        };
        let start = [c.start[0], c.start[1], c.start[2].to_radians()];
        Ok(NodeImpl::Process(Box::new(SlamNode {
            slam: FastSlam::new(cfg, start),
            frame: LocalFrame::new(c.origin_deg[0], c.origin_deg[1]),
            best,
            last: None,
        })))
    }
}

#[async_trait]
impl Process for SlamNode {
    async fn on_message(&mut self, _: usize, p: Packet, out: &mut Outputs) -> Result<(), OpError> {
        let o = p.as_ref::<WallObservation>()?;
        let dt = self.last.map_or(0.0, |t| (o.time.0 - t.0) as f64 * 1e-9);
        self.last = Some(o.time);
        self.slam.predict(dt.max(0.0));
        let points: Vec<PointObs> = o
            .points
            .iter()
            .map(|&[range_m, bearing_rad]| PointObs {
                range_m,
                bearing_rad,
            })
            .collect();
        self.slam.observe(&points);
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
        out.send_msg(0, o.time, nav).await;
        Ok(())
    }
}
