//! The pillar-mapping suite (`graphs/msis_pier_*.toml`) end to end through the command line, on
//! the held-out pier layout "b" and seeds the suite was not tuned on (it was tuned on pier "a",
//! seeds 21-23, and its classifier trained on pier "a", seeds 1-4).

use sonarflow_operators::classify::confusion::Confusion;
use sonarflow_operators::classify::grid::read_samples_csv;
use sonarflow_operators::classify::svm::Model;
use std::path::{Path, PathBuf};
use std::process::Command;

fn run(graph: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let out_var = format!("vars.out={}", out.display());
    let mut args = vec!["run", graph, "--quiet", "--set", &out_var];
    for e in extra {
        args.extend(["--set", e]);
    }
    Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(&args)
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("sonarflow-pier-{name}-{}", std::process::id()))
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN)
}

#[test]
fn dead_reckoning_drifts_and_the_pillar_map_holds_it_to_the_pillars() {
    let out = scratch("dr");
    let r = run(
        "graphs/msis_pier_dr.toml",
        &out,
        &["vars.scenario=pier_b", "vars.seed=42"],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let dr = json(&out.join("dr_pier_b_seed42_kf_trajectory.json"));
    let map = json(&out.join("dr_pier_b_seed42_r0.2_trajectory.json"));
    let report = json(&out.join("dr_pier_b_seed42_r0.2.json"));
    println!(
        "dead reckoning: mean {:.2} m, max {:.2} m; with the pillar map: mean {:.2} m, max {:.2} m",
        num(&dr, "mean_m"),
        num(&dr, "max_m"),
        num(&map, "mean_m"),
        num(&map, "max_m")
    );
    // The current the water-track DVL cannot see: metres of drift over the run.
    assert!(num(&dr, "max_m") > 8.0, "{dr}");
    assert!(num(&map, "mean_m") < 0.2 * num(&dr, "mean_m"), "{map}");
    assert!(num(&map, "max_m") < 2.0, "{map}");
    assert!(report["mapped_true"].as_u64().unwrap() >= 8, "{report}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_usbl_variant_maps_the_pier_and_replays_exactly() {
    let (a, b) = (scratch("usbl-a"), scratch("usbl-b"));
    for out in [&a, &b] {
        let r = run(
            "graphs/msis_pier_usbl.toml",
            out,
            &["vars.scenario=pier_b", "vars.seed=42"],
        );
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    for name in [
        "usbl_pier_b_seed42_r0.2.json",
        "usbl_pier_b_seed42_r0.2.md",
        "usbl_pier_b_seed42_r0.2.png",
        "usbl_pier_b_seed42_r0.2_trajectory.json",
    ] {
        let (x, y) = (std::fs::read(a.join(name)), std::fs::read(b.join(name)));
        assert_eq!(x.unwrap(), y.unwrap(), "{name} differs between two runs");
    }
    let report = json(&a.join("usbl_pier_b_seed42_r0.2.json"));
    let kf = json(&a.join("usbl_pier_b_seed42_kf_trajectory.json"));
    let map = json(&a.join("usbl_pier_b_seed42_r0.2_trajectory.json"));
    println!(
        "{} of 9 pillars mapped, centre error {:.2} m; trajectory: filter {:.2} m, with the map {:.2} m (means)",
        report["mapped_true"],
        num(&report, "centre_error_m"),
        num(&kf, "mean_m"),
        num(&map, "mean_m")
    );
    // Every pillar of the pier and the pole, none false; the centres within the paper's
    // average RMS (Table IV's 0.44 m) of the truth.
    assert_eq!(report["mapped_true"].as_u64(), Some(9), "{report}");
    assert_eq!(report["false_pillars"].as_u64(), Some(0), "{report}");
    assert!(num(&report, "centre_error_m") < 0.44, "{report}");
    // The stated bound: within 1.5 m of the truth over the whole run, on average no worse
    // than the filter alone.
    assert!(num(&map, "max_m") < 1.5, "{map}");
    assert!(
        num(&map, "mean_m") <= num(&kf, "mean_m") + 0.02,
        "{map} {kf}"
    );
    let grid = &report["grid"];
    assert!((num(grid, "width_m") - 2.0).abs() < 0.3, "{grid}");
    let png = image::open(a.join("usbl_pier_b_seed42_r0.2.png")).unwrap();
    assert!(png.width() == 1000 && png.height() > 400);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn the_shipped_classifier_sorts_held_out_candidates_as_the_paper_does() {
    let out = scratch("features");
    let r = run(
        "graphs/msis_pier_features.toml",
        &out,
        &["vars.scenario=pier_b", "vars.seed=43"],
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = out.join("features_pier_b_seed43.csv");
    let (x, y) = read_samples_csv(&std::fs::read_to_string(&csv).unwrap(), "csv").unwrap();
    assert!(x.len() > 200 && x[0].len() == 40, "{} samples", x.len());
    let model: Model =
        serde_json::from_str(&std::fs::read_to_string("graphs/models/msis_pier.json").unwrap())
            .unwrap();
    let mut c = Confusion::new(&[0, 1, 2]);
    for (f, l) in x.iter().zip(&y) {
        c.add(*l, model.predict(f));
    }
    println!(
        "{}",
        c.markdown(|l| ["nothing", "wall", "pillar"][l as usize].into())
    );
    // The paper's RBF kernel: 0.89 over all classes (Table III).
    assert!(c.accuracy() >= 0.89, "accuracy {}", c.accuracy());
    for m in c.measures() {
        assert!(m.recall > 0.7, "{m:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_bad_scenario_or_mode_is_a_clear_error() {
    let out = scratch("bad");
    let r = run("graphs/msis_pier_usbl.toml", &out, &["vars.scenario=wharf"]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("unknown scenario \"wharf\"") && err.contains("pier_b"),
        "{err}"
    );
    let r = run(
        "graphs/msis_pier_usbl.toml",
        &out,
        &["map.mode=\"relative\""],
    );
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("unknown mode \"relative\""), "{err}");
    let r = run("graphs/msis_pier_usbl.toml", &out, &["map.initial=0.95"]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("between ε_l"));
    // The walls' 9-feature model on the scans: classify.svm names the input it would take.
    let walls = ["svm.model=\"models/msis_walls.json\""];
    let r = run("graphs/msis_pier_usbl.toml", &out, &walls);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    let why = "takes 9 features, so it classifies `candidates`: leave `scans` unconnected";
    assert!(err.contains(why), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

/// Tables V-VI's conclusion on held-out seeds: with the USBL the map's centres are nearest the
/// truth when the radius model assumes the true 0.2 m (the paper's grid measures are flat under
/// the filter's noise, see the page); with the DVL, whose map is consistent, the grid fit's
/// RMS (the paper's measure, which needs no truth) is least there.
#[test]
fn the_radius_sweep_is_least_at_the_true_radius() {
    let out = scratch("radius");
    let mean = |graph: &str,
                prefix: &str,
                radius: &str,
                seeds: &[u32],
                key: &dyn Fn(&serde_json::Value) -> f64| {
        let total: f64 = seeds
            .iter()
            .map(|s| {
                let seed = format!("vars.seed={s}");
                let r = format!("vars.radius={radius}");
                let o = run(graph, &out, &["vars.scenario=pier_b", &seed, &r]);
                assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                key(&json(
                    &out.join(format!("{prefix}_pier_b_seed{s}_r{radius}.json")),
                ))
            })
            .sum();
        total / seeds.len() as f64
    };
    let centre = |v: &serde_json::Value| num(v, "centre_error_m");
    let usbl = |r| {
        mean(
            "graphs/msis_pier_usbl.toml",
            "usbl",
            r,
            &[56, 57, 58],
            &centre,
        )
    };
    let (u0, u2, u4) = (usbl("0.0"), usbl("0.2"), usbl("0.4"));
    assert!(
        u2 < u0 && u2 < u4,
        "USBL centre error {u0:.3} / {u2:.3} / {u4:.3} m"
    );
    let grid = |v: &serde_json::Value| num(&v["grid"], "rms_m");
    let dvl = |r| mean("graphs/msis_pier_dr.toml", "dr", r, &[56, 57, 58], &grid);
    let (d0, d2, d4) = (dvl("0.0"), dvl("0.2"), dvl("0.4"));
    assert!(
        d2 < d0 && d2 < d4,
        "DVL grid RMS {d0:.3} / {d2:.3} / {d4:.3} m"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The graph's defaults (pier "a", the paper's, seed 21: the tuning layout, so a regression
/// guard rather than a result): the route reaches the last pair and every pillar is mapped
/// once, the pole included.
#[test]
fn the_default_run_maps_every_pillar_of_the_papers_pier() {
    let out = scratch("default");
    let r = run("graphs/msis_pier_usbl.toml", &out, &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report = json(&out.join("usbl_pier_seed21_r0.2.json"));
    assert_eq!(report["true_pillars"], 9);
    assert_eq!(report["mapped_true"], 9, "{report}");
    assert_eq!(report["false_pillars"], 0, "{report}");
    let _ = std::fs::remove_dir_all(&out);
}

/// Clutter objects under the pier are "nothing" in the truth: they add candidates labelled 0
/// and leave the pillars' as they were; the classifier, trained without them, takes most for
/// pillars (measured on the page), so they are off by default.
#[test]
fn clutter_objects_are_labelled_nothing() {
    let out = scratch("clutter");
    let labels = |n: u32| {
        let set = format!("sim.clutter_objects={n}");
        let r = run(
            "graphs/msis_pier_features.toml",
            &out,
            &["vars.seed=3", &set],
        );
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let text = std::fs::read_to_string(out.join("features_pier_seed3.csv")).unwrap();
        let mut count = [0usize; 3];
        for line in text.lines().skip(1) {
            let label: usize = line.split(',').next().unwrap().parse().unwrap();
            count[label] += 1;
        }
        count
    };
    let (none, eight) = (labels(0), labels(8));
    assert!(eight[0] > none[0] + 100, "{none:?} -> {eight:?}");
    assert!(eight[2].abs_diff(none[2]) <= 10, "{none:?} -> {eight:?}");
    let _ = std::fs::remove_dir_all(&out);
}
