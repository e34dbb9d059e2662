//! FastSLAM on the scanning-sonar simulator (*Sonar-based FastSLAM in an Underwater Environment
//! Using Walls as Features*): the default harbour localises well below the paper's 7 m, a single
//! straight wall drifts along itself as the paper describes, and a seed gives the same trajectory
//! every time.

mod common;

use common::msis_chain::{chain, slam, Labeller};
use sonarflow_operators::classify::svm::Model;
use sonarflow_operators::sim::msis::MsisSim;
use sonarflow_operators::slam::fastslam::FastSlamConfig;

fn model() -> Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/graphs/models/msis_walls.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("the shipped model")).unwrap()
}

#[test]
fn the_harbour_is_localised_well_below_the_papers_seven_metres() {
    let m = model();
    for seed in [1, 2] {
        let sim = MsisSim::named("harbour", seed).unwrap();
        let run = chain(&sim, Labeller::Svm(&m));
        let config = FastSlamConfig {
            seed,
            ..FastSlamConfig::default()
        };
        let (r, f) = slam(&run, config);
        let e = r.errors();
        let mean = r.mean_error_m();
        let worst = e.iter().copied().fold(0.0, f64::max);
        println!(
            "seed {seed}: {} updates, mean error {mean:.2} m, largest {worst:.2} m, {} landmarks",
            e.len(),
            f.best().map.len()
        );
        assert!(e.len() > 200, "{} updates", e.len());
        assert!(mean < 3.0, "seed {seed}: mean error {mean:.2} m");
        assert!(worst < 6.0, "seed {seed}: largest error {worst:.2} m");
    }
}

#[test]
fn one_straight_wall_fixes_the_distance_to_it_but_not_the_position_along_it() {
    let sim = MsisSim::named("one_wall", 1).unwrap();
    let run = chain(&sim, Labeller::Truth);
    let (r, _) = slam(&run, FastSlamConfig::default());
    // The wall runs north at east = 20; the vehicle drives north 15 m from it.
    let along: Vec<f64> = r
        .estimates
        .iter()
        .map(|e| (e.1[0] - e.2[0]).abs())
        .collect();
    let across: Vec<f64> = r
        .estimates
        .iter()
        .map(|e| (e.1[1] - e.2[1]).abs())
        .collect();
    let third = along.len() / 3;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (a0, a2) = (mean(&along[..third]), mean(&along[2 * third..]));
    let worst_across = across.iter().copied().fold(0.0, f64::max);
    println!(
        "along the wall: {a0:.1} m in the first third, {a2:.1} m in the last; across: at most {worst_across:.2} m"
    );
    assert!(a2 > 3.0 * a0 && a2 > 20.0, "along {a0:.1} → {a2:.1} m");
    assert!(worst_across < 2.0, "across up to {worst_across:.2} m");
    // The along-wall error grows steadily: each third exceeds the one before.
    assert!(mean(&along[third..2 * third]) > a0);
}

#[test]
fn a_seed_gives_the_same_trajectory_every_time() {
    let sim = MsisSim::named("harbour", 3).unwrap();
    let run = chain(&sim, Labeller::Truth);
    let config = |seed| FastSlamConfig {
        particles: 300,
        seed,
        ..FastSlamConfig::default()
    };
    let a = slam(&run, config(5)).0;
    let b = slam(&chain(&sim, Labeller::Truth), config(5)).0;
    assert_eq!(a, b);
    assert_ne!(a, slam(&run, config(6)).0);
}
