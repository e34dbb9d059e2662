//! `fls.submaps`: the submaps of Section 3.2. The FLS and PS points are gathered into submaps
//! `length_m` long along the track (2 m in the paper: two PS sweeps at 0.1-0.2 m/s), and each
//! submap's FLS points are cut into vertical sectional slices `slice_m` wide (0.08 m), each
//! starting half a width after the last.
//!
//! Choices where the paper is silent: a submap starts every half length, so consecutive
//! submaps overlap by half; each answers for its central half (`own_x0_m`..`own_x1_m`), so an
//! object near a boundary is whole in one of them. A submap is complete, and sent, once the
//! vehicle has passed its far end: both sonars only see ahead of the vehicle. Points behind
//! every open submap are let go, so memory stays flat over a survey.

use super::fuse::slices;
use crate::msg::{Cloud, Submap};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received, Timestamp,
};

/// Parameters of `fls.submaps`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Submap length along the track, metres. Default 2 (the paper's).
    #[serde(default = "length")]
    pub length_m: f64,
    /// Width of a sectional slice, metres. Default 0.08 (the paper's).
    #[serde(default = "slice")]
    pub slice_m: f64,
}

fn length() -> f64 {
    2.0
}
fn slice() -> f64 {
    0.08
}

pub struct Submaps {
    c: Config,
    fls: Vec<[f64; 3]>,
    ps: Vec<[f64; 3]>,
    /// The next submap to send.
    next: Option<i64>,
    /// The latest vehicle position of each input.
    at: [Option<f64>; 2],
    predicted: Option<f64>,
    time: Timestamp,
}

const FLS: In<Cloud> = In::new("fls", "FLS points (fls.edges)");
const PS: In<Cloud> = In::new("ps", "PS points (ps.profile)");
const SUBMAPS: Out<Submap> = Out::new("submaps", "each submap once the vehicle has passed it");

impl Operator for Submaps {
    const NAME: &'static str = "fls.submaps";
    const SUMMARY: &'static str =
        "FLS and PS points gathered into 2 m submaps cut into 0.08 m sectional slices";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![FLS.spec(), PS.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![SUBMAPS.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("length_m", c.length_m)?;
        check::positive("slice_m", c.slice_m)?;
        check::not_above("slice_m", c.slice_m, "length_m", c.length_m)?;
        Ok(NodeImpl::Process(Box::new(Submaps {
            c,
            fls: Vec::new(),
            ps: Vec::new(),
            next: None,
            at: [None, None],
            predicted: None,
            time: Timestamp(0),
        })))
    }
}

impl Submaps {
    fn step(&self) -> f64 {
        self.c.length_m / 2.0
    }

    /// Submap m: [m × L/2, m × L/2 + L).
    fn submap(&self, m: i64) -> Submap {
        let (l, x0) = (self.c.length_m, m as f64 * self.step());
        let x1 = x0 + l;
        let inside = |p: &&[f64; 3]| p[0] >= x0 && p[0] < x1;
        let fls: Vec<[f64; 3]> = self.fls.iter().filter(inside).copied().collect();
        let ps: Vec<[f64; 3]> = self.ps.iter().filter(inside).copied().collect();
        let (y0, y1) = fls
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p[1]), b.max(p[1]))
            });
        Submap {
            time: self.time,
            index: m,
            x0_m: x0,
            x1_m: x1,
            own_x0_m: x0 + l / 4.0,
            own_x1_m: x1 - l / 4.0,
            slices: slices(y0, y1, self.c.slice_m)
                .into_iter()
                .map(|(a, b)| [a, b])
                .collect(),
            fls,
            ps,
            predicted_slope_deg: self.predicted,
        }
    }

    /// Sends every submap the vehicle has passed (all that hold points at the end).
    async fn send_passed(&mut self, out: &mut Outputs, end: bool) {
        let Some(mut m) = self.next else {
            return;
        };
        let vehicle = match self.at {
            [Some(a), Some(b)] => a.min(b),
            [Some(a), None] | [None, Some(a)] => a,
            [None, None] => return,
        };
        let last = self
            .fls
            .iter()
            .chain(&self.ps)
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max);
        // Empty submaps are skipped, not walked through one by one (a position far ahead
        // would otherwise take as long as the distance).
        let first = self
            .fls
            .iter()
            .chain(&self.ps)
            .map(|p| p[0])
            .fold(f64::INFINITY, f64::min);
        let from = if first.is_finite() { first } else { vehicle };
        m = m.max(((from / self.step()).clamp(-1e12, 1e12).floor() as i64).saturating_sub(1));
        loop {
            let x1 = m as f64 * self.step() + self.c.length_m;
            let passed = vehicle >= x1;
            if !(passed || end && m as f64 * self.step() <= last) {
                break;
            }
            let s = self.submap(m);
            out.send(&SUBMAPS, self.time, s).await;
            m += 1;
            // Nothing before the next submap's start is needed again.
            let keep = m as f64 * self.step();
            self.fls.retain(|p| p[0] >= keep);
            self.ps.retain(|p| p[0] >= keep);
        }
        self.next = Some(m);
    }
}

#[async_trait]
impl Process for Submaps {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        self.time = msg.time();
        let (k, cloud) = match msg.on(&FLS)? {
            Some(c) => (0, c),
            None => (1, msg.on(&PS)?.ok_or_else(|| OpError::new("no input"))?),
        };
        if cloud.predicted_slope_deg.is_some() {
            self.predicted = cloud.predicted_slope_deg;
        }
        if !cloud.vehicle_x_m.is_finite() {
            return Err(OpError::new(format!(
                "fls.submaps: a cloud's vehicle position is {} (not finite)",
                cloud.vehicle_x_m
            )));
        }
        let target = if k == 0 { &mut self.fls } else { &mut self.ps };
        target.extend(
            cloud
                .points
                .iter()
                .map(|p| p.p)
                .filter(|p| p.iter().all(|v| v.is_finite())),
        );
        self.at[k] = Some(cloud.vehicle_x_m);
        if self.next.is_none() {
            // The first submap is the one holding the vehicle's start.
            self.next = Some((cloud.vehicle_x_m / self.step()).floor() as i64 - 1);
        }
        self.send_passed(out, false).await;
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        self.send_passed(out, true).await;
        Ok(())
    }
}
