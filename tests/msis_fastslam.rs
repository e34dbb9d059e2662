//! `graphs/msis_fastslam.toml` end to end through the command line: the same seed gives the
//! identical trajectory file twice, every output is written, and `sonarflow sweep` summarises
//! the runs of several seeds.

mod common;

use std::path::Path;
use std::process::Command;

fn sonarflow(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sonarflow {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn run(out: &Path, seed: u64) -> String {
    let out_var = format!("vars.out={}", out.display());
    let seed_var = format!("vars.seed={seed}");
    sonarflow(&[
        "run",
        "graphs/msis_fastslam.toml",
        "--quiet",
        "--set",
        &out_var,
        "--set",
        &seed_var,
        "--set",
        "vars.particles=300",
    ]);
    std::fs::read_to_string(out.join(format!("estimate_seed{seed}.tum"))).unwrap()
}

#[test]
fn a_seed_gives_the_identical_trajectory_and_a_sweep_summarises_seeds() {
    let base = common::Scratch::new("fastslam");
    let (a, b) = (base.join("a"), base.join("b"));
    let first = run(&a, 4);
    assert_eq!(first, run(&b, 4), "seed 4 twice");
    assert!(
        first.lines().count() > 200,
        "{} poses",
        first.lines().count()
    );
    for f in [
        "truth_seed4.tum",
        "trajectory_seed4.json",
        "trajectory_seed4.png",
    ] {
        assert!(a.join(f).is_file(), "{f} written");
    }
    let png = image::open(a.join("trajectory_seed4.png")).unwrap();
    assert!(png.width() > 300 && png.height() > 400);

    let collect = format!("{}/trajectory_seed{{seed}}.json", a.display());
    let summary = a.join("seeds.json");
    let out = sonarflow(&[
        "sweep",
        "graphs/msis_fastslam.toml",
        "--var",
        "seed=4..5",
        "--set",
        &format!("vars.out={}", a.display()),
        "--set",
        "vars.particles=300",
        "--collect",
        &collect,
        "--summary",
        summary.to_str().unwrap(),
        "--series-png",
        a.join("seeds.png").to_str().unwrap(),
    ]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("mean_m") && table.contains("over 2 runs of seed"),
        "{table}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let runs = s["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    let means: Vec<f64> = runs
        .iter()
        .map(|r| r["fields"]["mean_m"].as_f64().unwrap())
        .collect();
    let avg = s["summary"]["mean_m"]["mean"].as_f64().unwrap();
    assert!((avg - (means[0] + means[1]) / 2.0).abs() < 1e-9);
    // Even 300 particles keep the harbour well inside the paper's 7 m.
    assert!(means.iter().all(|&m| m < 5.0), "{means:?}");
    assert!(a.join("seeds.png").is_file());
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn a_sweep_names_the_missing_result_file() {
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["sweep", "graphs/example.toml", "--var", "x=1..2"])
        .args(["--collect", "/nonexistent/result{x}.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent/result1.json") && err.contains("x = 1"),
        "{err}"
    );
}
