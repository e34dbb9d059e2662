//! Simulator speed: pings per second of `source.sim.sidescan`'s core (default sonar: 2 × 1000
//! bins, 24 objects), against the real-time rate it must beat (12 pings per second), reported as
//! a real-time factor.

use criterion::{Criterion, Throughput};
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig};
use std::time::{Duration, Instant};

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("sim_sidescan");
    g.throughput(Throughput::Elements(1));
    g.sample_size(30);
    g.measurement_time(Duration::from_secs(6));
    let mut sim = SideScanSim::new(SimConfig::default()).expect("default scenario");
    let n = sim.num_pings();
    let mut k = 0u64;
    g.bench_function("ping", |b| {
        b.iter(|| {
            let p = sim.ping(k % n);
            k += 1;
            std::hint::black_box(p.ping.starboard.len())
        })
    });
    g.finish();
    c.final_summary();

    // Real-time factor, timed over one whole default survey in this run.
    let mut sim = SideScanSim::new(SimConfig::default()).expect("default scenario");
    let t0 = Instant::now();
    for k in 0..n {
        std::hint::black_box(sim.ping(k));
    }
    let wall = t0.elapsed().as_secs_f64();
    let rate = n as f64 / wall;
    println!(
        "ratio: simulator {rate:.0} pings/s / real time 12 pings/s = {:.1}x real time ({n} pings in {wall:.2} s)",
        rate / 12.0
    );
}
