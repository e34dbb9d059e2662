//! Section IV-A steps 4 and 5 of *Sonar-based FastSLAM in an Underwater Environment Using Walls as
//! Features*, as two operators:
//!
//! - `msis.wall_heuristics` (step 4): the candidates the classifier kept are cut into
//!   segments of adjacent beams whose ranges do not jump; segments shorter than `min_points`
//!   are removed: very short walls, and points with a large jump to both neighbours (they end
//!   up alone). The rest pass on.
//! - `msis.group` (step 5): adjacent wall points are grouped into one observation each, a
//!   cloud of points for FastSLAM. Each point keeps how long before the group's last point it
//!   was seen, so FastSLAM can take it from the pose of its own time.
//!
//! The paper gives the rules but no numbers: `max_jump_m` (2 m), `max_step_deg` (9°, one
//! sonar step with slack) and `min_points` (3) are ours. Both steps work one revolution at a
//! time (closed where the bearing wraps from +180° to −180°, so a wall straight behind is cut
//! in two) and at the end of the stream. [`Grouper`] is the two in one, for code that calls
//! the chain directly.

use crate::msg::{WallCandidate, WallObservation};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};

/// Parameters of `msis.wall_heuristics` and `msis.group` (give both the same).
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Largest range step between neighbouring wall points of one segment, metres. Default 2.
    #[serde(default = "jump")]
    pub max_jump_m: f64,
    /// Fewest points a segment keeps (step 4; step 5 keeps every group). Default 3.
    #[serde(default = "min_points")]
    pub min_points: usize,
    /// Largest bearing step between neighbouring points, degrees (one sonar step, with
    /// slack). Default 9.
    #[serde(default = "step")]
    pub max_step_deg: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            max_jump_m: jump(),
            min_points: min_points(),
            max_step_deg: step(),
        }
    }
}

fn jump() -> f64 {
    2.0
}
fn min_points() -> usize {
    3
}
fn step() -> f64 {
    9.0
}

/// Cuts a run of candidates (in scan order) into segments; returns those long enough.
pub fn segments(c: &[WallCandidate], cfg: &Config) -> Vec<Vec<WallCandidate>> {
    let mut out: Vec<Vec<WallCandidate>> = Vec::new();
    let mut cur: Vec<WallCandidate> = Vec::new();
    let max_step = cfg.max_step_deg.to_radians();
    for p in c {
        let joins = cur.last().is_some_and(|q| {
            let mut d = (p.bearing_rad - q.bearing_rad).abs();
            if d > std::f64::consts::PI {
                d = std::f64::consts::TAU - d;
            }
            d <= max_step && (p.range_m - q.range_m).abs() <= cfg.max_jump_m
        });
        if !joins && !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        cur.push(p.clone());
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out.retain(|s| s.len() >= cfg.min_points);
    out
}

/// One segment as an observation: time of its last point, each point's range, bearing and
/// age.
pub fn observation(seg: &[WallCandidate]) -> WallObservation {
    let time = seg.last().map(|p| p.time).unwrap_or_default();
    let points = seg
        .iter()
        .map(|p| [p.range_m, p.bearing_rad, (time.0 - p.time.0) as f64 * 1e-9])
        .collect();
    WallObservation { time, points }
}

/// Step 4: the candidates of the segments long enough, in scan order.
pub fn heuristics(run: &[WallCandidate], cfg: &Config) -> Vec<WallCandidate> {
    segments(run, cfg).concat()
}

/// Step 5: the points that passed step 4 grouped into observations (every segment, however
/// short: step 4 has judged them).
pub fn group(kept: &[WallCandidate], cfg: &Config) -> Vec<WallObservation> {
    let any = Config {
        min_points: 1,
        ..cfg.clone()
    };
    segments(kept, &any)
        .iter()
        .map(|s| observation(s))
        .collect()
}

/// Candidates collected one revolution at a time.
#[derive(Debug, Default)]
pub struct Revolutions {
    run: Vec<WallCandidate>,
}

impl Revolutions {
    /// Takes a candidate; returns the previous revolution when this one starts a new one.
    pub fn push(&mut self, c: &WallCandidate) -> Option<Vec<WallCandidate>> {
        let wraps = self
            .run
            .last()
            .is_some_and(|q| c.bearing_rad < q.bearing_rad - std::f64::consts::PI);
        let done = wraps.then(|| std::mem::take(&mut self.run));
        self.run.push(c.clone());
        done
    }

    /// The revolution in progress.
    pub fn finish(&mut self) -> Vec<WallCandidate> {
        std::mem::take(&mut self.run)
    }
}

/// Steps 4 and 5 together over candidates in scan order.
#[derive(Debug, Default)]
pub struct Grouper {
    pub cfg: Config,
    revolutions: Revolutions,
}

impl Grouper {
    pub fn new(cfg: Config) -> Self {
        Grouper {
            cfg,
            revolutions: Revolutions::default(),
        }
    }

    fn close(&self, run: &[WallCandidate]) -> (Vec<WallObservation>, usize) {
        let kept = heuristics(run, &self.cfg);
        (group(&kept, &self.cfg), run.len() - kept.len())
    }

    /// Takes a candidate; returns the observations of the revolution it closes, and how
    /// many candidates the heuristics removed from it.
    pub fn push(&mut self, c: &WallCandidate) -> (Vec<WallObservation>, usize) {
        match self.revolutions.push(c) {
            Some(run) => self.close(&run),
            None => (Vec::new(), 0),
        }
    }

    /// Closes the current revolution.
    pub fn finish(&mut self) -> (Vec<WallObservation>, usize) {
        let run = self.revolutions.finish();
        self.close(&run)
    }
}

fn check_config(cfg: &Config) -> Result<(), ConfigError> {
    check::at_least("min_points", cfg.min_points, 1)?;
    check::positive("max_jump_m", cfg.max_jump_m)?;
    check::positive("max_step_deg", cfg.max_step_deg)
}

/// What a node does with each closed revolution.
#[derive(Clone, Copy, Debug)]
enum Step {
    Heuristics,
    Group,
}

/// The node of `msis.wall_heuristics` and `msis.group`: one revolution at a time.
struct PerRevolution {
    cfg: Config,
    step: Step,
    revolutions: Revolutions,
}

impl PerRevolution {
    fn node(cfg: Config, step: Step) -> Result<NodeImpl, ConfigError> {
        check_config(&cfg)?;
        Ok(NodeImpl::Process(Box::new(PerRevolution {
            cfg,
            step,
            revolutions: Revolutions::default(),
        })))
    }

    async fn close(&self, run: Vec<WallCandidate>, out: &mut Outputs) {
        match self.step {
            Step::Heuristics => {
                let kept = heuristics(&run, &self.cfg);
                out.discard((run.len() - kept.len()) as u64);
                for c in kept {
                    out.send(&WALLS, c.time, c).await;
                }
            }
            Step::Group => {
                for o in group(&run, &self.cfg) {
                    out.send(&OBSERVATIONS, o.time, o).await;
                }
            }
        }
    }
}

#[async_trait]
impl Process for PerRevolution {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        // Both steps' input is named `walls`.
        let c = msg.as_ref(&WALLS_IN)?;
        if let Some(run) = self.revolutions.push(c) {
            self.close(run, out).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, out: &mut Outputs) -> Result<(), OpError> {
        let run = self.revolutions.finish();
        self.close(run, out).await;
        Ok(())
    }
}

/// `msis.wall_heuristics` (step 4).
pub struct WallHeuristics;

const WALLS_IN: In<WallCandidate> = In::new("walls", "the candidates classified as walls");
const WALLS: Out<WallCandidate> = Out::new(
    "walls",
    "the candidates of segments long enough, once per revolution",
);
const GROUP_IN: In<WallCandidate> = In::new("walls", "wall points (from msis.wall_heuristics)");
const OBSERVATIONS: Out<WallObservation> =
    Out::new("observations", "one per group of adjacent points");

impl Operator for WallHeuristics {
    const NAME: &'static str = "msis.wall_heuristics";
    const SUMMARY: &'static str =
        "Removes very short wall segments and points with large jumps to their neighbours";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![WALLS_IN.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![WALLS.spec()]
    }

    fn build(cfg: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        PerRevolution::node(cfg, Step::Heuristics)
    }
}

/// `msis.group` (step 5).
pub struct Group;

impl Operator for Group {
    const NAME: &'static str = "msis.group";
    const SUMMARY: &'static str = "Groups adjacent wall points into point-cloud observations";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![GROUP_IN.spec()]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![OBSERVATIONS.spec()]
    }

    fn build(cfg: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        PerRevolution::node(cfg, Step::Group)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sonarflow_runtime::Timestamp;

    fn cand(k: i64, range_m: f64) -> WallCandidate {
        WallCandidate {
            time: Timestamp(k),
            bearing_rad: (k as f64 * 6.0).to_radians(),
            bin: 0,
            range_m,
            features: None,
            truth_is_wall: None,
        }
    }

    #[test]
    fn short_segments_and_lone_jumps_are_removed() {
        let cfg = Config {
            max_jump_m: 2.0,
            min_points: 3,
            max_step_deg: 9.0,
        };
        // A wall at 10 m over 5 beams, a lone point at 30 m, a 2-point stub at 20 m, then a
        // beam gap and a wall at 12 m over 4 beams.
        let mut c: Vec<WallCandidate> = (0..5).map(|k| cand(k, 10.0 + 0.2 * k as f64)).collect();
        c.push(cand(5, 30.0));
        c.push(cand(6, 20.0));
        c.push(cand(7, 20.5));
        c.extend((10..14).map(|k| cand(k, 12.0)));
        let s = segments(&c, &cfg);
        let lens: Vec<usize> = s.iter().map(Vec::len).collect();
        assert_eq!(lens, [5, 4]);
        assert_eq!(s[1][0].time, Timestamp(10));
    }

    #[test]
    fn groups_close_at_each_revolution_and_points_keep_their_age() {
        let mut g = Grouper::new(Config::default());
        // Beams every 0.1 s from -30° to +30° see a wall at 10 m; then the bearing wraps.
        let at = |k: i64, deg: f64| WallCandidate {
            time: Timestamp(k * 100_000_000),
            bearing_rad: deg.to_radians(),
            ..cand(0, 10.0)
        };
        for k in 0..11 {
            assert!(g.push(&at(k, -30.0 + 6.0 * k as f64)).0.is_empty());
        }
        assert!(g.push(&at(11, 170.0)).0.is_empty());
        let (obs, removed) = g.push(&at(12, -170.0));
        assert_eq!(
            (obs.len(), removed),
            (1, 1),
            "the lone point at 170° is removed"
        );
        let o = &obs[0];
        assert_eq!(o.time, Timestamp(1_000_000_000));
        assert_eq!(o.points.len(), 11);
        assert!((o.points[0][2] - 1.0).abs() < 1e-12 && o.points[10][2] == 0.0);
        assert!((o.points[0][1] + 30f64.to_radians()).abs() < 1e-12);
        let (rest, removed) = g.finish();
        assert_eq!((rest.len(), removed), (0, 1));
    }
}
