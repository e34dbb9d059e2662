//! Cascade training (Section III-D and Table I of the cascade paper, after Viola and Jones):
//! layer after layer, AdaBoost adds stumps until the layer's false-positive target is met on
//! the validation set or its feature budget is spent, the layer's threshold is lowered to keep
//! its detection target, and the next layer trains on the background windows the cascade so
//! far still accepts (bootstrapped negatives), twice as many as positives.
//!
//! - **Positives**: each labelled box cut as a window ([`Rect::window_around`]) and resampled
//!   to the base size, with `augment` variants (the paper's scale, intensity and noise
//!   changes, plus a small shift and an along-track flip, which sonar geometry allows).
//! - **Validation**: a fifth of the images (both halves of an image together) is held out:
//!   their boxes are the validation positives, windows mined from their background the
//!   validation negatives. Every rate a layer is trained to is measured there.
//! - **Negatives**: windows of the object-free background (not touching a labelled box),
//!   drawn at random positions and pyramid levels of the training images, kept when the
//!   cascade so far accepts them. How many were drawn for each kept gives the cascade's
//!   cumulative false-positive rate on background windows.
//!
//! Deterministic for a seed: every random draw comes from a stream derived from the seed and
//! the image or box, and results are gathered in image order, whatever the thread count.

use super::boost::{threshold_for, Booster, Matrix, Stage, Stump};
use super::features::{pool_of, Feature, FeatureSet, Window};
use super::image::{Gray, Integral};
use super::model::{level, scales, Cascade, Rect, ScanParams, FORMAT};
use crate::formats::labelled::Tile;
use crate::rng::Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Table I of the cascade paper: per-layer detection-rate targets.
pub const DETECTION: [f64; 7] = [0.999, 0.997, 0.996, 0.995, 0.995, 0.993, 0.99];
/// Table I: per-layer false-positive-rate targets.
pub const FALSE_POSITIVE: [f64; 7] = [0.5, 0.2, 0.1, 0.05, 0.01, 0.005, 0.0005];
/// Table I: features per layer (the budget each layer may use).
pub const FEATURES: [usize; 7] = [1, 2, 6, 11, 20, 30, 30];

/// Where a layer's rates are measured while it is trained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ThresholdOn {
    /// The training positives that reach the layer and its training negatives (as OpenCV's
    /// `traincascade` does); the validation rates are reported beside them.
    Training,
    /// The held-out validation set (the paper's wording: "detection rates are determined by
    /// testing the current detector on a validation set").
    Validation,
}

#[derive(Clone, Debug, Serialize)]
pub struct TrainParams {
    pub window_w: usize,
    pub window_h: usize,
    /// The features layers choose from.
    pub features_set: FeatureSet,
    pub detection: Vec<f64>,
    pub false_positive: Vec<f64>,
    pub features: Vec<usize>,
    /// When set, a layer that has spent its Table I budget without meeting its false-positive
    /// target goes on adding features up to this many.
    pub max_features: Option<usize>,
    /// Which samples set each layer's threshold and decide when it has enough features.
    pub threshold_on: ThresholdOn,
    /// Augmented copies per positive (besides the original).
    pub augment: usize,
    /// Negatives per positive.
    pub negative_ratio: f64,
    /// Fraction of the images held out for validation.
    pub validation: f64,
    /// Most background windows drawn per layer to mine negatives.
    pub max_draws: u64,
    pub seed: u64,
}

impl Default for TrainParams {
    fn default() -> Self {
        TrainParams {
            window_w: 24,
            window_h: 14,
            features_set: FeatureSet::default(),
            detection: DETECTION.to_vec(),
            false_positive: FALSE_POSITIVE.to_vec(),
            features: FEATURES.to_vec(),
            max_features: None,
            threshold_on: ThresholdOn::Training,
            augment: 3,
            negative_ratio: 2.0,
            validation: 0.2,
            max_draws: 40_000_000,
            seed: 1,
        }
    }
}

/// One layer as trained: its rates on the validation set.
#[derive(Clone, Debug, Serialize)]
pub struct LayerLog {
    pub layer: usize,
    pub features: usize,
    /// Validation positives (reaching this layer) it keeps.
    pub detection_rate: f64,
    /// Validation negatives (accepted by the layers before) it accepts: the per-layer rate.
    pub false_positive_rate: f64,
    /// The same on the training samples.
    pub training_detection_rate: f64,
    pub training_false_positive_rate: f64,
    pub negatives: usize,
    /// Background windows drawn to find them, and the cascade-so-far's cumulative
    /// false-positive rate on background windows (kept / drawn).
    pub draws: u64,
    pub cumulative_false_positive: f64,
}

/// A training patch: the base-size image and its integral.
pub struct Patch {
    pub img: Gray,
    pub ii: Integral,
}

impl Patch {
    pub fn new(img: Gray) -> Patch {
        let ii = Integral::new(&img);
        Patch { img, ii }
    }
    pub fn window(&self) -> Window<'_> {
        Window::new(&self.img, &self.ii, 0, 0, self.img.w, self.img.h)
    }
}

/// The positives of a set of tiles: every box as a window, and `augment` variants of each.
pub fn positives(tiles: &[Tile], p: &TrainParams, augment: usize) -> Vec<Patch> {
    let aspect = p.window_w as f64 / p.window_h as f64;
    tiles
        .par_iter()
        .enumerate()
        .flat_map_iter(|(ti, t)| {
            let mut out = Vec::new();
            for (bi, b) in t.boxes.iter().enumerate() {
                let r = b.window_around(aspect);
                out.push(Patch::new(
                    t.image.resample(r.x, r.y, r.w, r.h, p.window_w, p.window_h),
                ));
                let mut rng = Rng::derive(p.seed ^ 0x706f73, (ti as u64) << 20 | bi as u64);
                for _ in 0..augment {
                    out.push(Patch::new(augmented(&t.image, &r, p, &mut rng)));
                }
            }
            out
        })
        .collect()
}

/// A variant of a positive window: scale ×0.85-1.15, shift up to 8 % of the window, intensity
/// gain ×0.7-1.3 with an offset of ±20, Gaussian noise of σ 0-8, along-track flip with p ½.
fn augmented(img: &Gray, r: &Rect, p: &TrainParams, rng: &mut Rng) -> Gray {
    let s = rng.range(0.85, 1.15);
    let (cx, cy) = r.centre();
    let (w, h) = (r.w * s, r.h * s);
    let dx = rng.range(-0.08, 0.08) * w;
    let dy = rng.range(-0.08, 0.08) * h;
    let mut g = img.resample(
        cx - w / 2.0 + dx,
        cy - h / 2.0 + dy,
        w,
        h,
        p.window_w,
        p.window_h,
    );
    let gain = rng.range(0.7, 1.3) as f32;
    let offset = rng.range(-20.0, 20.0) as f32;
    let sigma = rng.range(0.0, 8.0);
    for v in &mut g.px {
        *v = (*v * gain + offset + (sigma * rng.normal()) as f32).clamp(0.0, 255.0);
    }
    if rng.uniform() < 0.5 {
        let (ww, hh) = (g.w, g.h);
        for y in 0..hh / 2 {
            for x in 0..ww {
                g.px.swap(y * ww + x, (hh - 1 - y) * ww + x);
            }
        }
    }
    g
}

/// Background windows of `tiles` the cascade accepts: up to `need`, drawing at most
/// `max_draws` in all. Returns the patches, the number drawn and the number accepted (before
/// the cut to `need`: accepted / drawn is the cascade's rate on background windows).
pub fn mine(
    tiles: &[Tile],
    cascade: &Cascade,
    need: usize,
    max_draws: u64,
    seed: u64,
) -> (Vec<Patch>, u64, u64) {
    if tiles.is_empty() || need == 0 {
        return (Vec::new(), 0, 0);
    }
    let quota = (2 * need).div_ceil(tiles.len());
    let draws_each = (max_draws / tiles.len() as u64).max(1);
    let (w, h) = (cascade.window_w, cascade.window_h);
    let scan = ScanParams::default();
    let found: Vec<(Vec<Patch>, u64)> = tiles
        .par_iter()
        .enumerate()
        .map(|(ti, t)| {
            let mut rng = Rng::derive(seed, ti as u64);
            // Three levels of the pyramid at random (building all of them for every tile and
            // layer would cost more than the boosting).
            let mut all = scales(t.image.w, t.image.h, w, h, &scan);
            let mut chosen = Vec::new();
            while chosen.len() < 3 && !all.is_empty() {
                let k = (rng.uniform() * all.len() as f64) as usize % all.len();
                chosen.push(all.swap_remove(k));
            }
            let levels: Vec<_> = chosen.into_iter().map(|s| level(&t.image, s)).collect();
            let mut out = Vec::new();
            let mut drawn = 0;
            if levels.is_empty() {
                return (out, 0);
            }
            while drawn < draws_each && out.len() < quota {
                let l = &levels[(rng.uniform() * levels.len() as f64) as usize % levels.len()];
                let x = (rng.uniform() * (l.img.w - w + 1) as f64) as usize;
                let y = (rng.uniform() * (l.img.h - h + 1) as f64) as usize;
                let r = Rect {
                    x: x as f64 * l.scale,
                    y: y as f64 * l.scale,
                    w: w as f64 * l.scale,
                    h: h as f64 * l.scale,
                };
                if t.boxes.iter().any(|b| b.intersection(&r) > 0.0) {
                    continue;
                }
                drawn += 1;
                let win = Window::new(&l.img, &l.ii, x, y, w, h);
                if cascade.accept(&win).is_some() || cascade.stages.is_empty() {
                    let mut g = Gray::new(w, h);
                    for j in 0..h {
                        for i in 0..w {
                            g.px[j * w + i] = l.img.at(x + i, y + j);
                        }
                    }
                    out.push(Patch::new(g));
                }
            }
            (out, drawn)
        })
        .collect();
    let drawn = found.iter().map(|f| f.1).sum();
    let accepted = found.iter().map(|f| f.0.len() as u64).sum();
    let mut out: Vec<Patch> = found.into_iter().flat_map(|f| f.0).collect();
    out.truncate(need);
    (out, drawn, accepted)
}

/// Splits tiles into training and validation by image (both halves of an image together).
pub fn split(tiles: Vec<Tile>, fraction: f64, seed: u64) -> (Vec<Tile>, Vec<Tile>) {
    let (mut train, mut val) = (Vec::new(), Vec::new());
    for t in tiles {
        // By file name, so that the split does not depend on how the folder was named.
        let name = t.path.file_name().unwrap_or(t.path.as_os_str());
        let h = crate::rng::Rng::derive(seed, fnv(name.to_string_lossy().as_bytes())).uniform();
        if h < fraction {
            val.push(t);
        } else {
            train.push(t);
        }
    }
    (train, val)
}

fn fnv(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf29ce484222325u64, |h, &c| {
        (h ^ c as u64).wrapping_mul(0x100000001b3)
    })
}

/// Trains a cascade on `tiles`; `log` receives a line per round and layer.
pub fn train(
    tiles: Vec<Tile>,
    p: &TrainParams,
    log: &(dyn Fn(&str) + Sync),
) -> (Cascade, Vec<LayerLog>) {
    let labelled = tiles.into_iter().filter(|t| t.labelled).collect();
    let (train_tiles, val_tiles) = split(labelled, p.validation, p.seed);
    let mut pos = positives(&train_tiles, p, p.augment);
    let val_pos = positives(&val_tiles, p, 0);
    log(&format!(
        "{} training tiles ({} positives with augmentation), {} validation tiles ({} positives)",
        train_tiles.len(),
        pos.len(),
        val_tiles.len(),
        val_pos.len()
    ));
    let features = pool_of(p.features_set, p.window_w, p.window_h);
    let mut cascade = Cascade {
        format: FORMAT.to_string(),
        window_w: p.window_w,
        window_h: p.window_h,
        stages: Vec::new(),
        min_hits: None,
        training: serde_json::Value::Null,
    };
    let mut logs = Vec::new();
    // Validation positives still accepted by the layers so far.
    let mut val_alive: Vec<usize> = (0..val_pos.len()).collect();
    let n_neg = (pos.len() as f64 * p.negative_ratio).round() as usize;
    let n_val_neg = (val_pos.len() * 20).max(1000);
    for layer in 0..p
        .detection
        .len()
        .min(p.false_positive.len())
        .min(p.features.len())
    {
        let seed = p.seed.wrapping_add(1000 * layer as u64 + 1);
        let (neg, draws, accepted) = mine(&train_tiles, &cascade, n_neg, p.max_draws, seed);
        let (val_neg, _, _) = mine(
            &val_tiles,
            &cascade,
            n_val_neg,
            p.max_draws / 4,
            seed ^ 0x76616c,
        );
        let cumulative = accepted as f64 / draws.max(1) as f64;
        if neg.len() < n_neg / 10 || val_neg.is_empty() {
            log(&format!(
                "layer {}: only {} background windows of {draws} drawn pass the cascade; training stops",
                layer + 1,
                neg.len()
            ));
            break;
        }
        let (stage, l) = train_layer(
            layer, &pos, &neg, &val_pos, &val_alive, &val_neg, &features, p, log,
        );
        val_alive.retain(|&i| stage.score(&val_pos[i].window()) >= stage.threshold);
        // Later layers train on the positives this one passes.
        pos.retain(|x| stage.score(&x.window()) >= stage.threshold);
        logs.push(LayerLog {
            negatives: neg.len(),
            draws,
            cumulative_false_positive: cumulative,
            ..l
        });
        cascade.stages.push(stage);
    }
    (cascade, logs)
}

/// One layer: AdaBoost rounds until the validation false-positive rate meets the target or
/// the feature budget is spent.
#[allow(clippy::too_many_arguments)]
fn train_layer(
    layer: usize,
    pos: &[Patch],
    neg: &[Patch],
    val_pos: &[Patch],
    val_alive: &[usize],
    val_neg: &[Patch],
    features: &[Feature],
    p: &TrainParams,
    log: &(dyn Fn(&str) + Sync),
) -> (Stage, LayerLog) {
    let samples: Vec<&Patch> = pos.iter().chain(neg).collect();
    let positive: Vec<bool> = (0..samples.len()).map(|i| i < pos.len()).collect();
    let m = Matrix::build(features.len(), samples.len(), |f, s| {
        samples[s].window().value(&features[f])
    });
    let mut boost = Booster::new(&positive);
    let mut stage = Stage {
        stumps: Vec::new(),
        threshold: 0.0,
    };
    let mut vp = vec![0.0; val_alive.len()];
    let mut vn = vec![0.0; val_neg.len()];
    // Scores of the training samples (positives first), to set the threshold on.
    let mut ts = vec![0.0; samples.len()];
    let (mut d, mut f, mut td, mut tf) = (1.0, 1.0, 1.0, 1.0);
    let budget = p
        .max_features
        .unwrap_or(p.features[layer])
        .max(p.features[layer]);
    let rate =
        |v: &[f64], t: f64| v.iter().filter(|&&s| s >= t).count() as f64 / v.len().max(1) as f64;
    for round in 0..budget {
        let (fi, thr, above, err, alpha) = boost.round(&m, &positive);
        let stump = Stump {
            feature: features[fi],
            threshold: thr,
            above,
            alpha,
        };
        for (k, t) in ts.iter_mut().enumerate() {
            if stump.votes(m.value(fi, k)) {
                *t += alpha;
            }
        }
        for (k, &i) in val_alive.iter().enumerate() {
            if stump.votes(val_pos[i].window().value(&stump.feature)) {
                vp[k] += alpha;
            }
        }
        for (k, n) in val_neg.iter().enumerate() {
            if stump.votes(n.window().value(&stump.feature)) {
                vn[k] += alpha;
            }
        }
        stage.stumps.push(stump);
        let (tp, tn) = ts.split_at(pos.len());
        stage.threshold = match p.threshold_on {
            ThresholdOn::Training => threshold_for(tp.to_vec(), p.detection[layer]),
            ThresholdOn::Validation => threshold_for(vp.clone(), p.detection[layer]),
        };
        (td, tf) = (rate(tp, stage.threshold), rate(tn, stage.threshold));
        (d, f) = (rate(&vp, stage.threshold), rate(&vn, stage.threshold));
        log(&format!(
            "layer {} feature {}: error {err:.4}; detection {td:.4} training, {d:.4} validation; false positives {tf:.4} training, {f:.4} validation",
            layer + 1,
            round + 1,
        ));
        let met = match p.threshold_on {
            ThresholdOn::Training => tf,
            ThresholdOn::Validation => f,
        };
        if met <= p.false_positive[layer] {
            break;
        }
    }
    let n = stage.stumps.len();
    (
        stage,
        LayerLog {
            layer: layer + 1,
            features: n,
            detection_rate: d,
            false_positive_rate: f,
            training_detection_rate: td,
            training_false_positive_rate: tf,
            negatives: 0,
            draws: 0,
            cumulative_false_positive: 0.0,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::super::synthetic::tiles as synthetic;
    use super::*;

    fn small() -> TrainParams {
        TrainParams {
            detection: vec![0.99; 4],
            false_positive: vec![0.2; 4],
            features: vec![2, 4, 6, 8],
            augment: 1,
            max_draws: 200_000,
            ..TrainParams::default()
        }
    }

    #[test]
    fn training_is_deterministic_for_a_seed_and_finds_the_objects() {
        let p = small();
        let (a, la) = train(synthetic(20, 1), &p, &|_| ());
        let (b, _) = train(synthetic(20, 1), &p, &|_| ());
        assert_eq!(a.stages, b.stages, "same seed, same cascade");
        // Training ends early when the background runs out of windows the cascade accepts.
        assert!(
            (2..=4).contains(&a.stages.len()),
            "{} layers",
            a.stages.len()
        );
        assert!(la.iter().all(|l| l.detection_rate >= 0.99), "{la:?}");
        // On unseen tiles the trained cascade finds most objects and little else.
        let test = synthetic(10, 99);
        let (mut found, mut total, mut false_hits) = (0, 0, 0);
        for t in &test {
            let (d, _) = a.detect(&t.image, &ScanParams::default());
            total += t.boxes.len();
            found += t
                .boxes
                .iter()
                .filter(|b| d.iter().any(|x| x.rect.iou(b) >= 0.3))
                .count();
            false_hits += d
                .iter()
                .filter(|x| t.boxes.iter().all(|b| x.rect.iou(b) < 0.3))
                .count();
        }
        assert!(found as f64 >= 0.8 * total as f64, "{found} of {total}");
        assert!(
            false_hits <= total,
            "{false_hits} false detections for {total} objects"
        );
        let c = TrainParams { seed: 2, ..small() };
        let (other, _) = train(synthetic(20, 1), &c, &|_| ());
        assert_ne!(a.stages, other.stages, "another seed draws other negatives");
    }
}
