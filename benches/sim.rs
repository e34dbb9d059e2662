//! Simulator speed: pings per second of `source.sim.sidescan`'s core (default sonar: 2 × 1000
//! bins, 24 objects), against its reference loop (the simulator before its speed-up, kept in
//! `sim::sidescan::reference`) in the same run, and against the real-time rate (12 pings per
//! second).

use criterion::{Criterion, Throughput};
use sonarflow_operators::sim::sidescan::reference::Reference;
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig};
use std::time::{Duration, Instant};

fn main() {
    let mut c = Criterion::default().configure_from_args().without_plots();
    let mut g = c.benchmark_group("sim_sidescan");
    g.throughput(Throughput::Elements(1));
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(5));
    let mut sim = SideScanSim::new(SimConfig::default()).expect("default scenario");
    let reference = Reference::new(sim.seabed());
    let n = sim.num_pings();
    let mut k = 0u64;
    g.bench_function("ping", |b| {
        b.iter(|| {
            let p = sim.ping(k % n);
            k += 1;
            std::hint::black_box(p.ping.starboard.len())
        })
    });
    g.bench_function("ping (reference loop)", |b| {
        b.iter(|| {
            let p = sim.ping_reference(k % n, &reference);
            k += 1;
            std::hint::black_box(p.ping.starboard.len())
        })
    });
    g.finish();
    c.final_summary();

    // Both over the same pings, 20 blocks of 30 spread over the survey, alternating so a
    // change of the machine's load falls on both.
    let (mut fast, mut slow) = (0.0, 0.0);
    let blocks = 20u64;
    for block in 0..blocks {
        let first = block * (n / blocks);
        let pings = first..(first + 30).min(n);
        let t0 = Instant::now();
        for k in pings.clone() {
            std::hint::black_box(sim.ping(k));
        }
        fast += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        for k in pings {
            std::hint::black_box(sim.ping_reference(k, &reference));
        }
        slow += t0.elapsed().as_secs_f64();
    }
    let count = (blocks * 30) as f64;
    println!(
        "ratio: reference loop {:.2} ms / fast loop {:.2} ms per ping = {:.1}x faster",
        slow / count * 1e3,
        fast / count * 1e3,
        slow / fast
    );
    println!(
        "ratio: simulator {:.0} pings/s / real time 12 pings/s = {:.1}x real time (reference loop: {:.1}x)",
        count / fast,
        count / fast / 12.0,
        count / slow / 12.0
    );
}
