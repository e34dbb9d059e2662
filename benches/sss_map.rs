//! The paper's Table II and III side by side: map generation of 100, 500 and 1000 simulated
//! swaths at δ_m = 0.1 m with the paper's sonar (single thread), ours against the original
//! probabilistic method (every cell against every swath) and the kNN method, in one run; and
//! how often eq. (3), (5) and (8) are evaluated for 100 swaths. Ours runs as the `sss.map`
//! operator does, in working arrays kept from one map to the next.
//!
//! The original method is measured on 100 swaths only: its cost is cells × swaths, and the
//! paper's own figure for 1000 swaths (91 s) would dominate the run.

use criterion::Criterion;
use sonarflow_operators::msg::SidescanPing;
use sonarflow_operators::sim::path::PathConfig;
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig};
use sonarflow_operators::sss::blind_zone::{remove_blind_zone, Config as BlindZone};
use sonarflow_operators::sss::map::Config as MapConfig;
use sonarflow_operators::sss::mapper::{map_batch_in, map_batch_with, Method, Workspace};
use sonarflow_operators::sss::normalize::normalize_side;
use std::time::{Duration, Instant};

fn swaths(n: usize) -> Vec<SidescanPing> {
    let cfg = SimConfig {
        path: PathConfig::Waypoints {
            points: vec![[0.0, 0.0], [200.0, 0.0]],
        },
        ..SimConfig::default()
    };
    let mut sim = SideScanSim::new(cfg).expect("scenario");
    let bz = BlindZone::default();
    (0..n as u64)
        .map(|k| {
            let mut p = sim.ping(k).ping;
            remove_blind_zone(&bz, &mut p);
            normalize_side(&mut p.port, 6e-6);
            normalize_side(&mut p.starboard, 6e-6);
            p
        })
        .collect()
}

/// One map, in `ws` (the `sss.map` operator keeps its working arrays from batch to batch).
fn time_once(pings: &[&SidescanPing], method: Method, ws: &mut Workspace) -> Duration {
    let params = MapConfig::default().params();
    let t0 = Instant::now();
    std::hint::black_box(map_batch_in(pings, &params, 0, method, ws));
    t0.elapsed()
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let all = swaths(1000);
    let params = MapConfig::default().params();
    let mut g = c.benchmark_group("sss_map");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(5));
    for n in [100usize, 500, 1000] {
        let refs: Vec<&SidescanPing> = all[..n].iter().collect();
        let mut ws = Workspace::default();
        g.bench_function(format!("ours_{n}"), |b| {
            b.iter(|| map_batch_in(&refs, &params, 0, Method::Proposed, &mut ws))
        });
        g.bench_function(format!("knn_{n}"), |b| {
            b.iter(|| map_batch_with(&refs, &params, 0, Method::Knn))
        });
    }
    g.finish();
    c.final_summary();

    // One timed run each for the table (the criterion figures above are the careful ones).
    let refs100: Vec<&SidescanPing> = all[..100].iter().collect();
    let mut ws = Workspace::default();
    let t_orig = time_once(&refs100, Method::Original, &mut ws);
    let mut rows = Vec::new();
    for n in [100usize, 500, 1000] {
        let refs: Vec<&SidescanPing> = all[..n].iter().collect();
        let mut best = |m| {
            (0..3)
                .map(|_| time_once(&refs, m, &mut ws))
                .min()
                .unwrap_or_default()
        };
        rows.push((n, best(Method::Proposed), best(Method::Knn)));
    }
    println!("\nTable II analogue (ms)        n=100     n=500    n=1000");
    println!(
        "kNN [20]                  {:>9.1} {:>9.1} {:>9.1}",
        rows[0].2.as_secs_f64() * 1e3,
        rows[1].2.as_secs_f64() * 1e3,
        rows[2].2.as_secs_f64() * 1e3
    );
    println!(
        "original probabilistic    {:>9.1}         -         -",
        t_orig.as_secs_f64() * 1e3
    );
    println!(
        "ours                      {:>9.1} {:>9.1} {:>9.1}",
        rows[0].1.as_secs_f64() * 1e3,
        rows[1].1.as_secs_f64() * 1e3,
        rows[2].1.as_secs_f64() * 1e3
    );
    println!("paper, ours (i5)               67.1     322.0     908.0");
    let paper = [67.1, 322.0, 908.0];
    for ((n, ours, _), p) in rows.iter().zip(paper) {
        println!(
            "ratio: paper / ours at n={n}: {:.1}x faster (target >= 10)",
            p / (ours.as_secs_f64() * 1e3)
        );
    }
    println!(
        "ratio: ours 1000 / ours 100 = {:.2} (target <= 11)",
        rows[2].1.as_secs_f64() / rows[0].1.as_secs_f64()
    );
    println!(
        "ratio: original / ours at n=100 = {:.0}x (target >= 100)",
        t_orig.as_secs_f64() / rows[0].1.as_secs_f64()
    );

    let (_, ours) = map_batch_with(&refs100, &params, 0, Method::Proposed).expect("map");
    let (_, orig) = map_batch_with(&refs100, &params, 0, Method::Original).expect("map");
    println!("\nTable III analogue (100 swaths)     (3)        (5)        (8)");
    println!(
        "original probabilistic     {:>10} {:>10} {:>10}",
        orig.eq3, orig.eq5, orig.eq8
    );
    println!(
        "ours                       {:>10} {:>10} {:>10}",
        ours.eq3, ours.eq5, ours.eq8
    );
}
