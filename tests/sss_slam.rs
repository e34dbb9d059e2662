//! The submap SLAM with JCBB (`graphs/sss_slam.toml`) on held-out seeds of the simulator:
//! it beats dead reckoning, its pose covariance is mostly consistent, with false detections
//! JCBB keeps the pose better than individual compatibility, the same seed gives the same
//! bytes; and it runs over the real Iver2 log.

use std::path::{Path, PathBuf};

mod common;

/// The test's scratch folder (removed when the test ends).
fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("slam-{name}"))
}

fn run(graph: &str, out: &Path, sets: &[String]) {
    let mut args = vec![
        "run".to_string(),
        graph.to_string(),
        "--quiet".to_string(),
        "--set".to_string(),
        format!("vars.out=\"{}\"", out.display()),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.clone());
    }
    common::sonarflow_ok(&args);
}

fn json(path: PathBuf) -> serde_json::Value {
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

#[test]
fn the_submap_slam_beats_dead_reckoning_and_its_covariance_holds_the_error() {
    let out = scratch("beats");
    run("graphs/sss_slam.toml", &out, &["vars.seed=14".into()]);
    let (slam, est, dr) = (
        json(out.join("slam.json")),
        json(out.join("slam_trajectory.json")),
        json(out.join("dr_trajectory.json")),
    );
    let (e, d) = (f(&est["mean_m"]), f(&dr["mean_m"]));
    println!("seed 14: SLAM {e:.2} m, dead reckoning {d:.2} m; {slam}");
    assert!(e < 0.7 * d, "SLAM {e:.2} m against dead reckoning {d:.2} m");
    assert!(slam["loops_accepted"].as_u64().unwrap() >= 3, "{slam}");
    assert!(f(&est["nees"]["within"]) > 0.6, "{}", est["nees"]["within"]);
    let (matched, truth) = (
        slam["map_matched"].as_u64().unwrap(),
        slam["true_landmarks"].as_u64().unwrap(),
    );
    // Landmarks farther than 5 m from their true place are not counted as mapped.
    assert!(
        matched * 2 >= truth,
        "{matched} of {truth} landmarks mapped"
    );
    assert!(out.join("slam_trajectory.png").exists());
}

#[test]
fn with_false_detections_jcbb_keeps_the_pose_better_than_individual_compatibility() {
    let mut results = Vec::new();
    for association in ["jcbb", "individual"] {
        let out = scratch(association);
        run(
            "graphs/sss_slam.toml",
            &out,
            &[
                "vars.seed=15".into(),
                "vars.false_rate=0.2".into(),
                format!("slam.association=\"{association}\""),
            ],
        );
        let (slam, est) = (
            json(out.join("slam.json")),
            json(out.join("slam_trajectory.json")),
        );
        println!(
            "{association}: {:.2} m, {} unmatched landmarks",
            f(&est["mean_m"]),
            slam["map_unmatched"]
        );
        results.push(f(&est["mean_m"]));
    }
    // (Over seeds 11-20 JCBB's map also holds fewer unmatched landmarks, 111 against 161 on
    // average, but not on every seed: docs/results/sss-slam.)
    let (jcbb, ic) = (results[0], results[1]);
    assert!(jcbb < ic, "pose error: JCBB {jcbb:.2} m, IC {ic:.2} m");
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let (a, b) = (scratch("same-a"), scratch("same-b"));
    let sets = [
        "vars.seed=16".to_string(),
        "vars.false_rate=0.05".to_string(),
    ];
    run("graphs/sss_slam.toml", &a, &sets);
    run("graphs/sss_slam.toml", &b, &sets);
    for file in ["slam.json", "slam_trajectory.json", "slam_trajectory.png"] {
        assert!(
            std::fs::read(a.join(file)).unwrap() == std::fs::read(b.join(file)).unwrap(),
            "{file} differs"
        );
    }
}

#[test]
fn the_iver2_log_gives_a_map() {
    if common::shared_data("xtf/scotsman-iver2.xtf").is_none() {
        println!("skipping: ../shared/data/xtf/scotsman-iver2.xtf is absent");
        return;
    }
    let out = scratch("xtf");
    run("graphs/sss_slam_xtf.toml", &out, &[]);
    let slam = json(out.join("slam.json"));
    println!("{slam}");
    assert!(slam["landmarks"].as_u64().unwrap() > 0, "{slam}");
    assert!(slam["submaps"].as_u64().unwrap() >= 1);
    assert!(out.join("slam_map.png").exists());
    let vs_log = json(out.join("slam_vs_log_nav.json"));
    assert!(vs_log["poses"].as_u64().unwrap() > 100, "{vs_log}");
}
