//! Detections in labelled images against their boxes: per-image precision and recall at
//! IoU ≥ 0.3 and at "centre in box", the precision-recall curve over the detection score, and
//! the cascade paper's Table II analogue (per layer: detection and false-positive rates on
//! windows).
//!
//! Two kinds of figure, named as such everywhere: **window rates** (Table II: of the test
//! boxes cut as windows, and of random background windows, how many each layer passes, both
//! per layer, i.e. of those the layers before passed, and cumulative, their product) and
//! **image detections** (the scan of whole images, grouped, matched one to one against the
//! boxes).

use crate::cascade::model::{Cascade, Detection, Rect};
use crate::cascade::train::Patch;
use serde::Serialize;

/// How a detection matches a box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// Intersection over union at least this.
    Iou(f64),
    /// The detection's centre inside the box.
    CentreInBox,
}

impl Criterion {
    fn matches(&self, d: &Rect, t: &Rect) -> bool {
        match *self {
            Criterion::Iou(k) => d.iou(t) >= k,
            Criterion::CentreInBox => {
                let (x, y) = d.centre();
                t.contains(x, y)
            }
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Counts {
    pub tp: usize,
    pub fp: usize,
    pub fn_: usize,
    pub precision: f64,
    pub recall: f64,
}

impl Counts {
    fn from(tp: usize, fp: usize, fn_: usize) -> Counts {
        Counts {
            tp,
            fp,
            fn_,
            // No detections: precision undefined, reported as 1 (nothing claimed wrongly).
            precision: if tp + fp > 0 {
                tp as f64 / (tp + fp) as f64
            } else {
                1.0
            },
            recall: if tp + fn_ > 0 {
                tp as f64 / (tp + fn_) as f64
            } else {
                1.0
            },
        }
    }
}

/// Greedy one-to-one matching, best score first: each box takes at most one detection.
/// Returns, per detection, whether it matched.
pub fn match_image(dets: &[Detection], truth: &[Rect], c: Criterion) -> Vec<bool> {
    let mut order: Vec<usize> = (0..dets.len()).collect();
    order.sort_by(|&a, &b| dets[b].score.total_cmp(&dets[a].score));
    let mut taken = vec![false; truth.len()];
    let mut hit = vec![false; dets.len()];
    for i in order {
        let best = truth
            .iter()
            .enumerate()
            .filter(|(k, t)| !taken[*k] && c.matches(&dets[i].rect, t))
            .max_by(|a, b| dets[i].rect.iou(a.1).total_cmp(&dets[i].rect.iou(b.1)));
        if let Some((k, _)) = best {
            taken[k] = true;
            hit[i] = true;
        }
    }
    hit
}

/// Counts over images of detections scoring at least `min_score`.
pub fn count(images: &[(Vec<Detection>, Vec<Rect>)], c: Criterion, min_score: f64) -> Counts {
    let (mut tp, mut fp, mut fn_) = (0, 0, 0);
    for (d, t) in images {
        let kept: Vec<Detection> = d.iter().filter(|d| d.score >= min_score).cloned().collect();
        let m = match_image(&kept, t, c);
        let k = m.iter().filter(|&&h| h).count();
        tp += k;
        fp += m.len() - k;
        fn_ += t.len() - k;
    }
    Counts::from(tp, fp, fn_)
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PrPoint {
    pub threshold: f64,
    pub precision: f64,
    pub recall: f64,
}

/// The precision-recall curve over the score threshold (at every distinct score, matched at
/// each threshold afresh) and its average precision (the area under the curve with
/// precision made monotone, as PASCAL VOC computes it).
pub fn pr_curve(images: &[(Vec<Detection>, Vec<Rect>)], c: Criterion) -> (Vec<PrPoint>, f64) {
    let mut scores: Vec<f64> = images
        .iter()
        .flat_map(|(d, _)| d.iter().map(|d| d.score))
        .collect();
    scores.sort_by(|a, b| b.total_cmp(a));
    scores.dedup();
    // At most 200 thresholds: quantiles of the scores.
    let step = scores.len().div_ceil(200).max(1);
    let mut pts: Vec<PrPoint> = scores
        .iter()
        .step_by(step)
        .chain(scores.last())
        .map(|&t| {
            let k = count(images, c, t);
            PrPoint {
                threshold: t,
                precision: k.precision,
                recall: k.recall,
            }
        })
        .collect();
    pts.dedup_by(|a, b| a.threshold == b.threshold);
    let mut ap = 0.0;
    let mut prev_r = 0.0;
    for i in 0..pts.len() {
        let p = pts[i..].iter().map(|q| q.precision).fold(0.0, f64::max);
        ap += (pts[i].recall - prev_r).max(0.0) * p;
        prev_r = prev_r.max(pts[i].recall);
    }
    (pts, ap)
}

/// Table II analogue, one layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LayerRates {
    pub layer: usize,
    pub features: usize,
    /// Of the box windows the layers before passed, the fraction this layer passes.
    pub detection_rate: f64,
    /// Of all box windows, the fraction every layer up to this one passes.
    pub detection_cumulative: f64,
    /// Of the background windows the layers before passed, the fraction this one passes.
    pub false_positive_rate: f64,
    /// Of all background windows, the fraction every layer up to this one passes.
    pub false_positive_cumulative: f64,
    /// Background windows reaching this layer (the per-layer rate's denominator).
    pub negatives_in: usize,
}

/// Per-layer window rates of the cascade on box windows and background windows.
pub fn layer_rates(c: &Cascade, pos: &[Patch], neg: &[Patch]) -> Vec<LayerRates> {
    let depth = |p: &[Patch]| -> Vec<usize> { p.iter().map(|w| c.depth(&w.window())).collect() };
    let (dp, dn) = (depth(pos), depth(neg));
    (0..c.stages.len())
        .map(|l| {
            let reach = |d: &[usize], k: usize| d.iter().filter(|&&v| v >= k).count();
            let (pin, pout) = (reach(&dp, l), reach(&dp, l + 1));
            let (nin, nout) = (reach(&dn, l), reach(&dn, l + 1));
            let ratio = |a: usize, b: usize| if b > 0 { a as f64 / b as f64 } else { 0.0 };
            LayerRates {
                layer: l + 1,
                features: c.stages[l].stumps.len(),
                detection_rate: ratio(pout, pin),
                detection_cumulative: ratio(pout, dp.len()),
                false_positive_rate: ratio(nout, nin),
                false_positive_cumulative: ratio(nout, dn.len()),
                negatives_in: nin,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(x: f64, score: f64) -> Detection {
        Detection {
            rect: Rect {
                x,
                y: 0.0,
                w: 10.0,
                h: 10.0,
            },
            score,
            hits: 1,
        }
    }

    #[test]
    fn matching_is_one_to_one_and_by_criterion() {
        let truth = vec![Rect {
            x: 1.0,
            y: 0.0,
            w: 10.0,
            h: 10.0,
        }];
        // Two detections on one box: one true positive, one false.
        let m = match_image(&[det(0.0, 1.0), det(2.0, 2.0)], &truth, Criterion::Iou(0.3));
        assert_eq!(m, vec![false, true]);
        // Centre (11, 5) lies on the box edge; (13, 5) does not; IoU 0.3 fails for x = 8.
        assert_eq!(
            match_image(&[det(6.0, 1.0)], &truth, Criterion::CentreInBox),
            vec![true]
        );
        assert_eq!(
            match_image(&[det(8.0, 1.0)], &truth, Criterion::CentreInBox),
            vec![false]
        );
        assert_eq!(
            match_image(&[det(8.0, 1.0)], &truth, Criterion::Iou(0.3)),
            vec![false]
        );
    }

    #[test]
    fn the_pr_curve_of_a_ranked_list() {
        let truth = vec![
            Rect {
                x: 0.0,
                y: 0.0,
                w: 10.0,
                h: 10.0,
            },
            Rect {
                x: 100.0,
                y: 0.0,
                w: 10.0,
                h: 10.0,
            },
        ];
        // Scores 3 (hit), 2 (miss), 1 (hit).
        let images = vec![(vec![det(0.0, 3.0), det(50.0, 2.0), det(100.0, 1.0)], truth)];
        let (pts, ap) = pr_curve(&images, Criterion::Iou(0.5));
        let at = |t: f64| pts.iter().find(|p| p.threshold == t).copied().unwrap();
        assert_eq!((at(3.0).precision, at(3.0).recall), (1.0, 0.5));
        assert_eq!((at(2.0).precision, at(2.0).recall), (0.5, 0.5));
        assert!((at(1.0).precision - 2.0 / 3.0).abs() < 1e-12);
        // VOC area: 0.5 · 1 + 0.5 · 2/3.
        assert!((ap - (0.5 + 1.0 / 3.0)).abs() < 1e-12, "{ap}");
        let k = count(&images, Criterion::Iou(0.5), 0.0);
        assert_eq!((k.tp, k.fp, k.fn_), (2, 1, 0));
    }
}
