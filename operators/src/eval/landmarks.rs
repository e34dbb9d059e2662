//! `eval.landmarks`: detections against ground truth with the paper's measures (Tables IV, V).
//!
//! Detections from overlapping batches that lie within `merge_m` of each other are one
//! landmark (the one seen by most swaths stands for it). Then detections and truth are matched
//! one to one, nearest pairs first, within `gate_m`. Reported: P (truth landmarks), TP, FP, FN,
//! precision TP/(TP+FP), recall TP/P, the confusion matrix of classes normalised per true class
//! (columns sum to 1, as Table V), and position and height errors of the matches; with the
//! navigation connected, also in the navigation's own frame ([`super::nav_frame`]).

use super::nav_frame::{push_pose, to_navigation_frame, NavigationFrame, Pose};
use crate::msg::{Landmark, LandmarkClass, LandmarkList, RunningScore, StageCounts};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, NodeInfo, OpError, Operator, Out,
    Outputs, PortSpec, Process, Received,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Parameters of `eval.landmarks`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Largest distance between a detection and its true landmark, metres. Default 2.
    pub gate_m: f64,
    /// Detections closer than this are the same landmark, metres. Default 1.5.
    pub merge_m: f64,
    /// Where to write the report as JSON, relative to the graph file. Default: none.
    pub json_path: Option<String>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            gate_m: 2.0,
            merge_m: 1.5,
            json_path: None,
        }
    }
}

/// The evaluation's figures.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct LandmarkEvaluation {
    pub positives: usize,
    pub true_positives: usize,
    pub false_positives: usize,
    pub false_negatives: usize,
    pub precision: f64,
    pub recall: f64,
    /// [predicted][true], each true-class column normalised: [[E|E, E|L], [L|E, L|L]].
    pub confusion: [[f64; 2]; 2],
    pub confusion_counts: [[usize; 2]; 2],
    pub position_error_mean_m: f64,
    pub position_error_median_m: f64,
    pub position_error_max_m: f64,
    pub height_error_mean_m: f64,
    pub detections_before_merging: usize,
    /// Each false positive: where it is, its class, and how far the nearest true landmark
    /// is (NaN without truth), metres.
    pub false_positive_list: Vec<FalsePositive>,
    /// Each true landmark no detection matched: (north m, east m, class).
    pub false_negative_list: Vec<(f64, f64, String)>,
    /// The paper's count (its P = 183): every map on its own, an object seen in three
    /// overlapping maps three positives. Present when the `maps` input is connected.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub per_map: Option<PerMap>,
    /// The detector's candidates stage by stage, summed over the batches that carried them
    /// (`sss.landmarks` does): where the objects it missed were lost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stages: Option<StageCounts>,
    /// The detector scored in the navigation's own frame (see the module documentation).
    /// Present when `nav_truth` and `nav` are connected.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub in_navigation_frame: Option<NavigationFrame>,
}

/// Detection counted map by map: P is the true landmarks whose centre the map observed, TP the
/// map's detections matched one to one (nearest first, within the gate) to those, FP the
/// map's other detections.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct PerMap {
    pub maps: usize,
    pub positives: usize,
    pub true_positives: usize,
    pub false_positives: usize,
    pub precision: f64,
    pub recall: f64,
}

/// One map's share: the true landmarks it observed, and its detections.
pub struct MapShare<'a> {
    pub observed_truth: Vec<usize>,
    pub detections: &'a [Landmark],
}

/// Sums the maps' own counts (see [`PerMap`]).
pub fn per_map(truth: &[Landmark], maps: &[MapShare], gate_m: f64) -> PerMap {
    let mut out = PerMap {
        maps: maps.len(),
        ..PerMap::default()
    };
    for m in maps {
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for &i in &m.observed_truth {
            for (j, d) in m.detections.iter().enumerate() {
                let e = dist(&truth[i], d);
                if e <= gate_m {
                    pairs.push((e, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut t_used, mut d_used) = (vec![false; truth.len()], vec![false; m.detections.len()]);
        let mut tp = 0;
        for (_, i, j) in pairs {
            if !t_used[i] && !d_used[j] {
                (t_used[i], d_used[j]) = (true, true);
                tp += 1;
            }
        }
        out.positives += m.observed_truth.len();
        out.true_positives += tp;
        out.false_positives += m.detections.len() - tp;
    }
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    out.precision = ratio(out.true_positives, out.true_positives + out.false_positives);
    out.recall = ratio(out.true_positives, out.positives);
    out
}

/// The true landmarks whose centre lies in an observed cell (P(q) > 0) of `map`.
pub fn observed_by(map: &crate::msg::SonarMap, truth: &[Landmark]) -> Vec<usize> {
    let r = map.resolution_m;
    truth
        .iter()
        .enumerate()
        .filter(|(_, t)| {
            let row = (map.origin_north_m - t.north_m) / r;
            let col = (t.east_m - map.origin_east_m) / r;
            row >= 0.0
                && col >= 0.0
                && (row as usize) < map.rows
                && (col as usize) < map.cols
                && map.weight[map.index(row as usize, col as usize)] > 0.0
        })
        .map(|(i, _)| i)
        .collect()
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct FalsePositive {
    pub north_m: f64,
    pub east_m: f64,
    pub class: String,
    pub nearest_truth_m: f64,
    /// Where the nearest true landmark is and its class.
    pub nearest_truth: Option<(f64, f64, String)>,
}

/// a / b, NaN when b is 0.
fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

fn idx(c: LandmarkClass) -> usize {
    match c {
        LandmarkClass::Elevated => 0,
        LandmarkClass::Lowered => 1,
    }
}

fn dist(a: &Landmark, b: &Landmark) -> f64 {
    ((a.north_m - b.north_m).powi(2) + (a.east_m - b.east_m).powi(2)).sqrt()
}

/// The landmark already in `merged` that detection `d` repeats: the first within `merge_m`
/// (how the evaluation and `sink.geojson` merge the sightings of overlapping batches).
pub fn repeated<'a>(
    merged: impl IntoIterator<Item = &'a Landmark>,
    d: &Landmark,
    merge_m: f64,
) -> Option<usize> {
    merged.into_iter().position(|m| dist(m, d) < merge_m)
}

/// Merges repeated detections, then matches them to the truth.
pub fn evaluate(
    truth: &[Landmark],
    detections: &[Landmark],
    gate_m: f64,
    merge_m: f64,
) -> LandmarkEvaluation {
    let mut merged: Vec<Landmark> = Vec::new();
    for d in detections {
        match repeated(&merged, d, merge_m).map(|i| &mut merged[i]) {
            Some(m) => {
                if d.observing_swaths > m.observing_swaths {
                    *m = d.clone();
                }
            }
            None => merged.push(d.clone()),
        }
    }
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, t) in truth.iter().enumerate() {
        for (j, d) in merged.iter().enumerate() {
            let e = dist(t, d);
            if e <= gate_m {
                pairs.push((e, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut t_used, mut d_used) = (vec![false; truth.len()], vec![false; merged.len()]);
    let mut errors = Vec::new();
    let mut height_errors = Vec::new();
    let mut counts = [[0usize; 2]; 2];
    for (e, i, j) in pairs {
        if t_used[i] || d_used[j] {
            continue;
        }
        t_used[i] = true;
        d_used[j] = true;
        errors.push(e);
        height_errors.push((truth[i].height_m - merged[j].height_m).abs());
        counts[idx(merged[j].class)][idx(truth[i].class)] += 1;
    }
    let tp = errors.len();
    let mut confusion = [[0.0; 2]; 2];
    for col in 0..2 {
        let total = counts[0][col] + counts[1][col];
        for row in 0..2 {
            confusion[row][col] = if total > 0 {
                counts[row][col] as f64 / total as f64
            } else {
                f64::NAN
            };
        }
    }
    let mut sorted = errors.clone();
    sorted.sort_by(f64::total_cmp);
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    LandmarkEvaluation {
        positives: truth.len(),
        true_positives: tp,
        false_positives: merged.len() - tp,
        false_negatives: truth.len() - tp,
        // Undefined (NaN, null in JSON) without detections or without truth, as the warning
        // for a missing truth says.
        precision: ratio(tp, merged.len()),
        recall: ratio(tp, truth.len()),
        confusion,
        confusion_counts: counts,
        position_error_mean_m: mean(&errors),
        position_error_median_m: sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        position_error_max_m: sorted.last().copied().unwrap_or(f64::NAN),
        height_error_mean_m: mean(&height_errors),
        detections_before_merging: detections.len(),
        false_positive_list: merged
            .iter()
            .zip(&d_used)
            .filter(|(_, used)| !**used)
            .map(|(d, _)| FalsePositive {
                north_m: d.north_m,
                east_m: d.east_m,
                class: format!("{:?}", d.class).to_lowercase(),
                nearest_truth_m: truth.iter().map(|t| dist(t, d)).fold(f64::NAN, f64::min),
                nearest_truth: truth
                    .iter()
                    .min_by(|a, b| dist(a, d).total_cmp(&dist(b, d)))
                    .map(|t| (t.north_m, t.east_m, format!("{:?}", t.class).to_lowercase())),
            })
            .collect(),
        false_negative_list: truth
            .iter()
            .zip(&t_used)
            .filter(|(_, used)| !**used)
            .map(|(t, _)| (t.north_m, t.east_m, format!("{:?}", t.class).to_lowercase()))
            .collect(),
        per_map: None,
        stages: None,
        in_navigation_frame: None,
    }
}

/// [`NavigationFrame`] of `detections`.
pub fn navigation_frame(
    truth: &[Landmark],
    detections: &[Landmark],
    truth_poses: &[Pose],
    carried: &[Pose],
    gate_m: f64,
    merge_m: f64,
) -> NavigationFrame {
    let moved = to_navigation_frame(truth, truth_poses, carried);
    let missing = moved.iter().filter(|m| m.is_none()).count();
    let (carried_truth, errors): (Vec<Landmark>, Vec<f64>) = moved.into_iter().flatten().unzip();
    let e = evaluate(&carried_truth, detections, gate_m, merge_m);
    let n = errors.len();
    NavigationFrame {
        positives: e.positives,
        true_positives: e.true_positives,
        false_positives: e.false_positives,
        precision: e.precision,
        recall: e.recall,
        position_error_mean_m: e.position_error_mean_m,
        navigation_error_mean_m: if n == 0 {
            f64::NAN
        } else {
            errors.iter().sum::<f64>() / n as f64
        },
        navigation_error_max_m: errors.iter().copied().fold(f64::NAN, f64::max),
        truth_without_navigation: missing,
    }
}

impl LandmarkEvaluation {
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "landmark evaluation (the paper's Tables IV and V)");
        let _ = writeln!(
            s,
            "  P {:>4}   TP {:>4}   FP {:>4}   FN {:>4}",
            self.positives, self.true_positives, self.false_positives, self.false_negatives
        );
        let _ = writeln!(
            s,
            "  precision {:.3}   recall {:.3}   (each object counted once, after merging the batches)",
            self.precision, self.recall
        );
        let _ = writeln!(
            s,
            "  the paper's Table IV: precision 0.791, recall 0.705 on real Deep Vision data, annotations counted per map"
        );
        if let Some(m) = &self.per_map {
            let _ = writeln!(
                s,
                "  counted per map as the paper does ({} maps): P {}   TP {}   FP {}   precision {:.3}   recall {:.3}",
                m.maps, m.positives, m.true_positives, m.false_positives, m.precision, m.recall
            );
        }
        if let Some(n) = &self.stages {
            let _ = writeln!(
                s,
                "  detector stages (every batch): {} components below t_i,h: {} too small, {} too large, {} too sparse, {} without a t_i,l core, {} touching unobserved cells, {} too bright, {} ripple texture, {} without a class vote, {} too low, {} landmarks ({} components below t_i,l, {} of them kept)",
                n.high_components, n.too_small, n.too_large, n.too_sparse, n.no_low_core,
                n.touches_unobserved, n.too_bright, n.texture, n.no_class_vote, n.too_low, n.landmarks,
                n.low_components, n.low_kept
            );
        }
        match &self.in_navigation_frame {
            Some(f) if f.navigation_error_max_m == 0.0 && f.truth_without_navigation == 0 => {
                let _ = writeln!(
                    s,
                    "  the pings carried the true navigation: the detector alone scores as above"
                );
            }
            Some(f) => {
                let _ = writeln!(
                    s,
                    "  in the navigation's frame (the detector alone): TP {}   FP {}   precision {:.3}   recall {:.3}   position error {:.3} m; the navigation's error at the landmarks {:.3} m mean, {:.3} m max ({} landmarks without navigation)",
                    f.true_positives, f.false_positives, f.precision, f.recall, f.position_error_mean_m,
                    f.navigation_error_mean_m, f.navigation_error_max_m, f.truth_without_navigation
                );
            }
            None => {}
        }
        let _ = writeln!(s, "  confusion (columns: true elevated, true lowered)");
        let _ = writeln!(
            s,
            "    predicted elevated  {:.3}  {:.3}",
            self.confusion[0][0], self.confusion[0][1]
        );
        let _ = writeln!(
            s,
            "    predicted lowered   {:.3}  {:.3}",
            self.confusion[1][0], self.confusion[1][1]
        );
        let _ = writeln!(
            s,
            "  position error mean {:.2} m, median {:.2} m, max {:.2} m; height error mean {:.2} m",
            self.position_error_mean_m,
            self.position_error_median_m,
            self.position_error_max_m,
            self.height_error_mean_m
        );
        s
    }
}

pub struct EvalLandmarks {
    cfg: Config,
    json: Option<PathBuf>,
    truth: Vec<Landmark>,
    detections: Vec<Landmark>,
    /// Each batch's detections by the map's time, for the per-map count.
    batches: Vec<(sonarflow_runtime::Timestamp, Vec<Landmark>)>,
    /// Each map's time and the true landmarks it observed (taken as it arrives; the maps
    /// themselves are not kept).
    maps: Vec<(sonarflow_runtime::Timestamp, Vec<usize>)>,
    /// Maps that arrived before the truth, so their share could not be taken.
    maps_before_truth: usize,
    stages: Option<StageCounts>,
    /// True and carried navigation (time order), when connected; states without a heading
    /// or a finite position are skipped and counted.
    nav_truth: Vec<Pose>,
    nav: Vec<Pose>,
    nav_skipped: u64,
}

const TRUTH: In<LandmarkList> = In::new("truth", "ground-truth landmarks");
const DETECTIONS: In<LandmarkList> = In::new("detections", "detected landmarks (every batch)");
const SCORES: Out<RunningScore> = Out::new(
    "scores",
    "precision and recall so far, after each detection batch (a live plot)",
);
const NAV_TRUTH: In<crate::msg::NavState> = In::new(
    "nav_truth",
    "true navigation (optional; with `nav`, the detector is also scored in the navigation's frame)",
);
const NAV: In<crate::msg::NavState> = In::new(
    "nav",
    "the navigation the pings carried, at the same times as `nav_truth` (optional)",
);
const MAPS: In<crate::msg::SonarMap> = In::new(
    "maps",
    "the maps the detections came from, for the paper's per-map count (optional)",
);

impl Operator for EvalLandmarks {
    const NAME: &'static str = "eval.landmarks";
    const SUMMARY: &'static str =
        "Detections against ground truth: P, TP, FP, FN, precision, recall, confusion, errors";
    const KIND: Kind = Kind::Sink;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![
            TRUTH.spec(),
            DETECTIONS.spec(),
            MAPS.spec().optional(),
            NAV_TRUTH.spec().optional(),
            NAV.spec().optional(),
        ]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![SCORES.spec()]
    }
    fn build(c: Config, ctx: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::positive("gate_m", c.gate_m)?;
        check::non_negative("merge_m", c.merge_m)?;
        let json = c.json_path.as_deref().map(|p| ctx.resolve_path(p));
        Ok(NodeImpl::Process(Box::new(EvalLandmarks {
            cfg: c,
            json,
            truth: Vec::new(),
            detections: Vec::new(),
            batches: Vec::new(),
            maps: Vec::new(),
            maps_before_truth: 0,
            stages: None,
            nav_truth: Vec::new(),
            nav: Vec::new(),
            nav_skipped: 0,
        })))
    }
}

#[async_trait]
impl Process for EvalLandmarks {
    /// A bad output path fails the run before the survey, not after it.
    async fn on_start(&mut self, _: &NodeInfo) -> Result<(), OpError> {
        match &self.json {
            Some(p) => crate::sinks::check_writable(p),
            None => Ok(()),
        }
    }

    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        if let Some(list) = msg.on(&TRUTH)? {
            self.truth.extend(list.landmarks.iter().cloned());
        } else if let Some(s) = msg.on(&NAV_TRUTH)? {
            push_pose(&mut self.nav_truth, &s, &mut self.nav_skipped);
        } else if let Some(s) = msg.on(&NAV)? {
            push_pose(&mut self.nav, &s, &mut self.nav_skipped);
        } else if let Some(map) = msg.on(&MAPS)? {
            if self.truth.is_empty() {
                self.maps_before_truth += 1;
            } else {
                self.maps.push((map.time, observed_by(&map, &self.truth)));
            }
        } else {
            let list = msg.get(&DETECTIONS)?;
            if let Some(n) = &list.stages {
                self.stages.get_or_insert_with(StageCounts::default).add(n);
            }
            self.detections.extend(list.landmarks.iter().cloned());
            self.batches.push((list.time, list.landmarks.clone()));
            let e = evaluate(
                &self.truth,
                &self.detections,
                self.cfg.gate_m,
                self.cfg.merge_m,
            );
            let score = RunningScore {
                time: list.time,
                batches: self.batches.len() as u64,
                true_positives: e.true_positives as u64,
                false_positives: e.false_positives as u64,
                false_negatives: e.false_negatives as u64,
                precision: ratio(e.true_positives, e.true_positives + e.false_positives),
                recall: ratio(e.true_positives, e.positives),
            };
            out.send(&SCORES, list.time, score).await;
        }
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        let mut e = evaluate(
            &self.truth,
            &self.detections,
            self.cfg.gate_m,
            self.cfg.merge_m,
        );
        if !self.maps.is_empty() {
            let shares: Vec<MapShare> = (self.maps.iter())
                .map(|(time, observed)| MapShare {
                    observed_truth: observed.clone(),
                    detections: (self.batches.iter().find(|b| b.0 == *time))
                        .map_or(&[][..], |b| &b.1[..]),
                })
                .collect();
            e.per_map = Some(per_map(&self.truth, &shares, self.cfg.gate_m));
        }
        e.stages = self.stages;
        if !self.nav_truth.is_empty() && !self.nav.is_empty() {
            e.in_navigation_frame = Some(navigation_frame(
                &self.truth,
                &self.detections,
                &self.nav_truth,
                &self.nav,
                self.cfg.gate_m,
                self.cfg.merge_m,
            ));
        }
        if self.nav_skipped > 0 {
            tracing::warn!(
                "{}: {} navigation states without a finite position and heading, or out of time order, skipped",
                Self::NAME,
                self.nav_skipped
            );
        }
        if self.maps_before_truth > 0 {
            tracing::warn!(
                "{}: {} maps arrived before the ground truth and are not in the per-map count",
                Self::NAME,
                self.maps_before_truth
            );
        }
        print!("{}", e.table());
        if self.truth.is_empty() {
            tracing::warn!(
                "{}: no ground-truth landmark arrived on `truth`, so every detection counts as a false positive and recall is undefined (NaN). A topside that joined after the simulator sent its once-only truth misses it: start the topside first",
                Self::NAME
            );
        }
        if let Some(path) = &self.json {
            let text =
                serde_json::to_string_pretty(&e).map_err(|er| OpError::new(er.to_string()))?;
            crate::sinks::write_file(path, text)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lm(n: f64, e: f64, class: LandmarkClass, swaths: u32) -> Landmark {
        Landmark {
            id: 0,
            north_m: n,
            east_m: e,
            lat_deg: 0.0,
            lon_deg: 0.0,
            class,
            height_m: 1.0,
            extent_m: 1.0,
            area_m2: 1.0,
            observing_swaths: swaths,
            score: None,
        }
    }

    #[test]
    fn counts_and_confusion() {
        use LandmarkClass::*;
        let truth = vec![
            lm(0.0, 0.0, Elevated, 0),
            lm(10.0, 0.0, Elevated, 0),
            lm(20.0, 0.0, Lowered, 0),
            lm(30.0, 0.0, Lowered, 0),
        ];
        let dets = vec![
            lm(0.5, 0.0, Elevated, 5),
            lm(0.9, 0.2, Elevated, 9), // the same landmark from the next batch
            lm(10.0, 1.0, Lowered, 4),
            lm(21.0, 0.0, Lowered, 4),
            lm(50.0, 0.0, Elevated, 4), // nothing there
        ];
        let e = evaluate(&truth, &dets, 2.0, 1.5);
        assert_eq!(
            (
                e.positives,
                e.true_positives,
                e.false_positives,
                e.false_negatives
            ),
            (4, 3, 1, 1)
        );
        assert!((e.precision - 0.75).abs() < 1e-12 && (e.recall - 0.75).abs() < 1e-12);
        assert_eq!(e.confusion_counts, [[1, 0], [1, 1]]);
        assert_eq!(e.confusion[0][0], 0.5);
        assert_eq!(e.confusion[1][1], 1.0);
        assert_eq!(e.detections_before_merging, 5);
    }

    #[test]
    fn per_map_an_object_in_two_maps_is_two_positives() {
        use LandmarkClass::*;
        let truth = vec![lm(0.0, 0.0, Elevated, 0), lm(10.0, 0.0, Lowered, 0)];
        let first = [lm(0.5, 0.0, Elevated, 5), lm(30.0, 0.0, Elevated, 5)];
        let second = [lm(0.7, 0.1, Elevated, 5)];
        let maps = [
            MapShare {
                observed_truth: vec![0, 1],
                detections: &first,
            },
            MapShare {
                observed_truth: vec![0],
                detections: &second,
            },
        ];
        let m = per_map(&truth, &maps, 2.0);
        assert_eq!(
            (m.maps, m.positives, m.true_positives, m.false_positives),
            (2, 3, 2, 1)
        );
        assert!((m.recall - 2.0 / 3.0).abs() < 1e-12 && (m.precision - 2.0 / 3.0).abs() < 1e-12);
    }

    fn pose(time: i64, n: f64, e: f64, heading_deg: f64) -> Pose {
        Pose {
            time,
            north_m: n,
            east_m: e,
            heading_rad: heading_deg.to_radians(),
        }
    }

    #[test]
    fn in_the_navigation_frame_a_drifted_detection_is_the_detector_right() {
        use LandmarkClass::*;
        // The vehicle drives north along east = 0; its dead reckoning has drifted 3 m east
        // and turned 90° by the time it passes the object 10 m to starboard at north 20.
        let truth = vec![lm(20.0, 10.0, Elevated, 0), lm(60.0, 10.0, Elevated, 0)];
        let true_poses: Vec<Pose> = (0..=30).map(|k| pose(k, k as f64, 0.0, 0.0)).collect();
        let carried: Vec<Pose> = (0..=30).map(|k| pose(k, k as f64, 3.0, 90.0)).collect();
        let moved = to_navigation_frame(&truth, &true_poses, &carried);
        // Heading 90° (east): starboard is south, so 10 m to starboard lies at north 10.
        let (m, err) = moved[0].clone().expect("carried");
        assert!(
            (m.north_m - 10.0).abs() < 1e-9 && (m.east_m - 3.0).abs() < 1e-9,
            "{m:?}"
        );
        assert!((err - (10.0f64.powi(2) + 7.0f64.powi(2)).sqrt()).abs() < 1e-9);
        // The second object's closest approach is the last state, 30, which both have.
        assert!(moved[1].is_some());
        // A detection where the drifted navigation put the first object: wrong against the
        // truth, right in the navigation's frame.
        let dets = vec![lm(10.3, 3.0, Elevated, 5)];
        assert_eq!(evaluate(&truth, &dets, 2.0, 1.5).true_positives, 0);
        let f = navigation_frame(&truth, &dets, &true_poses, &carried, 2.0, 1.5);
        assert_eq!(
            (f.positives, f.true_positives, f.false_positives),
            (2, 1, 0)
        );
        assert!((f.position_error_mean_m - 0.3).abs() < 1e-9);
        assert_eq!(f.truth_without_navigation, 0);
        // Without the carried state at the closest approach's time, the landmark is left out
        // and counted.
        let gappy: Vec<Pose> = carried.iter().copied().filter(|p| p.time != 20).collect();
        let f = navigation_frame(&truth, &dets, &true_poses, &gappy, 2.0, 1.5);
        assert_eq!((f.positives, f.truth_without_navigation), (1, 1));
    }

    #[test]
    fn with_the_truth_carried_the_navigation_frame_changes_nothing() {
        use LandmarkClass::*;
        let truth = vec![lm(20.0, 10.0, Elevated, 0)];
        let poses: Vec<Pose> = (0..=30).map(|k| pose(k, k as f64, 0.0, 3.0)).collect();
        let f = navigation_frame(
            &truth,
            &[lm(20.5, 10.0, Elevated, 1)],
            &poses,
            &poses,
            2.0,
            1.5,
        );
        assert_eq!((f.true_positives, f.navigation_error_max_m), (1, 0.0));
        assert_eq!(f.position_error_mean_m, 0.5);
    }
}
