//! The luminance normalisation (`sss.normalize`) per ping: the robust fit (the default: the
//! spline refitted without shadows and strong echoes, up to three times) against the paper's
//! single fit on the same pings, and against the simulator's ping period. Pings of the default
//! survey at 6 m altitude, where shadows are longest and the robust fit refits most.

use criterion::Criterion;
use sonarflow_operators::msg::SidescanPing;
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig, VehicleConfig};
use sonarflow_operators::sss::blind_zone::remove_blind_zone;
use sonarflow_operators::sss::normalize::{normalize_side, RobustFit};
use std::time::Duration;

#[path = "common/timing.rs"]
mod timing;

/// The simulator's ping period, seconds.
static PING_PERIOD_S: f64 = 1.0 / 12.0;

/// 200 pings spread over the survey, blind zone removed.
fn pings() -> Vec<SidescanPing> {
    let cfg = SimConfig {
        seed: 1,
        vehicle: VehicleConfig {
            altitude_m: 6.0,
            ..VehicleConfig::default()
        },
        ..SimConfig::default()
    };
    let mut sim = SideScanSim::new(cfg).expect("scenario");
    let n = sim.num_pings();
    (0..200u64)
        .map(|k| {
            let mut p = sim.ping(k * n / 200).ping;
            remove_blind_zone(&mut p);
            p
        })
        .collect()
}

fn normalise_all(pings: &[SidescanPing], c: &RobustFit) -> f32 {
    let mut acc = 0.0;
    for p in pings {
        let (mut port, mut stbd) = (p.port.clone(), p.starboard.clone());
        normalize_side(&mut port, 6e-6, c);
        normalize_side(&mut stbd, 6e-6, c);
        acc += port[port.len() / 2] + stbd[stbd.len() / 2];
    }
    acc
}

fn main() {
    let pings = pings();
    let robust = RobustFit::default();
    let paper = RobustFit::off();
    let mut c = Criterion::default().without_plots().configure_from_args();
    let mut g = c.benchmark_group("sss_normalize");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(3));
    g.bench_function("robust_200_pings", |b| {
        b.iter(|| normalise_all(&pings, &robust))
    });
    g.bench_function("paper_200_pings", |b| {
        b.iter(|| normalise_all(&pings, &paper))
    });
    g.finish();

    let t_robust = timing::median_time(
        || {
            normalise_all(&pings, &robust);
        },
        11,
    ) / pings.len() as f64;
    let t_paper = timing::median_time(
        || {
            normalise_all(&pings, &paper);
        },
        11,
    ) / pings.len() as f64;
    println!(
        "normalisation per ping of 2 × 1000 bins: robust {:.3} ms, the paper's single fit {:.3} ms",
        t_robust * 1e3,
        t_paper * 1e3
    );
    println!("ratio: robust / single fit = {:.2}", t_robust / t_paper);
    println!(
        "ratio: robust / ping period = {:.4}",
        t_robust / PING_PERIOD_S
    );
}
