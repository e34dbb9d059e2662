//! The evaluation `sonarflow detect` writes for a labelled set: the cascade's image
//! detections (at its operating point and over its last layer's threshold), the template
//! baseline's, and the Table II analogue on windows.

use rayon::prelude::*;
use serde::Serialize;
use sonarflow_operators::cascade::model::{group, Cascade, Detection, Rect, ScanParams};
use sonarflow_operators::cascade::template::Template;
use sonarflow_operators::cascade::train::{mine, positives, TrainParams};
use sonarflow_operators::eval::detections::{
    count, layer_rates, pr_curve, Counts, Criterion, LayerRates, PrPoint,
};
use sonarflow_operators::formats::labelled::{LoadReport, Tile};
use std::path::Path;
use std::time::Instant;

/// How far below its threshold the last layer is opened for the precision-recall curve.
const PR_OPENING: f64 = 1000.0;
/// The template's correlation floor for its curve.
const TEMPLATE_FLOOR: f64 = 0.4;
/// Background windows for the Table II analogue.
const BACKGROUND_WINDOWS: usize = 20_000;

#[derive(Serialize)]
pub struct Detector {
    /// At the operating point (`point`: tuned, or the cascade as trained).
    pub iou_0_3: Counts,
    pub centre_in_box: Counts,
    /// Average precision over the score threshold (VOC's monotone area).
    pub ap_iou_0_3: f64,
    pub ap_centre_in_box: f64,
    pub pr_iou_0_3: Vec<PrPoint>,
    pub point: OperatingPoint,
    pub windows: u64,
    pub seconds: f64,
    pub windows_per_s: f64,
}

#[derive(Serialize)]
pub struct Evaluation {
    pub set: String,
    pub images: usize,
    pub tiles: usize,
    pub boxes: usize,
    pub cascade: Detector,
    pub template: Option<Detector>,
    /// Table II analogue: window rates per layer on the set's boxes and background.
    pub layers: Vec<LayerRates>,
    pub background_windows: usize,
    #[serde(skip)]
    pub detections: Vec<Vec<Detection>>,
}

type Scored = Vec<(Vec<Detection>, Vec<Rect>)>;

/// Where a detector is run: the last layer's (or the template's) threshold and the fewest
/// windows a detection needs.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct OperatingPoint {
    /// For the cascade, added to the last layer's threshold (0: as trained); for the
    /// template, its correlation threshold.
    pub threshold: f64,
    pub min_hits: usize,
    /// F1 at IoU ≥ 0.3 where it was tuned (None: not tuned).
    pub tuned_f1: Option<f64>,
}

/// Accepted windows per tile, ungrouped, with the tile's boxes, how many windows were
/// looked at, and how long it took.
struct Hits {
    tiles: Scored,
    windows: u64,
    seconds: f64,
}

/// The cascade's accepted windows with the last layer opened by [`PR_OPENING`]: scores are
/// margins over the real threshold (≥ 0 where the cascade as trained accepts).
fn cascade_hits(model: &Cascade, tiles: &[Tile]) -> Hits {
    let mut open = model.clone();
    if let Some(last) = open.stages.last_mut() {
        last.threshold -= PR_OPENING;
    }
    run(tiles, |img, p| {
        let (mut d, s) = open.scan(img, p);
        for x in &mut d {
            x.score -= PR_OPENING;
        }
        (d, s.windows)
    })
}

/// The matched template's windows of correlation `floor` or more.
fn template_hits(model: &Cascade, tiles: &[Tile], floor: f64) -> Hits {
    let t = Template::new(model.window_w, model.window_h);
    run(tiles, |img, p| {
        let (d, s) = t.scan(img, p, floor);
        (d, s.windows)
    })
}

fn run(
    tiles: &[Tile],
    scan: impl Fn(&sonarflow_operators::cascade::image::Gray, &ScanParams) -> (Vec<Detection>, u64)
        + Sync,
) -> Hits {
    let p = ScanParams::default();
    let start = Instant::now();
    let out: Vec<(Vec<Detection>, Vec<Rect>, u64)> = tiles
        .par_iter()
        .map(|t| {
            let (d, w) = scan(&t.image, &p);
            (d, t.boxes.clone(), w)
        })
        .collect();
    Hits {
        windows: out.iter().map(|o| o.2).sum(),
        seconds: start.elapsed().as_secs_f64(),
        tiles: out.into_iter().map(|o| (o.0, o.1)).collect(),
    }
}

/// The hits scoring `at` or more, grouped into detections of at least `min_hits` windows.
fn grouped(hits: &Scored, at: f64, min_hits: usize) -> Scored {
    let iou = ScanParams::default().group_iou;
    hits.par_iter()
        .map(|(d, boxes)| {
            let kept: Vec<Detection> = d.iter().filter(|x| x.score >= at).cloned().collect();
            (group(kept, iou, min_hits), boxes.clone())
        })
        .collect()
}

fn f1(c: &Counts) -> f64 {
    let d = c.precision + c.recall;
    if d > 0.0 {
        2.0 * c.precision * c.recall / d
    } else {
        0.0
    }
}

/// Fewest-window counts tried when tuning.
const MIN_HITS: [usize; 7] = [1, 2, 3, 4, 6, 8, 12];

/// The operating point of best F1 at IoU ≥ 0.3 on `hits`: thresholds at every twentieth
/// quantile of the hit scores at or above `floor` (and `floor` itself) × [`MIN_HITS`].
fn tune(hits: &Scored, floor: f64) -> OperatingPoint {
    let mut scores: Vec<f64> = hits
        .iter()
        .flat_map(|(d, _)| d.iter().map(|x| x.score))
        .filter(|&s| s >= floor)
        .collect();
    scores.sort_by(f64::total_cmp);
    let mut thresholds = vec![floor];
    for q in 1..20 {
        if let Some(&s) = scores.get(q * scores.len() / 20) {
            thresholds.push(s);
        }
    }
    thresholds.dedup();
    let mut best = OperatingPoint {
        threshold: floor,
        min_hits: 2,
        tuned_f1: Some(-1.0),
    };
    for &t in &thresholds {
        for &m in &MIN_HITS {
            let c = count(&grouped(hits, t, m), Criterion::Iou(0.3), t);
            let f = f1(&c);
            if f > best.tuned_f1.unwrap_or(-1.0) {
                best = OperatingPoint {
                    threshold: t,
                    min_hits: m,
                    tuned_f1: Some(f),
                };
            }
        }
    }
    best
}

/// The tuned operating points of the cascade and the template.
pub struct Tuned {
    pub cascade: OperatingPoint,
    pub template: OperatingPoint,
}

/// Tunes both detectors on labelled tiles (for F1 at IoU ≥ 0.3). The cascade's threshold
/// is not set below its trained one by more than its last layer was opened.
pub fn tune_on(model: &Cascade, tiles: &[Tile]) -> Tuned {
    let labelled: Vec<Tile> = tiles.iter().filter(|t| t.labelled).cloned().collect();
    let c = cascade_hits(model, &labelled);
    let t = template_hits(model, &labelled, TEMPLATE_FLOOR);
    Tuned {
        cascade: tune(&c.tiles, -PR_OPENING),
        template: tune(&t.tiles, TEMPLATE_FLOOR),
    }
}

/// The model with its last layer's threshold moved to the operating point and its
/// `min_hits` set: what a graph's `sss.cascade` should load.
pub fn at_point(model: &Cascade, point: &OperatingPoint) -> Cascade {
    let mut m = model.clone();
    if let Some(last) = m.stages.last_mut() {
        last.threshold += point.threshold;
    }
    m.min_hits = Some(point.min_hits);
    m
}

fn detector(hits: &Hits, point: &OperatingPoint, floor: f64) -> Detector {
    let at_point = grouped(&hits.tiles, point.threshold, point.min_hits);
    let open = grouped(&hits.tiles, floor, point.min_hits);
    let (pr, ap) = pr_curve(&open, Criterion::Iou(0.3));
    let (_, ap_c) = pr_curve(&open, Criterion::CentreInBox);
    Detector {
        iou_0_3: count(&at_point, Criterion::Iou(0.3), point.threshold),
        centre_in_box: count(&at_point, Criterion::CentreInBox, point.threshold),
        ap_iou_0_3: ap,
        ap_centre_in_box: ap_c,
        pr_iou_0_3: pr,
        point: *point,
        windows: hits.windows,
        seconds: hits.seconds,
        windows_per_s: hits.windows as f64 / hits.seconds.max(1e-9),
    }
}

/// The cascade (at `cascade_point`, or as trained with the model's `min_hits`) and, with a
/// tuned point, the template on a set; the window rates per layer.
pub fn evaluate(model: &Cascade, tiles: &[Tile], tuned: Option<&Tuned>, name: &str) -> Evaluation {
    let labelled: Vec<Tile> = tiles.iter().filter(|t| t.labelled).cloned().collect();
    let point = tuned.map(|t| t.cascade).unwrap_or(OperatingPoint {
        threshold: 0.0,
        min_hits: model.min_hits_for(&ScanParams::default()),
        tuned_f1: None,
    });
    let hits = cascade_hits(model, tiles);
    let detections = grouped(&hits.tiles, point.threshold, point.min_hits)
        .into_iter()
        .map(|(d, _)| d)
        .collect();
    let eval_hits = Hits {
        tiles: hits
            .tiles
            .into_iter()
            .zip(tiles)
            .filter(|(_, t)| t.labelled)
            .map(|(s, _)| s)
            .collect(),
        ..hits
    };
    let cascade = detector(&eval_hits, &point, -PR_OPENING);
    let template_d = tuned.map(|t| {
        let h = template_hits(model, &labelled, TEMPLATE_FLOOR.min(t.template.threshold));
        detector(&h, &t.template, TEMPLATE_FLOOR)
    });
    let p = TrainParams {
        window_w: model.window_w,
        window_h: model.window_h,
        ..TrainParams::default()
    };
    let pos = positives(&labelled, &p, 0);
    let empty = Cascade {
        stages: Vec::new(),
        ..model.clone()
    };
    let (neg, _, _) = mine(
        &labelled,
        &empty,
        BACKGROUND_WINDOWS,
        10 * BACKGROUND_WINDOWS as u64,
        77,
    );
    Evaluation {
        set: name.to_string(),
        images: labelled
            .iter()
            .map(|t| &t.path)
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        tiles: labelled.len(),
        boxes: labelled.iter().map(|t| t.boxes.len()).sum(),
        cascade,
        template: template_d,
        layers: layer_rates(model, &pos, &neg),
        background_windows: neg.len(),
        detections,
    }
}

pub fn summary(e: &Evaluation) -> String {
    let mut s = format!(
        "{}: {} images, {} boxes\n  cascade (threshold {:+.3}, {} windows):  IoU>=0.3 precision {:.3} recall {:.3} (TP {} FP {} FN {}), AP {:.3}; centre-in-box precision {:.3} recall {:.3}; {:.0} windows/s",
        e.set, e.images, e.boxes, e.cascade.point.threshold, e.cascade.point.min_hits,
        e.cascade.iou_0_3.precision, e.cascade.iou_0_3.recall, e.cascade.iou_0_3.tp, e.cascade.iou_0_3.fp, e.cascade.iou_0_3.fn_,
        e.cascade.ap_iou_0_3, e.cascade.centre_in_box.precision, e.cascade.centre_in_box.recall, e.cascade.windows_per_s
    );
    if let Some(t) = &e.template {
        s += &format!(
            "\n  template (threshold {:.3}, {} windows): IoU>=0.3 precision {:.3} recall {:.3} (TP {} FP {} FN {}), AP {:.3}; centre-in-box precision {:.3} recall {:.3}",
            t.point.threshold, t.point.min_hits, t.iou_0_3.precision, t.iou_0_3.recall, t.iou_0_3.tp, t.iou_0_3.fp, t.iou_0_3.fn_,
            t.ap_iou_0_3, t.centre_in_box.precision, t.centre_in_box.recall
        );
    }
    s += "\n  layer  features  detection (per layer / cumulative)  false positives (per layer / cumulative)";
    for l in &e.layers {
        s += &format!(
            "\n  {:>5}  {:>8}  {:>8.4} / {:.4}  {:>8.4} / {:.2e}",
            l.layer,
            l.features,
            l.detection_rate,
            l.detection_cumulative,
            l.false_positive_rate,
            l.false_positive_cumulative
        );
    }
    s
}

/// `evaluation.json`, `pr.png`, `detections.csv` and (with `images`) annotated PNGs.
pub fn write_outputs(
    dir: &Path,
    tiles: &[Tile],
    e: &Evaluation,
    images: bool,
    rep: &LoadReport,
) -> Result<(), String> {
    let w = |name: &str, bytes: Vec<u8>| {
        std::fs::write(dir.join(name), bytes)
            .map_err(|err| format!("cannot write `{}`: {err}", dir.join(name).display()))
    };
    let mut json = serde_json::to_value(e).unwrap_or_default();
    json["load"] = serde_json::json!({
        "malformed_lines": rep.malformed_lines, "degenerate_boxes": rep.degenerate_boxes,
        "specks": rep.specks, "unreadable_images": rep.unreadable_images, "warnings": rep.warnings,
    });
    w(
        "evaluation.json",
        serde_json::to_vec_pretty(&json).unwrap_or_default(),
    )?;
    let mut csv = String::from("image,side,x_px,y_px,w_px,h_px,score,windows\n");
    for (t, d) in tiles.iter().zip(&e.detections) {
        for x in d {
            let r = t.to_image(&x.rect);
            csv += &format!(
                "{},{:?},{:.1},{:.1},{:.1},{:.1},{:.4},{}\n",
                t.path.display(),
                t.side,
                r.x,
                r.y,
                r.w,
                r.h,
                x.score,
                x.hits
            );
        }
    }
    w("detections.csv", csv.into_bytes())?;
    if e.boxes > 0 {
        let mut curves = vec![(
            format!("cascade (AP {:.3})", e.cascade.ap_iou_0_3),
            e.cascade.pr_iou_0_3.clone(),
        )];
        if let Some(t) = &e.template {
            curves.push((
                format!("matched template (AP {:.3})", t.ap_iou_0_3),
                t.pr_iou_0_3.clone(),
            ));
        }
        let img = sonarflow_operators::eval::detections_figure::render(
            &format!("{}: image detections at IoU >= 0.3", e.set),
            &curves,
        );
        img.save(dir.join("pr.png"))
            .map_err(|err| format!("cannot write pr.png: {err}"))?;
    }
    if images {
        annotate(dir, tiles, e)?;
    }
    Ok(())
}

/// Each image with its labelled boxes (green) and the cascade's detections (red).
fn annotate(dir: &Path, tiles: &[Tile], e: &Evaluation) -> Result<(), String> {
    let out = dir.join("images");
    std::fs::create_dir_all(&out)
        .map_err(|err| format!("cannot create `{}`: {err}", out.display()))?;
    let mut by_image: std::collections::BTreeMap<&Path, Vec<usize>> = Default::default();
    for (k, t) in tiles.iter().enumerate() {
        by_image.entry(t.path.as_path()).or_default().push(k);
    }
    for (path, ks) in by_image {
        let Ok(img) = image::open(path) else { continue };
        let mut rgb = img.to_rgb8();
        for &k in &ks {
            let t = &tiles[k];
            for b in &t.boxes {
                rectangle(&mut rgb, &t.to_image(b), [40, 220, 40]);
            }
            for d in &e.detections[k] {
                rectangle(&mut rgb, &t.to_image(&d.rect), [255, 40, 40]);
            }
        }
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        rgb.save(out.join(format!("{name}.png")))
            .map_err(|err| format!("cannot write `{}`: {err}", out.display()))?;
    }
    Ok(())
}

fn rectangle(img: &mut image::RgbImage, r: &Rect, c: [u8; 3]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (x0, y0) = (r.x.round() as i64, r.y.round() as i64);
    let (x1, y1) = ((r.x + r.w).round() as i64, (r.y + r.h).round() as i64);
    let mut put = |x: i64, y: i64| {
        if x >= 0 && y >= 0 && x < w && y < h {
            img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    };
    for x in x0..=x1 {
        put(x, y0);
        put(x, y1);
    }
    for y in y0..=y1 {
        put(x0, y);
        put(x1, y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hit(x: f64, y: f64, score: f64) -> Detection {
        Detection {
            rect: Rect {
                x,
                y,
                w: 20.0,
                h: 12.0,
            },
            score,
            hits: 1,
        }
    }

    #[test]
    fn tuning_finds_the_threshold_and_window_count_that_separate_objects() {
        // Two objects, each found by five windows scoring 1-3; background windows alone
        // (scoring up to 5) or in pairs scoring below 0.5.
        let mut tiles: Scored = Vec::new();
        for k in 0..4 {
            let obj = Rect {
                x: 100.0,
                y: 50.0 + k as f64,
                w: 20.0,
                h: 12.0,
            };
            let mut d: Vec<Detection> = (0..5)
                .map(|i| hit(obj.x + i as f64, obj.y, 1.0 + 0.5 * i as f64))
                .collect();
            d.push(hit(300.0, 10.0, 5.0));
            d.push(hit(10.0, 200.0, 0.4));
            d.push(hit(11.0, 200.0, 0.3));
            tiles.push((d, vec![obj]));
        }
        let p = tune(&tiles, -10.0);
        assert_eq!(p.tuned_f1, Some(1.0));
        assert!(p.min_hits >= 2 && p.min_hits <= 5, "{p:?}");
        let c = count(
            &grouped(&tiles, p.threshold, p.min_hits),
            Criterion::Iou(0.3),
            p.threshold,
        );
        assert_eq!((c.tp, c.fp, c.fn_), (4, 0, 0));
        // As trained (every window, groups of one) the lone background windows count.
        let loose = count(&grouped(&tiles, -10.0, 1), Criterion::Iou(0.3), -10.0);
        assert_eq!(loose.fp, 8);
    }
}
