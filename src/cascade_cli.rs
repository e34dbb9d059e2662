//! `sonarflow train cascade` and `sonarflow detect`: the cascade of the cascade paper (001)
//! trained on labelled side-scan images, and run over images with or without labels.

use clap::Args;
use sonarflow_operators::cascade::features::FeatureSet;
use sonarflow_operators::cascade::train::{split, train, ThresholdOn, TrainParams};
use sonarflow_operators::formats::labelled::{load, LoadReport, Tile};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args)]
pub struct CascadeArgs {
    /// Labelled image folders: YOLO (`NAME.jpg` + `NAME.txt`) or masks (`images/` + `masks/`).
    #[arg(required = true)]
    sets: Vec<PathBuf>,
    /// Where to write the model (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the validation split, augmentation and negative mining.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Augmented copies of each positive.
    #[arg(long, default_value_t = 3)]
    augment: usize,
    /// Layers to train (at most Table I's 7; up to 40 with uniform targets).
    #[arg(long, default_value_t = 7)]
    layers: usize,
    /// Every layer's detection-rate target in place of Table I's (with
    /// `--false-positive-target`).
    #[arg(long, requires = "false_positive_target")]
    detection_target: Option<f64>,
    /// Every layer's false-positive-rate target in place of Table I's.
    #[arg(long, requires = "detection_target")]
    false_positive_target: Option<f64>,
    /// Let a layer that has spent Table I's feature budget without meeting its false-positive
    /// target go on up to this many features.
    #[arg(long)]
    max_features: Option<usize>,
    /// Which samples set each layer's threshold: `training` (the positives reaching the layer,
    /// as OpenCV's traincascade) or `validation` (the held-out fifth).
    #[arg(long, value_enum, default_value_t = On::Training)]
    threshold_on: On,
    /// The features to choose from: `paper` (two-region along range and centroid distances)
    /// or `along-track` (those and the along-track edge and band features).
    #[arg(long, value_enum, default_value_t = Set::AlongTrack)]
    features: Set,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Set {
    Paper,
    AlongTrack,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum On {
    Training,
    Validation,
}

/// Loads every set, printing what was dropped.
pub fn load_sets(sets: &[PathBuf]) -> Result<(Vec<Tile>, LoadReport), String> {
    let mut tiles = Vec::new();
    let mut rep = LoadReport::default();
    for s in sets {
        let (t, r) = load(s)?;
        eprintln!(
            "{}: {} images, {} tiles, {} boxes ({} malformed lines, {} degenerate boxes, {} specks, {} unreadable images dropped)",
            s.display(),
            r.images,
            r.tiles,
            r.boxes,
            r.malformed_lines,
            r.degenerate_boxes,
            r.specks,
            r.unreadable_images
        );
        for w in &r.warnings {
            eprintln!("  warning: {w}");
        }
        tiles.extend(t);
        rep.merge(r);
    }
    Ok((tiles, rep))
}

pub fn train_cascade(a: &CascadeArgs) -> ExitCode {
    let (tiles, rep) = match load_sets(&a.sets) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if rep.boxes == 0 {
        eprintln!("error: no labelled boxes in {:?}", a.sets);
        return ExitCode::from(2);
    }
    let mut p = TrainParams {
        seed: a.seed,
        augment: a.augment,
        max_features: a.max_features,
        features_set: match a.features {
            Set::Paper => FeatureSet::Paper,
            Set::AlongTrack => FeatureSet::AlongTrack,
        },
        threshold_on: match a.threshold_on {
            On::Training => ThresholdOn::Training,
            On::Validation => ThresholdOn::Validation,
        },
        ..TrainParams::default()
    };
    let layers = a.layers.clamp(1, 40);
    if let (Some(d), Some(f)) = (a.detection_target, a.false_positive_target) {
        // The same targets for every layer (OpenCV traincascade's way), Table I's last
        // feature budget for the layers past its seventh.
        p.detection = vec![d; layers];
        p.false_positive = vec![f; layers];
        p.features = (0..layers).map(|l| p.features[l.min(6)]).collect();
    } else if layers > 7 {
        eprintln!("error: Table I has 7 layers; give --detection-target and --false-positive-target for more");
        return ExitCode::from(2);
    }
    p.detection.truncate(layers);
    p.false_positive.truncate(layers);
    p.features.truncate(layers);
    let start = Instant::now();
    let (mut cascade, logs) = train(tiles, &p, &|line| {
        eprintln!("[{:7.1} s] {line}", start.elapsed().as_secs_f64())
    });
    cascade.training = serde_json::json!({
        "sets": a.sets.iter().map(|s| s.display().to_string()).collect::<Vec<_>>(),
        "params": p,
        "layers": logs,
        "boxes": rep.boxes,
        "seconds": (start.elapsed().as_secs_f64() * 10.0).round() / 10.0,
    });
    println!("layer  features  detection  false positives  cumulative FP (background windows)");
    for l in &logs {
        println!(
            "{:>5}  {:>8}  {:>9.4}  {:>15.4}  {:>10.2e}",
            l.layer,
            l.features,
            l.detection_rate,
            l.false_positive_rate,
            l.cumulative_false_positive
        );
    }
    write_json(&a.out, &cascade)
}

fn write_json(path: &Path, v: &impl serde::Serialize) -> ExitCode {
    let text = serde_json::to_string_pretty(v).unwrap_or_default();
    if let Some(d) = path.parent() {
        let _ = std::fs::create_dir_all(d);
    }
    match std::fs::write(path, text) {
        Ok(()) => {
            println!("wrote {}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: cannot write `{}`: {e}", path.display());
            ExitCode::from(1)
        }
    }
}

#[derive(Args)]
pub struct DetectArgs {
    /// The cascade model (JSON from `sonarflow train cascade`).
    model: PathBuf,
    /// Image folders: labelled (YOLO or masks: evaluated against their labels) or plain
    /// waterfall images (port left, starboard right).
    #[arg(required = true)]
    sets: Vec<PathBuf>,
    /// Output folder: per set, `detections.csv`, annotated images and (labelled sets)
    /// `evaluation.json` with `pr.png`.
    #[arg(long)]
    out: PathBuf,
    /// The model's training sets: the operating points of the cascade (its last layer's
    /// threshold and the fewest windows a detection needs) and of the matched-template
    /// baseline are tuned for F1 at IoU ≥ 0.3 on their validation fifth (the images the
    /// training held out, by the model's seed), the template is run beside the cascade on
    /// every labelled set, and `model.tuned.json` is written to `--out`.
    #[arg(long, num_args = 1..)]
    tune_on: Vec<PathBuf>,
    /// Do not write annotated images.
    #[arg(long)]
    no_images: bool,
}

pub fn detect(a: &DetectArgs) -> ExitCode {
    match detect_all(a) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn detect_all(a: &DetectArgs) -> Result<(), String> {
    let model = sonarflow_operators::cascade::op::read_model(&a.model)?;
    let tuned = if a.tune_on.is_empty() {
        None
    } else {
        let (tiles, _) = load_sets(&a.tune_on)?;
        let params = &model.training["params"];
        let seed = params["seed"]
            .as_u64()
            .unwrap_or(TrainParams::default().seed);
        let fraction = params["validation"]
            .as_f64()
            .unwrap_or(TrainParams::default().validation);
        let labelled: Vec<Tile> = tiles.into_iter().filter(|t| t.labelled).collect();
        let (_, val) = split(labelled, fraction, seed);
        if val.iter().all(|t| t.boxes.is_empty()) {
            return Err(format!(
                "--tune-on: no labelled boxes in the validation fifth of {:?} ({} tiles): nothing to tune on",
                a.tune_on,
                val.len()
            ));
        }
        let t = crate::cascade_eval::tune_on(&model, &val);
        println!(
            "tuned on the validation fifth of {:?} ({} tiles, seed {seed}): cascade last-layer threshold {:+.3}, {} windows, F1 {:.3}; template threshold {:.3}, {} windows, F1 {:.3}",
            a.tune_on,
            val.len(),
            t.cascade.threshold,
            t.cascade.min_hits,
            t.cascade.tuned_f1.unwrap_or(0.0),
            t.template.threshold,
            t.template.min_hits,
            t.template.tuned_f1.unwrap_or(0.0),
        );
        std::fs::create_dir_all(&a.out)
            .map_err(|e| format!("cannot create `{}`: {e}", a.out.display()))?;
        let mut m = crate::cascade_eval::at_point(&model, &t.cascade);
        m.training["tuned"] = serde_json::json!({
            "sets": a.tune_on.iter().map(|s| s.display().to_string()).collect::<Vec<_>>(),
            "validation_tiles": val.len(),
            "last_layer_threshold_offset": t.cascade.threshold,
            "min_hits": t.cascade.min_hits,
            "f1_iou_0_3": t.cascade.tuned_f1,
        });
        let path = a.out.join("model.tuned.json");
        let json = serde_json::to_vec_pretty(&m).map_err(|e| e.to_string())?;
        std::fs::write(&path, json)
            .map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
        println!("wrote {}", path.display());
        Some(t)
    };
    for set in &a.sets {
        let (tiles, rep) = load_sets(std::slice::from_ref(set))?;
        let name = set_name(set);
        let dir = a.out.join(&name);
        std::fs::create_dir_all(&dir)
            .map_err(|e| format!("cannot create `{}`: {e}", dir.display()))?;
        let ev = crate::cascade_eval::evaluate(&model, &tiles, tuned.as_ref(), &name);
        crate::cascade_eval::write_outputs(&dir, &tiles, &ev, !a.no_images, &rep)?;
        println!("{}", crate::cascade_eval::summary(&ev));
    }
    Ok(())
}

/// `../data/labeled/milco/images_labels/2021` → `milco-images_labels-2021`: the last three
/// components, so sets with the same last folder name stay apart.
fn set_name(p: &Path) -> String {
    let parts: Vec<String> = p
        .components()
        .filter_map(|c| match c {
            std::path::Component::Normal(s) => Some(s.to_string_lossy().to_string()),
            _ => None,
        })
        .collect();
    parts[parts.len().saturating_sub(3)..].join("-")
}
