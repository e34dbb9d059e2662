//! `slam.pillar_map`: the pillar mapping of *Underwater feature extraction and pillar mapping*
//! (see [`super::pillar_map`]) on classified scans. Each candidate the classifier calls a pillar
//! becomes a measured centre by the pillar radius model (Section III-C-3): its strongest hit,
//! pushed `radius_m` further from where the ROV saw it. Sends the corrected pose after each
//! scan, the correction as the position filter's sonar measurement (eqs. 25-27), and the map
//! at the end.
//!
//! Where the correction lives. The paper feeds ICP's result to the Kalman filter as a
//! measurement and keeps what it moved as a bias on the USBL and compass (eqs. 19-34), so the
//! next scans arrive corrected. With `compose = true` (the default) this node keeps that
//! correction itself: scans come in the uncorrected odometry frame, the correction so far is
//! applied to them, ICP refines it, and the pose sent is the odometry pose moved by it. For
//! the linear filters of Section II-B this is the same as the bias (shifting a Kalman filter's
//! state and all its later absolute measurements by one offset shifts its later estimates by
//! that offset), except that the sonar update's shrinking of the filter's covariance is not
//! modelled; and it keeps a replay deterministic, where a `feedback = true` edge is taken when
//! it arrives. With `compose = false` the scans are taken as already corrected: connect
//! `corrections` to `nav.usbl_kf.corrections` with `feedback = true`, the paper's loop as on a
//! vehicle (`graphs/msis_pier_feedback.toml`).

use super::pillar_map::{Mode, Params, PillarMapper};
use crate::geo::LocalFrame;
use crate::msg::{Candidate, MappedPillar, NavState, PillarMap, PoseCorrection, Scan, PILLAR};
use crate::sources::sim_msis::ORIGIN_DEG;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received, Timestamp,
};

/// Parameters of `slam.pillar_map`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// p_r: the pillar radius of the model, metres (the paper shows 0 to 0.5). Default 0.2.
    #[serde(default = "radius")]
    pub radius_m: f64,
    /// The class label that means pillar. Default 2.
    #[serde(default = "pillar")]
    pub pillar_label: i32,
    /// The frame of the scans and the map: "compose" (dead reckoning: the correction is kept
    /// here and grows as the odometry drifts), "absolute" (USBL: the map is kept in the
    /// filter's frame, each scan's pose corrected on its own) or "corrected" (the filter takes
    /// the corrections by a feedback edge, the paper's loop). Default "absolute".
    #[serde(default = "absolute")]
    pub mode: String,
    /// ε_m: least intensity of a map pillar ICP aligns to. Default 0.5.
    #[serde(default = "eps_m")]
    pub eps_m: f64,
    /// d_m: measurements further than this from the map are left out of ICP, metres. Default
    /// 1.5.
    #[serde(default = "gate")]
    pub gate_m: f64,
    /// d_a: pairing distance of the map update, metres. Default 0.8.
    #[serde(default = "assoc")]
    pub assoc_m: f64,
    /// d_u: an unpaired hypothesis this close to a measurement is lowered, metres (below the
    /// pier's 1.6 m between the pillars of a pair). Default 1.2.
    #[serde(default = "unassoc")]
    pub unassoc_m: f64,
    /// ε_l: a hypothesis below it is removed. Default 0.1.
    #[serde(default = "eps_low")]
    pub eps_low: f64,
    /// ε_h: a pillar above it is fixed. Default 0.9.
    #[serde(default = "eps_high")]
    pub eps_high: f64,
    /// Intensity of a new hypothesis (between ε_l and ε_h). Default 0.3.
    #[serde(default = "initial")]
    pub initial: f64,
    /// Rise of a paired pillar's intensity per scan. Default 0.1.
    #[serde(default = "step")]
    pub increase: f64,
    /// Fall of a lowered hypothesis's intensity per scan. Default 0.1.
    #[serde(default = "step")]
    pub decrease: f64,
    /// ICP iterations at most. Default 30.
    #[serde(default = "iterations")]
    pub icp_iterations: usize,
    /// Largest RMS of an alignment taken as a success, metres. Default 0.5.
    #[serde(default = "max_rms")]
    pub icp_max_rms_m: f64,
    /// Noise of an alignment (1σ), metres: the sonar measurement's noise of eqs. 28-29, which
    /// weighs an alignment against the filter's position variance (the scan's); 0 takes every
    /// alignment whole (for a filter whose variance does not cover its drift, as dead
    /// reckoning's does not cover the current). Default 0.3.
    #[serde(default = "icp_sigma")]
    pub icp_sigma_m: f64,
    /// Fewest pairs ICP aligns on. Default 2.
    #[serde(default = "min_pairs")]
    pub min_pairs: usize,
    /// Fewest pairs ICP estimates a rotation from (fewer: a translation only). Default 3.
    #[serde(default = "rotation_pairs")]
    pub rotation_pairs: usize,
    /// Largest rotation of an alignment taken, degrees. Default 5.
    #[serde(default = "max_rotation")]
    pub max_rotation_deg: f64,
    /// Largest move of a paired measurement by an alignment taken, metres. Default 1.5.
    #[serde(default = "max_translation")]
    pub max_translation_m: f64,
    /// Two map pillars closer than this are merged, metres (below the closest real pillars'
    /// spacing, 1.6 m, by more than the map's noise). Default 1.0.
    #[serde(default = "merge")]
    pub merge_m: f64,
    /// Where north 0, east 0 lies (latitude, longitude), degrees. Default the simulator's.
    #[serde(default = "origin")]
    pub origin_deg: [f64; 2],
}

fn radius() -> f64 {
    0.2
}
fn pillar() -> i32 {
    PILLAR
}
fn absolute() -> String {
    "absolute".into()
}
fn eps_m() -> f64 {
    0.5
}
fn gate() -> f64 {
    1.5
}
fn assoc() -> f64 {
    0.8
}
fn unassoc() -> f64 {
    1.2
}
fn eps_low() -> f64 {
    0.1
}
fn eps_high() -> f64 {
    0.9
}
fn initial() -> f64 {
    0.3
}
fn step() -> f64 {
    0.1
}
fn iterations() -> usize {
    30
}
fn max_rms() -> f64 {
    0.5
}
fn min_pairs() -> usize {
    2
}
fn icp_sigma() -> f64 {
    0.3
}
fn rotation_pairs() -> usize {
    3
}
fn max_rotation() -> f64 {
    5.0
}
fn max_translation() -> f64 {
    1.5
}
fn merge() -> f64 {
    1.0
}
fn origin() -> [f64; 2] {
    ORIGIN_DEG
}

/// The radius model (Section III-C-3): the candidate's strongest hit, `radius` further from
/// where the ROV saw it. None for a candidate without hits.
pub fn measured_centre(c: &Candidate, radius: f64) -> Option<[f64; 2]> {
    let p = c
        .points
        .iter()
        .max_by(|a, b| a.intensity.total_cmp(&b.intensity))?;
    let d = [p.north_m - p.from[0], p.east_m - p.from[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if len.is_nan() || len <= 0.0 {
        return Some([p.north_m, p.east_m]);
    }
    Some([
        p.north_m + radius * d[0] / len,
        p.east_m + radius * d[1] / len,
    ])
}

const SCANS: In<Scan> = In::new("scans", "scans with classified candidates (odometry frame)");
const POSE: Out<NavState> = Out::new("pose", "the pose in the map frame after each scan");
const CORRECTIONS: Out<PoseCorrection> = Out::new(
    "corrections",
    "each successful alignment as the position filter's sonar measurement",
);
const MAP: Out<PillarMap> = Out::new("map", "the pillar map with every pillar's hits, at the end");

pub struct PillarMapNode {
    mapper: PillarMapper,
    radius: f64,
    label: i32,
    mode: Mode,
    icp_var: f64,
    frame: LocalFrame,
    last: Option<Timestamp>,
    aligned: u64,
    unaligned: u64,
}

impl Operator for PillarMapNode {
    const NAME: &'static str = "slam.pillar_map";
    const SUMMARY: &'static str =
        "Pillar map by ICP of each scan's pillars, with confirmed and removed hypotheses";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![SCANS.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![POSE.spec(), CORRECTIONS.spec(), MAP.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::in_range("radius_m", c.radius_m, 0.0, 5.0)?;
        for (k, v) in [
            ("gate_m", c.gate_m),
            ("assoc_m", c.assoc_m),
            ("unassoc_m", c.unassoc_m),
            ("icp_max_rms_m", c.icp_max_rms_m),
            ("max_rotation_deg", c.max_rotation_deg),
            ("max_translation_m", c.max_translation_m),
            ("merge_m", c.merge_m),
        ] {
            check::positive(k, v)?;
        }
        for (k, v) in [
            ("eps_m", c.eps_m),
            ("eps_low", c.eps_low),
            ("eps_high", c.eps_high),
            ("initial", c.initial),
            ("increase", c.increase),
            ("decrease", c.decrease),
        ] {
            check::in_range(k, v, 0.0, 1.0)?;
        }
        if !(c.eps_low < c.initial && c.initial < c.eps_high) {
            return Err(ConfigError::key(
                "initial",
                format!(
                    "a new hypothesis's intensity must lie between ε_l ({}) and ε_h ({}), got {}",
                    c.eps_low, c.eps_high, c.initial
                ),
            ));
        }
        let mode = match c.mode.as_str() {
            "compose" => Mode::Compose,
            "absolute" => Mode::Absolute,
            "corrected" => Mode::Corrected,
            other => {
                return Err(ConfigError::key(
                    "mode",
                    format!("unknown mode \"{other}\": \"compose\", \"absolute\" or \"corrected\""),
                ))
            }
        };
        check::count_in("icp_iterations", c.icp_iterations, 1, 10_000)?;
        check::non_negative("icp_sigma_m", c.icp_sigma_m)?;
        check::count_in("min_pairs", c.min_pairs, 1, 1000)?;
        check::count_in("rotation_pairs", c.rotation_pairs, 2, 1000)?;
        let params = Params {
            eps_m: c.eps_m,
            gate_m: c.gate_m,
            assoc_m: c.assoc_m,
            unassoc_m: c.unassoc_m,
            eps_low: c.eps_low,
            eps_high: c.eps_high,
            initial: c.initial,
            increase: c.increase,
            decrease: c.decrease,
            icp_iterations: c.icp_iterations,
            icp_tolerance_m: 1e-4,
            icp_max_rms_m: c.icp_max_rms_m,
            min_pairs: c.min_pairs,
            rotation_pairs: c.rotation_pairs,
            max_rotation_rad: c.max_rotation_deg.to_radians(),
            max_translation_m: c.max_translation_m,
            merge_m: c.merge_m,
        };
        Ok(NodeImpl::Process(Box::new(PillarMapNode {
            mapper: PillarMapper::new(params),
            radius: c.radius_m,
            label: c.pillar_label,
            mode,
            icp_var: c.icp_sigma_m.powi(2),
            frame: LocalFrame::new(c.origin_deg[0], c.origin_deg[1]),
            last: None,
            aligned: 0,
            unaligned: 0,
        })))
    }
}

#[async_trait]
impl Process for PillarMapNode {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let s = msg.as_ref(&SCANS)?;
        let centres: Vec<[f64; 2]> = s
            .candidates
            .iter()
            .filter(|c| c.class == Some(self.label))
            .filter_map(|c| measured_centre(c, self.radius))
            .filter(|q| q[0].is_finite() && q[1].is_finite())
            .collect();
        // The Kalman gain of the alignment against the filter's variance; whole without one.
        let gain = s
            .position_var_m2
            .filter(|v| v.is_finite() && *v >= 0.0)
            .map_or(1.0, |v| {
                if self.icp_var > 0.0 {
                    v / (v + self.icp_var)
                } else {
                    1.0
                }
            });
        let (step, moved) = self.mapper.step(&centres, self.mode, gain);
        if step.icp.is_some() {
            self.aligned += 1;
        } else {
            self.unaligned += 1;
        }
        let corrected = moved.pose(s.pose);
        self.last = Some(s.time);
        let (lat, lon, _) = self.frame.to_geodetic([corrected[0], corrected[1], 0.0]);
        let mut nav = NavState::at(s.time, lat, lon, corrected[0], corrected[1]);
        nav.heading_deg = Some(corrected[2].to_degrees().rem_euclid(360.0));
        out.send(&POSE, s.time, nav).await;
        if step.icp.is_some() {
            let c = PoseCorrection {
                time: s.time,
                corrected,
                odometry: s.pose,
            };
            out.send(&CORRECTIONS, s.time, c).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        let Some(time) = self.last else {
            return Ok(());
        };
        tracing::info!(
            "slam.pillar_map: {} scan(s) aligned by ICP, {} not (too few pillars or too large a residual); {} pillar(s) in the map",
            self.aligned,
            self.unaligned,
            self.mapper.pillars.len()
        );
        let map = PillarMap {
            time,
            pillars: self
                .mapper
                .pillars
                .iter()
                .map(|p| MappedPillar {
                    north_m: p.centre[0],
                    east_m: p.centre[1],
                    intensity: p.intensity,
                    fixed: p.fixed,
                    hits: p.hits.clone(),
                })
                .collect(),
            aligned: self.aligned,
            unaligned: self.unaligned,
        };
        out.send(&MAP, time, map).await;
        Ok(())
    }
}
