//! `slam.fastslam`: FastSLAM 1.0 (see [`super::fastslam`]) on wall observations, the sink of
//! the FastSLAM-on-walls paper's pipeline. Each observation group is one update: the particles
//! move by the random walk of the time since the last update (eq. 3), then take the group's
//! points (eq. 4). The filter starts at the pose given (the paper starts at the first GPS
//! fix). Outputs the pose estimate (weighted mean or best particle) with the covariance of
//! its position after every update.

use super::config::{Estimate, FastSlamConfig};
use super::fastslam::{FastSlam, PointObs};
use crate::geo::LocalFrame;
use crate::msg::{MapPoint, NavState, ParticleCloud, PointMap, WallObservation};
use async_trait::async_trait;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received, Timestamp,
};

/// Parameters of `slam.fastslam`: the filter's, and where it starts and what it reports.
pub type Config = FastSlamConfig;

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
        let start = [c.start[0], c.start[1], c.start[2].to_radians()];
        Ok(NodeImpl::Process(Box::new(SlamNode {
            frame: LocalFrame::new(c.origin_deg[0], c.origin_deg[1]),
            best: c.estimate == Estimate::Best,
            send_particles: c.send_particles,
            slam: FastSlam::new(c, start),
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
        nav.position_cov_m2 = Some([cov[(0, 0)], cov[(0, 1)], cov[(1, 0)], cov[(1, 1)]]);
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
                    cov_m2: l.cov.upper(),
                    hits: l.hits,
                })
                .collect(),
        };
        out.send(&MAP, time, map).await;
        Ok(())
    }
}
