//! FastSLAM speed (*Sonar-based FastSLAM in an Underwater Environment Using Walls as Features*):
//! one filter update (prediction and the observation of one wall group) with 2000 and 10000
//! particles, and one full revolution of the sonar (8 s of sensor time) against real time, reported
//! as a real-time factor. The baseline run in the same benchmark is the same filter finding each
//! point's nearest landmark by scanning the whole map instead of the grid index.
//!
//! The filter is warmed up on the simulated harbour (seed 1, walls labelled by the
//! simulator's truth) for 400 s (on the way back, the map holding most of the basin), so its maps hold what they hold in the middle of a run.

use criterion::{BatchSize, Criterion};
use sonarflow_operators::msg::WallObservation;
use sonarflow_operators::sim::msis::MsisSim;
use sonarflow_operators::slam::fastslam::{FastSlam, FastSlamConfig};
use sonarflow_operators::slam::fastslam_op::points_of;
#[path = "../tests/common/msis_chain.rs"]
#[allow(dead_code)] // the bench uses part of the test harness
mod msis_chain;
use msis_chain::{chain, Labeller};
use std::time::{Duration, Instant};

const WARM_S: f64 = 400.0;
const REVOLUTION_S: f64 = 8.0;

fn secs(g: &WallObservation) -> f64 {
    g.time.0 as f64 * 1e-9
}

fn update(f: &mut FastSlam, g: &WallObservation, last: f64) {
    f.predict(secs(g) - last);
    f.observe(&points_of(g));
}

/// The filter after `WARM_S` seconds, and the groups of the next revolution.
fn warm(groups: &[WallObservation], config: FastSlamConfig) -> (FastSlam, Vec<WallObservation>) {
    let mut f = FastSlam::new(config, [10.0, 10.0, 0.0]);
    let mut last = secs(&groups[0]);
    for g in groups.iter().take_while(|g| secs(g) < WARM_S) {
        update(&mut f, g, last);
        last = secs(g);
    }
    let next = groups
        .iter()
        .filter(|g| (WARM_S..WARM_S + REVOLUTION_S).contains(&secs(g)))
        .cloned()
        .collect();
    (f, next)
}

fn revolution(f: &mut FastSlam, groups: &[WallObservation]) {
    let mut last = WARM_S;
    for g in groups {
        update(f, g, last);
        last = secs(g);
    }
}

fn main() {
    let sim = MsisSim::named("harbour", 1).expect("the default scenario");
    let run = chain(&sim, Labeller::Truth);
    let config = |particles, linear_search| FastSlamConfig {
        particles,
        linear_search,
        ..FastSlamConfig::default()
    };
    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("fastslam");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(8));
    let mut typical = None;
    for particles in [2000, 10000] {
        let (f, next) = warm(&run.groups, config(particles, false));
        // The group nearest the median size of the revolution.
        let mut sizes: Vec<&WallObservation> = next.iter().collect();
        sizes.sort_by_key(|o| o.points.len());
        let group = sizes[sizes.len() / 2].clone();
        typical.get_or_insert(group.points.len());
        g.bench_function(format!("update/{particles}"), |b| {
            b.iter_batched(
                || f.clone_filter(),
                |mut f| update(&mut f, &group, WARM_S),
                BatchSize::LargeInput,
            )
        });
    }
    for (name, linear) in [
        ("revolution/2000", false),
        ("revolution/2000/linear_search", true),
    ] {
        let (f, next) = warm(&run.groups, config(2000, linear));
        g.bench_function(name, |b| {
            b.iter_batched(
                || f.clone_filter(),
                |mut f| revolution(&mut f, &next),
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
    c.final_summary();

    // The ratios, timed in this run: the median of 15 revolutions each.
    let time = |linear: bool| {
        let (f, next) = warm(&run.groups, config(2000, linear));
        let mut t: Vec<f64> = (0..15)
            .map(|_| {
                let mut f = f.clone_filter();
                let t0 = Instant::now();
                revolution(&mut f, &next);
                t0.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_by(f64::total_cmp);
        (
            t[t.len() / 2],
            next.len(),
            next.iter().map(|g| g.points.len()).sum::<usize>(),
        )
    };
    let (ours, groups, points) = time(false);
    let (scan, _, _) = time(true);
    println!(
        "ratio: one revolution ({groups} groups, {points} points, 2000 particles) in {:.1} ms = {:.0}x real time ({REVOLUTION_S} s per revolution); typical group {} points",
        ours * 1e3,
        REVOLUTION_S / ours,
        typical.unwrap_or(0)
    );
    println!(
        "ratio: full-map scan {:.1} ms / grid index {:.1} ms = {:.2}x",
        scan * 1e3,
        ours * 1e3,
        scan / ours
    );
}
