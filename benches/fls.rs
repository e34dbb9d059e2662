//! FLS + profiling sonar speed (*Sensor fusion of two sonar devices for underwater 3D mapping
//! with an AUV*): one FLS frame through `fls.areas` and `fls.edges` (96 beams × 512 rows), one
//! PS sweep through `ps.profile`, and one submap through `ps.lines` and `fuse.fls_ps`, each
//! against the sonars' real rate (10 Hz, both sonars; a submap is 2 m of track, 13 s at
//! 0.15 m/s) and reported as a real-time factor. The baseline run in the same benchmark is one
//! pass over the frame's samples (their sum): the least any stage that reads a frame costs.
//!
//! The data are the simulator's experiment 2 (seed 1): a frame with the basket's highlight in
//! the front area, a PS sweep over it, and the submap that holds the basket.

use criterion::Criterion;
use sonarflow_operators::fls::fuse_op::{Config as FuseConfig, Fuse};
use sonarflow_operators::fls::slice_lines::Lines;
use sonarflow_operators::fls::stages::{Areas, Edges, Profile};
use sonarflow_operators::msg::{FlsImage, ProfileBeam, Submap, SubmapLines};
use sonarflow_operators::sim::fls_ps::FlsPsSim;
use sonarflow_operators::sources::sim_fls_ps::SimFlsPs;
use sonarflow_runtime::{BuildContext, Map};
use std::hint::black_box;
use std::time::Duration;

#[path = "common/timing.rs"]
mod timing;
use timing::median_time;

fn map<M: Map>() -> M {
    let c: M::Config = serde_json::from_str("{}").expect("defaults");
    M::new(c, &BuildContext::new("bench", ".")).expect("valid defaults")
}

fn frame_points(areas: &mut Areas, edges: &mut Edges, img: &FlsImage) -> usize {
    let a = areas.map(img).unwrap().unwrap();
    edges.map(&a).unwrap().map_or(0, |c| c.points.len())
}

fn sweep_points(profile: &mut Profile, sweep: &[ProfileBeam]) -> usize {
    sweep
        .iter()
        .filter_map(|b| profile.map(b).unwrap())
        .map(|c| c.points.len())
        .sum()
}

/// The submap [10, 12) m of the run, built by the stages from every ping that sees it.
fn basket_submap(src: &SimFlsPs, sim: &FlsPsSim) -> Submap {
    let (mut areas, mut edges, mut profile) = (map::<Areas>(), map::<Edges>(), map::<Profile>());
    let (mut fls, mut ps) = (Vec::new(), Vec::new());
    let inside = |p: &[f64; 3]| (10.0..12.0).contains(&p[0]);
    let first = ((10.0 - 7.0 - sim.x_start_m) / sim.speed_m_s * sim.rate_hz).max(0.0) as usize;
    let last = ((12.0 - sim.x_start_m) / sim.speed_m_s * sim.rate_hz) as usize;
    for k in first..last.min(sim.pings()) {
        let a = areas.map(&src.fls_ping(k)).unwrap().unwrap();
        let c = edges.map(&a).unwrap().unwrap();
        fls.extend(c.points.iter().map(|p| p.p).filter(inside));
        if let Some(c) = profile.map(&src.ps_ping(k)).unwrap() {
            ps.extend(c.points.iter().map(|p| p.p).filter(inside));
        }
    }
    let y = fls
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[1]), b.max(p[1]))
        });
    Submap {
        time: sonarflow_runtime::Timestamp(0),
        index: 10,
        x0_m: 10.0,
        x1_m: 12.0,
        own_x0_m: 10.5,
        own_x1_m: 11.5,
        slices: sonarflow_operators::fls::fuse::slices(y.0, y.1, 0.08)
            .into_iter()
            .map(|(a, b)| [a, b])
            .collect(),
        fls,
        ps,
        predicted_slope_deg: None,
    }
}

fn main() {
    let sim = FlsPsSim::tank(2, 1).expect("experiment 2");
    let src = SimFlsPs::on(sim.clone());
    // The basket (face at 10.825 m) 3.9 m ahead: its top is in the front area.
    let k = ((10.825 - 3.9 - sim.x_start_m) / sim.speed_m_s * sim.rate_hz) as usize;
    let img = src.fls_ping(k);
    let steps = (sim.setup.ps_sector_deg / sim.ps.step_deg).round() as usize;
    let sweep: Vec<ProfileBeam> = (k..k + steps).map(|j| src.ps_ping(j)).collect();
    let submap = basket_submap(&src, &sim);
    let mut lines = map::<Lines>();
    let fuse_config: FuseConfig = serde_json::from_str("{}").expect("defaults");
    let (mut areas, mut edges, mut profile) = (map::<Areas>(), map::<Edges>(), map::<Profile>());

    let mut c = Criterion::default().without_plots().configure_from_args();
    let mut g = c.benchmark_group("fls");
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(4));
    g.bench_function("baseline/sum_of_frame", |b| {
        b.iter(|| black_box(img.intensity.iter().map(|&v| v as f64).sum::<f64>()))
    });
    g.bench_function("fls_frame/areas+edges", |b| {
        b.iter(|| frame_points(&mut areas, &mut edges, black_box(&img)))
    });
    g.bench_function("ps_sweep/profile", |b| {
        b.iter(|| sweep_points(&mut profile, black_box(&sweep)))
    });
    g.bench_function("submap/lines+fuse", |b| {
        b.iter(|| {
            let sl: SubmapLines = lines.map(black_box(&submap)).unwrap().unwrap();
            Fuse::new(serde_json::from_str("{}").expect("defaults")).fuse(&sl)
        })
    });
    g.finish();
    c.final_summary();

    let base = median_time(
        || {
            black_box(img.intensity.iter().map(|&v| v as f64).sum::<f64>());
        },
        201,
    );
    let frame = median_time(
        || {
            black_box(frame_points(&mut areas, &mut edges, &img));
        },
        101,
    );
    let ps = median_time(
        || {
            black_box(sweep_points(&mut profile, &sweep));
        },
        101,
    );
    let sub = median_time(
        || {
            let sl = lines.map(&submap).unwrap().unwrap();
            black_box(Fuse::new(fuse_config.clone()).fuse(&sl));
        },
        11,
    );
    let track_s = 2.0 / sim.speed_m_s;
    println!(
        "ratio: one FLS frame ({} beams × {} rows) in {:.3} ms = {:.1}x the sum-of-samples baseline ({:.3} ms); {:.0}x real time (100 ms a frame at 10 Hz)",
        img.n_beams(),
        img.n_ranges,
        frame * 1e3,
        frame / base,
        base * 1e3,
        0.1 / frame
    );
    println!(
        "ratio: one PS sweep ({} beams) in {:.3} ms = {:.0}x real time ({:.1} s a sweep at 10 Hz)",
        sweep.len(),
        ps * 1e3,
        sweep.len() as f64 * 0.1 / ps,
        sweep.len() as f64 * 0.1
    );
    println!(
        "ratio: one submap ({} FLS and {} PS points, {} slices) through ps.lines and fuse.fls_ps in {:.1} ms = {:.0}x real time ({track_s:.1} s of track)",
        submap.fls.len(),
        submap.ps.len(),
        submap.slices.len(),
        sub * 1e3,
        track_s / sub
    );
}
