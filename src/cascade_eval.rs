//! The evaluation `sonarflow detect` writes for a labelled set: the cascade's image
//! detections (at its operating point and over its last layer's threshold), the template
//! baseline's, and the Table II analogue on windows.

use rayon::prelude::*;
use serde::Serialize;
use sonarflow_operators::cascade::model::{Cascade, Detection, Rect, ScanParams};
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
    /// At the operating point (the cascade's own thresholds; the template's tuned one).
    pub iou_0_3: Counts,
    pub centre_in_box: Counts,
    /// Average precision over the score threshold (VOC's monotone area).
    pub ap_iou_0_3: f64,
    pub ap_centre_in_box: f64,
    pub pr_iou_0_3: Vec<PrPoint>,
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
    pub template_threshold: Option<f64>,
    /// Table II analogue: window rates per layer on the set's boxes and background.
    pub layers: Vec<LayerRates>,
    pub background_windows: usize,
    #[serde(skip)]
    pub detections: Vec<Vec<Detection>>,
}

type Scored = Vec<(Vec<Detection>, Vec<Rect>)>;

/// The cascade's detections on every tile, with the last layer opened by [`PR_OPENING`]:
/// scores are margins over the real threshold (≥ 0 at the operating point).
fn scan_cascade(model: &Cascade, tiles: &[Tile]) -> (Scored, u64, f64) {
    let mut open = model.clone();
    if let Some(last) = open.stages.last_mut() {
        last.threshold -= PR_OPENING;
    }
    let p = ScanParams::default();
    let start = Instant::now();
    let out: Vec<(Vec<Detection>, Vec<Rect>, u64)> = tiles
        .par_iter()
        .map(|t| {
            let (mut d, s) = open.detect(&t.image, &p);
            for x in &mut d {
                x.score -= PR_OPENING;
            }
            (d, t.boxes.clone(), s.windows)
        })
        .collect();
    let secs = start.elapsed().as_secs_f64();
    let windows = out.iter().map(|o| o.2).sum();
    (out.into_iter().map(|o| (o.0, o.1)).collect(), windows, secs)
}

fn scan_template(model: &Cascade, tiles: &[Tile], floor: f64) -> (Scored, u64, f64) {
    let t = Template::new(model.window_w, model.window_h);
    let p = ScanParams::default();
    let start = Instant::now();
    let out: Vec<(Vec<Detection>, Vec<Rect>, u64)> = tiles
        .par_iter()
        .map(|tile| {
            let (hits, s) = t.scan(&tile.image, &p, floor);
            let d = sonarflow_operators::cascade::model::group(hits, p.group_iou, p.min_hits);
            (d, tile.boxes.clone(), s.windows)
        })
        .collect();
    let secs = start.elapsed().as_secs_f64();
    let windows = out.iter().map(|o| o.2).sum();
    (out.into_iter().map(|o| (o.0, o.1)).collect(), windows, secs)
}

fn f1(c: &Counts) -> f64 {
    let d = c.precision + c.recall;
    if d > 0.0 {
        2.0 * c.precision * c.recall / d
    } else {
        0.0
    }
}

/// The template threshold of best F1 at IoU ≥ 0.3 on labelled tiles.
pub fn tune_template(model: &Cascade, tiles: &[Tile]) -> f64 {
    let labelled: Vec<Tile> = tiles.iter().filter(|t| t.labelled).cloned().collect();
    let (scored, _, _) = scan_template(model, &labelled, TEMPLATE_FLOOR);
    let (pts, _) = pr_curve(&scored, Criterion::Iou(0.3));
    pts.iter()
        .map(|p| {
            let c = count(&scored, Criterion::Iou(0.3), p.threshold);
            (p.threshold, f1(&c))
        })
        .fold((TEMPLATE_FLOOR, -1.0), |b, x| if x.1 > b.1 { x } else { b })
        .0
}

fn detector(scored: &Scored, at: f64, windows: u64, seconds: f64) -> Detector {
    let (pr, ap) = pr_curve(scored, Criterion::Iou(0.3));
    let (_, ap_c) = pr_curve(scored, Criterion::CentreInBox);
    Detector {
        iou_0_3: count(scored, Criterion::Iou(0.3), at),
        centre_in_box: count(scored, Criterion::CentreInBox, at),
        ap_iou_0_3: ap,
        ap_centre_in_box: ap_c,
        pr_iou_0_3: pr,
        windows,
        seconds,
        windows_per_s: windows as f64 / seconds.max(1e-9),
    }
}

pub fn evaluate(model: &Cascade, tiles: &[Tile], template: Option<f64>, name: &str) -> Evaluation {
    let labelled: Vec<Tile> = tiles.iter().filter(|t| t.labelled).cloned().collect();
    let (scored, windows, secs) = scan_cascade(model, tiles);
    let detections = scored
        .iter()
        .map(|(d, _)| d.iter().filter(|d| d.score >= 0.0).cloned().collect())
        .collect();
    let eval_scored: Scored = scored
        .into_iter()
        .zip(tiles)
        .filter(|(_, t)| t.labelled)
        .map(|(s, _)| s)
        .collect();
    let cascade = detector(&eval_scored, 0.0, windows, secs);
    let template_d = template.map(|thr| {
        let (s, w, secs) = scan_template(model, &labelled, TEMPLATE_FLOOR.min(thr));
        detector(&s, thr, w, secs)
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
        template_threshold: template,
        layers: layer_rates(model, &pos, &neg),
        background_windows: neg.len(),
        detections,
    }
}

pub fn summary(e: &Evaluation) -> String {
    let mut s = format!(
        "{}: {} images, {} boxes\n  cascade:  IoU>=0.3 precision {:.3} recall {:.3} (TP {} FP {} FN {}), AP {:.3}; centre-in-box precision {:.3} recall {:.3}; {:.0} windows/s",
        e.set, e.images, e.boxes,
        e.cascade.iou_0_3.precision, e.cascade.iou_0_3.recall, e.cascade.iou_0_3.tp, e.cascade.iou_0_3.fp, e.cascade.iou_0_3.fn_,
        e.cascade.ap_iou_0_3, e.cascade.centre_in_box.precision, e.cascade.centre_in_box.recall, e.cascade.windows_per_s
    );
    if let Some(t) = &e.template {
        s += &format!(
            "\n  template: IoU>=0.3 precision {:.3} recall {:.3} (TP {} FP {} FN {}), AP {:.3}; centre-in-box precision {:.3} recall {:.3}",
            t.iou_0_3.precision, t.iou_0_3.recall, t.iou_0_3.tp, t.iou_0_3.fp, t.iou_0_3.fn_,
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
