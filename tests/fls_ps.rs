//! `graphs/fls_ps_tank.toml` end to end through the command line, on a seed the suite was not
//! tuned on (seeds 1-4 were): the fused cloud corrects the front slope the FLS alone leaves in
//! front of an upright cylinder and a low brick, the single-sonar slope is the one eq. 21 predicts (in the
//! adopted reading), and the outputs are complete.

mod common;

use std::path::Path;
use std::process::Command;

fn run(out: &Path, extra: &[&str]) -> std::process::Output {
    let out_var = format!("vars.out={}", out.display());
    let mut args = vec![
        "run",
        "graphs/fls_ps_tank.toml",
        "--quiet",
        "--set",
        &out_var,
    ];
    for e in extra {
        args.extend(["--set", e]);
    }
    Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(&args)
        .output()
        .unwrap()
}

fn measure(o: &serde_json::Value, cloud: &str, key: &str) -> f64 {
    o[cloud][key].as_f64().unwrap_or(f64::NAN)
}

#[test]
fn the_fused_cloud_corrects_the_front_slope_the_fls_leaves() {
    let out = common::Scratch::new("fls-ps");
    let r = run(
        &out,
        &[
            "vars.experiment=2",
            "vars.seed=5",
            r#"sim.objects=["brick", "cylinder"]"#,
        ],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = std::fs::read_to_string(out.join("exp2_objects.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let objects = v["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 2, "{text}");
    let cyl = objects.iter().find(|o| o["name"] == "cylinder").unwrap();
    let (single, fused) = (
        measure(cyl, "single", "slope_error"),
        measure(cyl, "fused", "slope_error"),
    );
    // The FLS alone: a front slope near eq. 21's 52.5° before an upright face (error ~0.4).
    assert!(single > 0.3, "single-sonar slope error {single}");
    assert!(
        fused < 0.15 && fused < single / 2.0,
        "fused {fused} vs single {single}"
    );
    assert!(
        measure(cyl, "fused", "iou_bottom") > measure(cyl, "single", "iou_bottom"),
        "{cyl}"
    );
    // The brick's 0.19 m face gives the PS a handful of echoes, its top corner smeared up
    // and away: the front envelope still finds the face, and every measure improves.
    let brick = objects.iter().find(|o| o["name"] == "brick").unwrap();
    for (key, lower) in [
        ("slope_error", true),
        ("volume_error", true),
        ("iou_bottom", false),
        ("iou_lateral", false),
    ] {
        let (s, f) = (measure(brick, "single", key), measure(brick, "fused", key));
        assert!(
            if lower { f < s } else { f > s },
            "brick {key}: single {s}, fused {f}"
        );
    }
    assert!(measure(brick, "fused", "slope_error") < 0.2, "{brick}");
    // Heights stay the FLS's (eq. 16), within 3 cm of the truth in both clouds.
    for cloud in ["single", "fused"] {
        let h = measure(cyl, cloud, "height_m");
        assert!((h - 0.5).abs() < 0.03, "{cloud} height {h}");
    }
    // Table 1's row: the measured front slope is the adopted reading's, not eq. 21 as printed.
    let t = &v["table_1"];
    let measured = t["measured_deg"].as_f64().unwrap();
    let adopted = t["predicted_deg"].as_f64().unwrap();
    let printed = t["predicted_as_printed_deg"].as_f64().unwrap();
    assert!(
        (adopted - 52.51).abs() < 0.01 && (printed - 59.39).abs() < 0.01,
        "{t}"
    );
    assert!((measured - adopted).abs() < 3.0, "{t}");
    assert!(
        (measured - adopted).abs() < (measured - printed).abs(),
        "{t}"
    );

    // The clouds: PLY headers that count their vertices, and figures.
    for name in ["exp2_fused.ply", "exp2_single.ply"] {
        let ply = std::fs::read_to_string(out.join(name)).unwrap();
        let (head, body) = ply.split_once("end_header\n").unwrap();
        let n: usize = head
            .lines()
            .find_map(|l| l.strip_prefix("element vertex "))
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(body.lines().count(), n, "{name}");
        assert!(n > 10_000, "{name}: {n} points");
    }
    for name in ["exp2_fused.png", "exp2_single.png"] {
        let png = image::open(out.join(name)).unwrap();
        assert!(png.width() >= 1600 && png.height() > 300, "{name}");
    }
    assert!(out.join("exp2_objects.md").is_file());
    let fig = image::open(out.join("exp2_objects.png")).unwrap();
    // Two objects, a row each of four panels.
    assert!(
        fig.width() == 1600 && fig.height() > 600,
        "{}x{}",
        fig.width(),
        fig.height()
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_bad_experiment_or_object_is_a_clear_error() {
    let out = common::Scratch::new("fls-ps-bad");
    let r = run(&out, &["vars.experiment=4"]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("experiment 4") && err.contains("Table 3"),
        "{err}"
    );
    let r = run(&out, &[r#"sim.objects=["boat"]"#]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("no object \"boat\""), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}
