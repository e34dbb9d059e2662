//! `eval.trajectory`: the pose error of an estimate against the truth over time, the measure
//! of the FastSLAM-on-walls paper's Fig. 5 (distance between estimated and true position):
//! mean, median, largest and percentiles, as JSON and a table; both trajectories in the TUM
//! format (`time x y z qx qy qz qw`, x north, y east, z 0, heading as a yaw quaternion) that
//! SLAM evaluation tools read.
//!
//! Each estimate is compared with the latest true pose at or before its time (inputs are
//! merged in sensor-time order, truth first on ties). Without a `truth` input (a live run)
//! the estimate alone is written: its TUM file, the figure's path and map, and the number of
//! poses in the JSON, with no errors.

use super::trajectory_plot::{render, Plot};
use crate::msg::{MapPoint, NavState, PointMap};
use crate::sinks::{save_png, write_file};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{
    BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Outputs, PortSpec,
    Process, Received,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Parameters of `eval.trajectory`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The error summary (JSON), relative to the graph file. Required.
    pub json_path: String,
    /// The estimate in TUM format (`time x y z qx qy qz qw`), relative to the graph file;
    /// none when absent.
    #[serde(default)]
    pub tum_estimate_path: Option<String>,
    /// The truth in TUM format (`time x y z qx qy qz qw`), relative to the graph file; none
    /// when absent.
    #[serde(default)]
    pub tum_truth_path: Option<String>,
    /// The paper's Fig. 5 as PNG: both paths with the
    /// landmark map from the `map` input, and the error over time; none when absent.
    #[serde(default)]
    pub png_path: Option<String>,
    /// The figure's title: what ran (the graph, the seed). Default: the node's id.
    #[serde(default)]
    pub title: Option<String>,
}

/// The error summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrajectoryError {
    pub poses: usize,
    pub mean_m: f64,
    pub median_m: f64,
    pub p90_m: f64,
    pub p95_m: f64,
    pub max_m: f64,
    /// (time s since the first estimate, error m) of every estimate.
    pub series: Vec<[f64; 2]>,
    /// The consistency of the estimates that carry a position covariance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nees: Option<Nees>,
}

/// The normalised estimation error squared of the position, e = (x̂ − x)ᵀ P⁻¹ (x̂ − x), over
/// the estimates that give P: a consistent filter's e follows χ² with 2 degrees of freedom,
/// so 95 % of them fall within [χ²₂(0.025), χ²₂(0.975)] = [0.051, 7.38].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Nees {
    pub poses: usize,
    pub mean: f64,
    /// The two-sided 95 % bounds of a single pose's NEES.
    pub bounds: [f64; 2],
    /// Fractions of the poses within the bounds, and above the upper one (over-confident).
    pub within: f64,
    pub above: f64,
    /// (time s, NEES) of every estimate with a covariance.
    pub series: Vec<[f64; 2]>,
}

/// The NEES summary of (time, NEES) pairs; None when there are none.
pub fn summarise_nees(series: Vec<[f64; 2]>) -> Option<Nees> {
    if series.is_empty() {
        return None;
    }
    let bounds = [
        crate::slam::chi2::quantile(0.025, 2),
        crate::slam::chi2::quantile(0.975, 2),
    ];
    let n = series.len() as f64;
    let within = series
        .iter()
        .filter(|s| s[1] >= bounds[0] && s[1] <= bounds[1])
        .count() as f64;
    let above = series.iter().filter(|s| s[1] > bounds[1]).count() as f64;
    Some(Nees {
        poses: series.len(),
        mean: series.iter().map(|s| s[1]).sum::<f64>() / n,
        bounds,
        within: within / n,
        above: above / n,
        series,
    })
}

/// The NEES of an estimate against the truth, where the estimate gives its covariance (and
/// the covariance is positive definite).
pub fn nees(est: &NavState, truth: &NavState) -> Option<f64> {
    let [nn, ne, en, ee] = est.position_cov_m2?;
    let c = nalgebra::Matrix2::new(nn, ne, en, ee);
    let e = nalgebra::Vector2::new(est.north_m - truth.north_m, est.east_m - truth.east_m);
    let ch = c.cholesky()?;
    Some(e.dot(&ch.solve(&e)))
}

/// Summary of position errors over time.
pub fn summarise(series: Vec<[f64; 2]>) -> TrajectoryError {
    let mut e: Vec<f64> = series.iter().map(|s| s[1]).collect();
    e.sort_by(f64::total_cmp);
    let q = |f: f64| {
        if e.is_empty() {
            0.0
        } else {
            e[((e.len() - 1) as f64 * f).round() as usize]
        }
    };
    TrajectoryError {
        poses: e.len(),
        mean_m: if e.is_empty() {
            0.0
        } else {
            e.iter().sum::<f64>() / e.len() as f64
        },
        median_m: q(0.5),
        p90_m: q(0.9),
        p95_m: q(0.95),
        max_m: e.last().copied().unwrap_or(0.0),
        series,
        nees: None,
    }
}

fn tum_line(s: &mut String, n: &NavState) {
    let yaw = n.heading_deg.unwrap_or(0.0).to_radians();
    let _ = writeln!(
        s,
        "{:.9} {:.4} {:.4} 0 0 0 {:.9} {:.9}",
        n.time.0 as f64 * 1e-9,
        n.north_m,
        n.east_m,
        (yaw / 2.0).sin(),
        (yaw / 2.0).cos()
    );
}

pub struct EvalTrajectory {
    json: PathBuf,
    tum: [Option<PathBuf>; 2],
    png: Option<PathBuf>,
    title: String,
    /// (north, east) of the estimates and of the truth at each.
    paths: [Vec<[f64; 2]>; 2],
    map: Vec<MapPoint>,
    truth: Option<NavState>,
    /// A `truth` input is connected.
    judged: bool,
    series: Vec<[f64; 2]>,
    nees: Vec<[f64; 2]>,
    t0: Option<i64>,
    text: [String; 2],
}

const TRUTH: In<NavState> = In::new(
    "truth",
    "the true poses (optional: without, the estimate alone)",
)
.optional();
const ESTIMATE: In<NavState> = In::new("estimate", "the estimated poses");
const MAP: In<PointMap> = In::new("map", "a landmark map to draw").optional();

impl Operator for EvalTrajectory {
    const NAME: &'static str = "eval.trajectory";
    const SUMMARY: &'static str =
        "Position error of an estimated trajectory against the truth (JSON, TUM files)";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![TRUTH.spec(), ESTIMATE.spec(), MAP.spec()]
    }

    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        Ok(NodeImpl::Process(Box::new(EvalTrajectory {
            json: ctx.resolve_path(&c.json_path),
            tum: [
                c.tum_estimate_path.map(|p| ctx.resolve_path(&p)),
                c.tum_truth_path.map(|p| ctx.resolve_path(&p)),
            ],
            png: c.png_path.map(|p| ctx.resolve_path(&p)),
            title: c.title.unwrap_or_else(|| ctx.node.clone()),
            paths: [Vec::new(), Vec::new()],
            map: Vec::new(),
            truth: None,
            judged: true,
            series: Vec::new(),
            nees: Vec::new(),
            t0: None,
            text: [String::new(), String::new()],
        })))
    }
}

#[async_trait]
impl Process for EvalTrajectory {
    /// A bad output path fails the run before the survey, not after it.
    async fn on_start(&mut self, info: &NodeInfo) -> Result<(), OpError> {
        self.judged = info.inputs.iter().any(|e| e.port == 0);
        {
            let files = [
                Some(&self.json),
                self.tum[0].as_ref(),
                self.tum[1].as_ref(),
                self.png.as_ref(),
            ];
            for p in files.into_iter().flatten() {
                crate::sinks::check_writable(p)?;
            }
            Ok(())
        }
    }

    async fn on_message(&mut self, msg: Received, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(map) = msg.on(&MAP)? {
            self.map = map.landmarks.clone();
            return Ok(());
        }
        if let Some(truth) = msg.on(&TRUTH)? {
            self.truth = Some((*truth).clone());
            return Ok(());
        }
        let n = msg.as_ref(&ESTIMATE)?;
        if !self.judged {
            self.paths[0].push([n.north_m, n.east_m]);
            tum_line(&mut self.text[0], n);
            return Ok(());
        }
        let Some(t) = &self.truth else {
            return Ok(());
        };
        let t0 = *self.t0.get_or_insert(n.time.0);
        let err = ((n.north_m - t.north_m).powi(2) + (n.east_m - t.east_m).powi(2)).sqrt();
        let at = (n.time.0 - t0) as f64 * 1e-9;
        self.series.push([at, err]);
        if let Some(e) = nees(n, t) {
            self.nees.push([at, e]);
        }
        self.paths[0].push([n.north_m, n.east_m]);
        self.paths[1].push([t.north_m, t.east_m]);
        tum_line(&mut self.text[0], n);
        let t = t.clone();
        tum_line(&mut self.text[1], &t);
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        if let Some(path) = &self.png {
            let img = render(&Plot {
                title: &self.title,
                truth: &self.paths[1],
                estimate: &self.paths[0],
                map: &self.map,
                errors: std::slice::from_ref(&self.series),
            });
            save_png(img.into(), path)?;
        }
        if !self.judged {
            let poses = self.paths[0].len();
            eprintln!("trajectory of {poses} poses written; no truth to measure its error against");
            let json = serde_json::json!({ "poses": poses, "truth": false });
            write_file(&self.json, format!("{json:#}"))?;
            if let Some(p) = &self.tum[0] {
                write_file(p, &self.text[0])?;
            }
            return Ok(());
        }
        let mut s = summarise(std::mem::take(&mut self.series));
        s.nees = summarise_nees(std::mem::take(&mut self.nees));
        eprintln!(
            "trajectory error over {} poses: mean {:.2} m, median {:.2} m, 90% {:.2} m, 95% {:.2} m, max {:.2} m",
            s.poses, s.mean_m, s.median_m, s.p90_m, s.p95_m, s.max_m
        );
        if let Some(n) = &s.nees {
            eprintln!(
                "position NEES over {} poses: mean {:.2} (2 for a consistent filter), {:.0} % within the 95 % bounds [{:.3}, {:.2}], {:.0} % above",
                n.poses,
                n.mean,
                100.0 * n.within,
                n.bounds[0],
                n.bounds[1],
                100.0 * n.above
            );
        }
        let json = serde_json::to_string_pretty(&s).unwrap_or_default();
        write_file(&self.json, json)?;
        for (path, text) in self.tum.iter().zip(&self.text) {
            if let Some(p) = path {
                write_file(p, text)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_has_the_order_statistics() {
        let s = summarise((0..=10).map(|k| [k as f64, k as f64]).collect());
        assert_eq!(s.poses, 11);
        assert_eq!(s.mean_m, 5.0);
        assert_eq!(s.median_m, 5.0);
        assert_eq!(s.p90_m, 9.0);
        assert_eq!(s.max_m, 10.0);
        let empty = summarise(Vec::new());
        assert_eq!((empty.poses, empty.max_m), (0, 0.0));
    }

    #[test]
    fn the_nees_of_an_error_of_one_sigma_on_each_axis_is_two() {
        let t = NavState::at(sonarflow_runtime::Timestamp(0), 0.0, 0.0, 0.0, 0.0);
        let mut e = NavState::at(sonarflow_runtime::Timestamp(0), 0.0, 0.0, 2.0, -3.0);
        e.position_cov_m2 = Some([4.0, 0.0, 0.0, 9.0]);
        assert!((nees(&e, &t).unwrap() - 2.0).abs() < 1e-12);
        e.position_cov_m2 = None;
        assert!(nees(&e, &t).is_none());
        let s = summarise_nees(vec![[0.0, 0.01], [1.0, 1.0], [2.0, 2.0], [3.0, 100.0]]).unwrap();
        assert_eq!((s.within, s.above), (0.5, 0.25));
        assert!((s.bounds[1] - 7.378).abs() < 1e-3);
    }

    #[test]
    fn tum_lines_carry_the_yaw_as_a_quaternion() {
        let mut n = NavState::at(
            sonarflow_runtime::Timestamp(1_500_000_000),
            0.0,
            0.0,
            1.0,
            2.0,
        );
        n.heading_deg = Some(90.0);
        let mut s = String::new();
        tum_line(&mut s, &n);
        assert_eq!(
            s,
            "1.500000000 1.0000 2.0000 0 0 0 0.707106781 0.707106781\n"
        );
    }
}
