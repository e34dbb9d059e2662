//! `nav.dr_ekf` and `nav.usbl_kf`: the two position estimates of *Underwater feature extraction
//! and pillar mapping*, Section II (see [`super::dr_ekf`] and [`super::usbl_kf`]), as
//! operators. Each predicts to every reading's time, updates with it and sends the pose.
//! Both start when the first compass reading gives ψ₀ (eqs. 2 and 11); readings before it are
//! counted and skipped.

use super::{dr_ekf, usbl_kf};
use crate::geo::LocalFrame;
use crate::msg::{CompassReading, DvlReading, NavState, PoseCorrection, UsblFix};
use crate::sources::sim_msis::ORIGIN_DEG;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received, Timestamp,
};

/// Parameters of `nav.dr_ekf`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DrConfig {
    /// Where the frame L starts (north, east), metres. Default [0, 0].
    #[serde(default)]
    pub start: [f64; 2],
    /// Acceleration noise s of eq. 4 (1σ), m/s². Default 0.02.
    #[serde(default = "accel")]
    pub accel_m_s2: f64,
    /// Yaw acceleration noise (1σ), deg/s². Default 1.
    #[serde(default = "yaw_accel")]
    pub yaw_accel_deg_s2: f64,
    /// DVL velocity noise (1σ), m/s. Default 0.01.
    #[serde(default = "dvl_sigma")]
    pub dvl_sigma_m_s: f64,
    /// Depth noise (1σ), m. Default 0.03.
    #[serde(default = "depth_sigma")]
    pub depth_sigma_m: f64,
    /// Compass noise (1σ), degrees. Default 1.
    #[serde(default = "deg1")]
    pub compass_sigma_deg: f64,
    /// σ_ψ₀ of eq. 3, degrees. Default 1.
    #[serde(default = "deg1")]
    pub initial_heading_sigma_deg: f64,
    /// Where north 0, east 0 lies (latitude, longitude), degrees. Default the simulator's.
    #[serde(default = "origin")]
    pub origin_deg: [f64; 2],
}

fn accel() -> f64 {
    0.02
}
fn yaw_accel() -> f64 {
    1.0
}
fn dvl_sigma() -> f64 {
    0.01
}
fn depth_sigma() -> f64 {
    0.03
}
fn deg1() -> f64 {
    1.0
}
fn origin() -> [f64; 2] {
    ORIGIN_DEG
}

fn check_common(
    start: [f64; 2],
    origin: [f64; 2],
    sigmas: &[(&str, f64)],
) -> Result<(), ConfigError> {
    for v in start {
        check::finite("start", v)?;
    }
    check::in_range("origin_deg", origin[0], -90.0, 90.0)?;
    check::in_range("origin_deg", origin[1], -180.0, 360.0)?;
    for (k, v) in sigmas {
        check::positive(k, *v)?;
    }
    Ok(())
}

fn seconds(a: Timestamp, b: Timestamp) -> f64 {
    (b.0 - a.0) as f64 * 1e-9
}

/// The pose as the message the filters send.
fn nav_state(
    frame: &LocalFrame,
    time: Timestamp,
    pose: [f64; 3],
    depth: Option<f64>,
    cov: [f64; 4],
) -> NavState {
    let (lat, lon, _) = frame.to_geodetic([pose[0], pose[1], 0.0]);
    let mut nav = NavState::at(time, lat, lon, pose[0], pose[1]);
    nav.heading_deg = Some(pose[2].to_degrees().rem_euclid(360.0));
    nav.depth_m = depth;
    nav.position_cov_m2 = Some(cov);
    nav
}

const DVL: In<DvlReading> = In::new("dvl", "DVL body velocities and depth");
const COMPASS: In<CompassReading> = In::new("compass", "compass heading (and roll, pitch)");
const POSE: Out<NavState> = Out::new("pose", "the estimate after every reading, with covariance");

pub struct DrEkfNode {
    noise: dr_ekf::Noise,
    start: [f64; 2],
    frame: LocalFrame,
    filter: Option<(dr_ekf::DrEkf, Timestamp)>,
    /// Readings before the first heading, and updates refused (a singular innovation).
    early: u64,
    refused: u64,
}

impl Operator for DrEkfNode {
    const NAME: &'static str = "nav.dr_ekf";
    const SUMMARY: &'static str =
        "Constant-velocity EKF dead reckoning on DVL and compass (pillar paper, eqs. 1-9)";
    const KIND: Kind = Kind::Transform;
    type Config = DrConfig;

    fn inputs() -> Vec<PortSpec> {
        vec![DVL.spec(), COMPASS.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![POSE.spec()]
    }

    fn build(c: DrConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check_common(
            c.start,
            c.origin_deg,
            &[
                ("accel_m_s2", c.accel_m_s2),
                ("yaw_accel_deg_s2", c.yaw_accel_deg_s2),
                ("dvl_sigma_m_s", c.dvl_sigma_m_s),
                ("depth_sigma_m", c.depth_sigma_m),
                ("compass_sigma_deg", c.compass_sigma_deg),
                ("initial_heading_sigma_deg", c.initial_heading_sigma_deg),
            ],
        )?;
        Ok(NodeImpl::Process(Box::new(DrEkfNode {
            noise: dr_ekf::Noise {
                accel_m_s2: [c.accel_m_s2; 3],
                yaw_accel_rad_s2: c.yaw_accel_deg_s2.to_radians(),
                dvl_m_s: c.dvl_sigma_m_s,
                depth_m: c.depth_sigma_m,
                compass_rad: c.compass_sigma_deg.to_radians(),
                initial_heading_rad: c.initial_heading_sigma_deg.to_radians(),
            },
            start: c.start,
            frame: LocalFrame::new(c.origin_deg[0], c.origin_deg[1]),
            filter: None,
            early: 0,
            refused: 0,
        })))
    }
}

#[async_trait]
impl Process for DrEkfNode {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let time = if let Some(c) = msg.on(&COMPASS)? {
            let psi = c.heading_deg.to_radians();
            if !psi.is_finite() {
                self.refused += 1;
                return Ok(());
            }
            match &mut self.filter {
                None => {
                    let f = dr_ekf::DrEkf::new(self.start, psi, self.noise);
                    self.filter = Some((f, c.time));
                }
                Some((f, last)) => {
                    f.predict(seconds(*last, c.time));
                    *last = c.time;
                    self.refused += u64::from(!f.update_compass(psi));
                }
            }
            c.time
        } else {
            let d = msg.as_ref(&DVL)?;
            let Some((f, last)) = &mut self.filter else {
                self.early += 1;
                return Ok(());
            };
            if d.velocity_m_s
                .iter()
                .chain([&d.depth_m])
                .any(|v| !v.is_finite())
            {
                self.refused += 1;
                return Ok(());
            }
            f.predict(seconds(*last, d.time));
            *last = d.time;
            self.refused += u64::from(!f.update_dvl(d.velocity_m_s, d.depth_m));
            d.time
        };
        if let Some((f, _)) = &self.filter {
            let x = f.x;
            let cov = [f.p[(0, 0)], f.p[(0, 1)], f.p[(1, 0)], f.p[(1, 1)]];
            let nav = nav_state(&self.frame, time, [x[0], x[1], x[3]], Some(x[2]), cov);
            out.send(&POSE, time, nav).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if self.early + self.refused > 0 {
            tracing::warn!(
                "nav.dr_ekf: {} reading(s) before the first heading skipped, {} refused (not finite or a singular update)",
                self.early,
                self.refused
            );
        }
        Ok(())
    }
}

/// Parameters of `nav.usbl_kf`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UsblConfig {
    /// Where the frame L starts (north, east), metres. Default [0, 0].
    #[serde(default)]
    pub start: [f64; 2],
    /// White acceleration noise of the position filter (1σ), m/s². Default 0.05.
    #[serde(default = "usbl_accel")]
    pub accel_m_s2: f64,
    /// White angular acceleration noise of the orientation filter (1σ), deg/s². Default 2.
    #[serde(default = "angular_accel")]
    pub angular_accel_deg_s2: f64,
    /// Compass heading noise (1σ), degrees. Default 1.
    #[serde(default = "deg1")]
    pub compass_sigma_deg: f64,
    /// Roll and pitch noise (1σ), degrees. Default 0.5.
    #[serde(default = "tilt")]
    pub tilt_sigma_deg: f64,
    /// Noise of the sonar's corrected position (1σ), m. Default 0.1.
    #[serde(default = "sonar_m")]
    pub sonar_sigma_m: f64,
    /// Noise of the sonar's corrected heading (1σ), degrees. Default 0.5.
    #[serde(default = "tilt")]
    pub sonar_sigma_deg: f64,
    /// σ_ψ₀, σ_θ₀, σ_γ₀ of eq. 12, degrees. Default 1.
    #[serde(default = "deg1")]
    pub initial_attitude_sigma_deg: f64,
    /// Where north 0, east 0 lies (latitude, longitude), degrees. Default the simulator's.
    #[serde(default = "origin")]
    pub origin_deg: [f64; 2],
}

fn usbl_accel() -> f64 {
    0.05
}
fn angular_accel() -> f64 {
    2.0
}
fn tilt() -> f64 {
    0.5
}
fn sonar_m() -> f64 {
    0.1
}

const USBL: In<UsblFix> = In::new("usbl", "USBL position fixes");
const CORRECTIONS: In<PoseCorrection> = In::new(
    "corrections",
    "the sonar's corrected poses (from slam.pillar_map, a `feedback = true` edge)",
)
.optional();

pub struct UsblKfNode {
    noise: usbl_kf::Noise,
    start: [f64; 2],
    frame: LocalFrame,
    filter: Option<(usbl_kf::UsblKf, Timestamp)>,
    early: u64,
    refused: u64,
}

impl Operator for UsblKfNode {
    const NAME: &'static str = "nav.usbl_kf";
    const SUMMARY: &'static str =
        "Position and orientation Kalman filters on USBL and compass with the sonar's bias (pillar paper, eqs. 10-34)";
    const KIND: Kind = Kind::Transform;
    type Config = UsblConfig;

    fn inputs() -> Vec<PortSpec> {
        vec![USBL.spec(), COMPASS.spec(), CORRECTIONS.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![POSE.spec()]
    }

    fn build(c: UsblConfig, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check_common(
            c.start,
            c.origin_deg,
            &[
                ("accel_m_s2", c.accel_m_s2),
                ("angular_accel_deg_s2", c.angular_accel_deg_s2),
                ("compass_sigma_deg", c.compass_sigma_deg),
                ("tilt_sigma_deg", c.tilt_sigma_deg),
                ("sonar_sigma_m", c.sonar_sigma_m),
                ("sonar_sigma_deg", c.sonar_sigma_deg),
                ("initial_attitude_sigma_deg", c.initial_attitude_sigma_deg),
            ],
        )?;
        Ok(NodeImpl::Process(Box::new(UsblKfNode {
            noise: usbl_kf::Noise {
                accel_m_s2: c.accel_m_s2,
                angular_accel_rad_s2: c.angular_accel_deg_s2.to_radians(),
                compass_rad: c.compass_sigma_deg.to_radians(),
                tilt_rad: c.tilt_sigma_deg.to_radians(),
                sonar_m: c.sonar_sigma_m,
                sonar_rad: c.sonar_sigma_deg.to_radians(),
                initial_attitude_rad: [c.initial_attitude_sigma_deg.to_radians(); 3],
            },
            start: c.start,
            frame: LocalFrame::new(c.origin_deg[0], c.origin_deg[1]),
            filter: None,
            early: 0,
            refused: 0,
        })))
    }
}

impl UsblKfNode {
    /// Predicts to `time` and applies one reading; false when it was refused.
    fn take(&mut self, msg: &Received) -> Result<Option<Timestamp>, OpError> {
        if let Some(c) = msg.on(&COMPASS)? {
            let psi = c.heading_deg.to_radians();
            if !psi.is_finite() {
                self.refused += 1;
                return Ok(None);
            }
            let tilt = match (c.pitch_deg, c.roll_deg) {
                (Some(p), Some(r)) if p.is_finite() && r.is_finite() => {
                    Some([p.to_radians(), r.to_radians()])
                }
                _ => None,
            };
            let Some((f, last)) = &mut self.filter else {
                let f = usbl_kf::UsblKf::new(self.start, psi, self.noise);
                self.filter = Some((f, c.time));
                return Ok(Some(c.time));
            };
            f.predict(seconds(*last, c.time));
            *last = c.time;
            self.refused += u64::from(!f.update_compass(psi, tilt));
            return Ok(Some(c.time));
        }
        let Some((f, last)) = &mut self.filter else {
            self.early += 1;
            return Ok(None);
        };
        if let Some(u) = msg.on(&USBL)? {
            if ![u.north_m, u.east_m, u.sigma_m]
                .iter()
                .all(|v| v.is_finite())
                || u.sigma_m <= 0.0
            {
                self.refused += 1;
                return Ok(None);
            }
            f.predict(seconds(*last, u.time));
            *last = u.time;
            self.refused += u64::from(!f.update_usbl([u.north_m, u.east_m], u.sigma_m));
            return Ok(Some(u.time));
        }
        let s = msg.as_ref(&CORRECTIONS)?;
        if !s.corrected.iter().all(|v| v.is_finite()) {
            self.refused += 1;
            return Ok(None);
        }
        // A feedback correction refers to the scan's time, which the filter has passed: it is
        // applied now, as the paper's loop does on the vehicle.
        self.refused += u64::from(!f.update_sonar(s.corrected));
        Ok(Some(*last))
    }
}

#[async_trait]
impl Process for UsblKfNode {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let Some(time) = self.take(&msg)? else {
            return Ok(());
        };
        if let Some((f, _)) = &self.filter {
            let p = &f.pp;
            let cov = [p[(2, 2)], p[(2, 3)], p[(3, 2)], p[(3, 3)]];
            let nav = nav_state(&self.frame, time, f.pose(), None, cov);
            out.send(&POSE, time, nav).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if self.early + self.refused > 0 {
            tracing::warn!(
                "nav.usbl_kf: {} reading(s) before the first heading skipped, {} refused (not finite or a singular update)",
                self.early,
                self.refused
            );
        }
        Ok(())
    }
}
