//! The side-scan object cascade (paper 001): loading the real labelled sets (skipped when the
//! data is absent), and `sss.cascade` in a graph with a model trained here on synthetic tiles.

mod common;

use common::{run_graph_text, shared_data, sonarflow_ok};
use sonarflow_operators::cascade::synthetic::tiles;
use sonarflow_operators::cascade::train::{train, TrainParams};
use sonarflow_operators::formats::labelled::{load, Side};

#[test]
fn the_labelled_sets_load_with_their_faults_counted() {
    let (Some(milco), Some(sdvds)) = (
        shared_data("labeled/milco/images_labels/2015"),
        shared_data("labeled/sdvds/ExtendedSDVD/train"),
    ) else {
        return;
    };
    let (tiles, rep) = load(&milco).unwrap();
    // 120 images, each two halves; 413 label lines of which one is not five numbers.
    assert_eq!((rep.images, rep.tiles), (120, 240));
    assert_eq!(rep.malformed_lines, 1, "{:?}", rep.warnings);
    assert!(
        rep.warnings[0].contains("0001_2015.txt:1:"),
        "{}",
        rep.warnings[0]
    );
    assert_eq!(rep.boxes, 412);
    assert!(tiles.iter().all(|t| t.image.w == 512 || t.image.w == 208));
    // Every box lies in its tile, and a port half is mirrored.
    for t in &tiles {
        assert_eq!(t.mirrored, t.side == Side::Port);
        for b in &t.boxes {
            assert!(
                b.x >= -1.0 && b.x + b.w <= t.image.w as f64 + 1.0,
                "{} {b:?}",
                t.name
            );
        }
    }
    let (s, srep) = load(&sdvds).unwrap();
    assert_eq!(srep.images, 220);
    // 135 effigy tiles, a few with two components, one speck of 2 px dropped.
    assert_eq!(srep.specks, 1);
    assert!((135..=145).contains(&srep.boxes), "{}", srep.boxes);
    let left = s.iter().filter(|t| t.name.contains("/left_")).count();
    assert_eq!(s.iter().filter(|t| t.mirrored).count(), left);
    // The 85 object-free tiles, and `left_20240429102455H_sample_3_tile_9`, whose whole mask
    // is the 2 px speck.
    assert_eq!(s.iter().filter(|t| t.boxes.is_empty()).count(), 86);
}

#[test]
fn the_cascade_operator_scans_every_tile_of_a_ping_stream() {
    let p = TrainParams {
        detection: vec![0.99; 3],
        false_positive: vec![0.2; 3],
        features: vec![2, 4, 6],
        augment: 1,
        max_draws: 200_000,
        ..TrainParams::default()
    };
    let (model, _) = train(tiles(20, 1), &p, &|_| ());
    let dir = common::Scratch::new("cascade");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.json");
    std::fs::write(&path, serde_json::to_string(&model).unwrap()).unwrap();
    let geojson = dir.join("detections.geojson");
    let text = format!(
        r#"
        [nodes.sim]
        operator = "source.sim.sidescan"
        duration_s = 60.0
        rate = "max"
        [nodes.cascade]
        operator = "sss.cascade"
        model = "{}"
        tile_pings = 128
        inputs.pings = "sim.pings"
        [nodes.out]
        operator = "sink.geojson"
        path = "{}"
        inputs.landmarks = "cascade.landmarks"
        [nodes.rest]
        operator = "util.null"
        inputs.in = ["sim.nav", "sim.nav_dr", "sim.truth"]
        "#,
        path.display(),
        geojson.display()
    );
    let report = run_graph_text(&text);
    assert!(report.ok(), "{:?}", report.failures);
    let sent = |from: &str| {
        report
            .edges
            .iter()
            .find(|e| e.from == from)
            .unwrap_or_else(|| panic!("no edge from {from}"))
            .sent
    };
    let pings = sent("sim.pings") as usize;
    // A tile of 128 pings, then one every 64 more, then the rest at the end.
    assert!(pings > 128, "{pings}");
    let tiles = 1 + (pings - 128) / 64 + 1;
    assert_eq!(
        sent("cascade.landmarks") as usize,
        tiles,
        "for {pings} pings"
    );
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&geojson).unwrap()).unwrap();
    assert_eq!(g["type"], "FeatureCollection");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_model_file_that_is_not_a_cascade_is_a_clear_error() {
    let dir = common::Scratch::new("cascade_bad");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"format": "sonarflow-cascade-1", "window_w": 24, "window_h": 14, "stages": [{"threshold": 0.0, "stumps": [{"feature": {"kind": "two_region", "x": 20, "y": 0, "bright_w": 4, "dark_w": 4, "h": 2}, "threshold": 0.0, "above": true, "alpha": 1.0}]}]}"#).unwrap();
    let err = sonarflow_operators::cascade::op::read_model(&bad).unwrap_err();
    assert!(
        err.contains("layer 1 has a feature outside the 24 x 14 window"),
        "{err}"
    );
    std::fs::write(&bad, "[]").unwrap();
    let err = sonarflow_operators::cascade::op::read_model(&bad).unwrap_err();
    assert!(err.contains("is not a cascade model"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The shipped model over the Iver2 log (`graphs/sss_cascade_xtf.toml`) marks the Scotsman
/// wreck: the hull and its shadow lie at north 19-43 m, east −18 to 2 m of the graph's local
/// frame (read off the map mosaic of `graphs/sss_xtf.toml`, 0.1 m cells).
#[test]
fn the_shipped_cascade_marks_the_wreck_in_the_iver2_log() {
    if shared_data("xtf/scotsman-iver2.xtf").is_none() {
        return;
    }
    let dir = common::Scratch::new("cascade-xtf");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    sonarflow_ok([
        "run".to_string(),
        "graphs/sss_cascade_xtf.toml".into(),
        "--quiet".into(),
        "--set".into(),
        format!("vars.out={}", dir.display()),
    ]);
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("detections.geojson")).unwrap())
            .unwrap();
    let at: Vec<(f64, f64)> = g["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let p = &f["properties"];
            (
                p["north_m"].as_f64().unwrap(),
                p["east_m"].as_f64().unwrap(),
            )
        })
        .collect();
    let on_wreck = at
        .iter()
        .filter(|(n, e)| (19.0..=43.0).contains(n) && (-18.0..=2.0).contains(e))
        .count();
    println!(
        "{} detections, {on_wreck} on the wreck, {} elsewhere",
        at.len(),
        at.len() - on_wreck
    );
    assert!(on_wreck >= 1, "no detection on the wreck among {at:?}");
    // Each carries the cascade's score.
    assert!(g["features"]
        .as_array()
        .unwrap()
        .iter()
        .all(|f| f["properties"]["score"].as_f64().is_some()));
    assert!(dir.join("mosaic.png").exists());
    std::fs::remove_dir_all(&dir).ok();
}
