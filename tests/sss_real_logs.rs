//! The side-scan pipeline on the real logs (skipped when the data is absent).
//!
//! The Iver2 log's navigation comes in steps: positions in 0.22 m steps of latitude, half the
//! pings repeating the previous fix, heading jumps of up to 1.9° between pings. At 30 m range a
//! 1° jump moves the swath's far end by 0.5 m, more than the 1° beam covers, so raw swaths leave
//! thin unobserved lines across the map; `sss.nav_smooth` (its graph runs it) straightens them.

mod common;

use common::shared_data;
use sonarflow_operators::msg::{SidescanGeometry, SidescanPing, SonarMap};
use sonarflow_operators::sources::{common::Origin, xtf::convert};
use sonarflow_operators::sss::blind_zone::remove_blind_zone;
use sonarflow_operators::sss::map::Config as MapConfig;
use sonarflow_operators::sss::mapper::map_batch;
use sonarflow_operators::sss::nav_smooth::smoothed;
use sonarflow_operators::sss::normalize::{normalize_side, RobustFit};
use std::sync::Arc;

/// The Iver2 geometry of `graphs/sss_xtf.toml`.
fn iver2() -> Arc<SidescanGeometry> {
    Arc::new(SidescanGeometry {
        mounting_angle_deg: 20.0,
        vertical_opening_deg: 50.0,
        ..SidescanGeometry::default()
    })
}

/// Unobserved cells with observed cells on both sides, along the row or along the column: the
/// thin lines that gaps between swaths leave.
fn thin_gaps(map: &SonarMap) -> usize {
    let seen = |r: usize, c: usize| map.weight[map.index(r, c)] > 0.0;
    let mut gaps = 0;
    for r in 1..map.rows - 1 {
        for c in 1..map.cols - 1 {
            let lone = !seen(r, c)
                && ((seen(r - 1, c) && seen(r + 1, c)) || (seen(r, c - 1) && seen(r, c + 1)));
            gaps += lone as usize;
        }
    }
    gaps
}

/// Blind zone, normalisation and one map of all the pings, as the graph does them.
fn map_of(mut pings: Vec<SidescanPing>) -> SonarMap {
    for p in &mut pings {
        remove_blind_zone(p);
        normalize_side(&mut p.port, 6e-6, &RobustFit::default());
        normalize_side(&mut p.starboard, 6e-6, &RobustFit::default());
    }
    let params = MapConfig::default();
    let refs: Vec<&SidescanPing> = pings.iter().collect();
    map_batch(&refs, &params, 0).expect("a map").0
}

#[test]
fn smoothing_the_iver2_navigation_closes_the_gaps_between_swaths() {
    let Some(path) = shared_data("xtf/scotsman-iver2.xtf") else {
        return;
    };
    let data = std::fs::read(path).unwrap();
    let raw = convert("iver2", &data, Origin::default(), iver2())
        .unwrap()
        .pings;
    let refs: Vec<&SidescanPing> = raw.iter().collect();
    let mut smooth = raw.clone();
    for (i, p) in smooth.iter_mut().enumerate() {
        p.nav = smoothed(&refs, i, 2.0);
    }
    let (before, after) = (map_of(raw), map_of(smooth));
    let observed = |m: &SonarMap| m.weight.iter().filter(|&&w| w > 0.0).count();
    let (gaps_before, gaps_after) = (thin_gaps(&before), thin_gaps(&after));
    println!(
        "thin gaps: {gaps_before} raw, {gaps_after} smoothed; observed cells {} raw, {} smoothed",
        observed(&before),
        observed(&after)
    );
    assert!(gaps_before > 1000, "{gaps_before} gaps in the raw map");
    assert!(
        gaps_after * 10 < gaps_before,
        "{gaps_after} gaps smoothed, {gaps_before} raw"
    );
    // The same seabed, not a smaller one.
    assert!(observed(&after) as f64 > 0.95 * observed(&before) as f64);
}

/// Runs a real-log graph through the command line with its outputs in a fresh folder; returns
/// the run's metrics and the folder.
fn run_graph(graph: &str, tag: &str) -> (serde_json::Value, common::Scratch) {
    let dir = common::Scratch::new(tag);
    let metrics = dir.join("metrics.json");
    common::sonarflow_ok([
        "run".to_string(),
        graph.into(),
        "--quiet".into(),
        "--set".into(),
        format!("vars.out={}", dir.display()),
        "--metrics-json".into(),
        metrics.display().to_string(),
    ]);
    let m = serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    (m, dir)
}

/// A node's (messages in, messages out, discarded) from the metrics.
fn counts(m: &serde_json::Value, node: &str) -> (u64, u64, u64) {
    let get = |field| common::node_metric(m, node, field);
    (get("messages_in"), get("messages_out"), get("discarded"))
}

/// The graphs run to the end, map every ping that has navigation and write the mosaic.
#[test]
fn the_real_log_graphs_map_every_ping() {
    for (graph, data, pings, without_nav) in [
        ("graphs/sss_xtf.toml", "xtf/scotsman-iver2.xtf", 461, 1),
        (
            "graphs/sss_humminbird.toml",
            "humminbird/R01224.DAT",
            3453,
            0,
        ),
    ] {
        if shared_data(data).is_none() {
            continue;
        }
        let tag = graph
            .trim_start_matches("graphs/")
            .trim_end_matches(".toml");
        let (m, dir) = run_graph(graph, tag);
        assert_eq!(counts(&m, "smooth").0, pings, "{graph}: pings smoothed");
        let (mapped, maps, discarded) = counts(&m, "map");
        assert_eq!(mapped, pings, "{graph}: pings into the mapper");
        assert_eq!(discarded, without_nav, "{graph}: pings without navigation");
        assert!(maps >= pings / 100, "{graph}: {maps} maps");
        let mosaic = image::open(dir.join("mosaic.png")).unwrap().to_rgb8();
        assert!(mosaic.width() > 300 && mosaic.height() > 300, "{graph}");
        assert_eq!(
            counts(&m, "landmarks").0,
            maps,
            "{graph}: every map searched"
        );
    }
}
