//! What the Foxglove view costs per side-scan ping, against the pipeline's own per-ping time,
//! in the same run.
//!
//! - pipeline: blind zone, normalisation, the probabilistic map of each 50-ping batch
//!   (`sss.map`'s default) and the landmark detector on it, per ping;
//! - view: what `sink.foxglove` / `sink.mcap_view` do for the same pings: the waterfall row and
//!   image (`RawImage`), the navigation (`LocationFix`, `PoseInFrame`, `FrameTransform`), each
//!   map as a `Grid` and each landmark list as a scene and GeoJSON, all encoded (protobuf) and
//!   logged to a sink (an MCAP writer in memory: the SDK encodes once whatever the sinks).
//!   Worst case: an image every ping (`image_period_s = 0`); and the default (0.1 s).
//!
//! The WebSocket framing and socket writes happen on the SDK's own tasks and are not counted.

use criterion::Criterion;
use sonarflow_operators::msg::{LandmarkList, NavState, SidescanPing, SonarMap};
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig};
use sonarflow_operators::sinks::foxglove::{Publisher, ViewConfig};
use sonarflow_operators::sss::blind_zone::remove_blind_zone;
use sonarflow_operators::sss::detector::{detect, DetectorParams};
use sonarflow_operators::sss::map::Config as MapConfig;
use sonarflow_operators::sss::mapper::{map_batch_in, Method, Workspace};
use sonarflow_operators::sss::normalize::{normalize_side, RobustFit};
use sonarflow_runtime::{InputEdge, MsgType, Packet};
use std::io::Cursor;
use std::time::Duration;

#[path = "common/timing.rs"]
mod timing;

/// Pings in the survey, and in a map batch (`sss.map`'s default).
static PINGS: usize = 200;
static BATCH: usize = 50;

struct Survey {
    raw: Vec<SidescanPing>,
    nav: Vec<NavState>,
}

fn survey() -> Survey {
    let mut sim = SideScanSim::new(SimConfig::default()).expect("scenario");
    let (mut raw, mut nav) = (Vec::new(), Vec::new());
    for k in 0..PINGS as u64 {
        let p = sim.ping(k);
        raw.push(p.ping);
        nav.push(p.truth);
    }
    Survey { raw, nav }
}

/// The pipeline over the survey: its pings normalised, maps and landmark lists.
fn pipeline(
    s: &Survey,
    ws: &mut Workspace,
) -> (Vec<SidescanPing>, Vec<SonarMap>, Vec<LandmarkList>) {
    let params = MapConfig::default();
    let detector = DetectorParams::default();
    let pings: Vec<SidescanPing> = (s.raw.iter())
        .map(|p| {
            let mut p = p.clone();
            remove_blind_zone(&mut p);
            normalize_side(&mut p.port, 6e-6, &RobustFit::default());
            normalize_side(&mut p.starboard, 6e-6, &RobustFit::default());
            p
        })
        .collect();
    let (mut maps, mut lists, mut next_id) = (Vec::new(), Vec::new(), 0);
    for (b, chunk) in pings.chunks(BATCH).enumerate() {
        let refs: Vec<&SidescanPing> = chunk.iter().collect();
        if let Some((map, _)) = map_batch_in(&refs, &params, b as u64, Method::Proposed, ws) {
            let (landmarks, stages) = detect(&map, &detector, &mut next_id);
            lists.push(LandmarkList {
                time: map.time,
                landmarks,
                stages: Some(stages),
            });
            maps.push(map);
        }
    }
    (pings, maps, lists)
}

fn edge(from: &str, ty: MsgType) -> InputEdge {
    InputEdge {
        port: 0,
        from: from.into(),
        ty: Some(ty),
    }
}

/// The survey's outputs as the graph hands them to the view: packets (shared values).
struct Outputs {
    pings: Vec<Packet>,
    nav: Vec<Packet>,
    maps: Vec<Packet>,
    lists: Vec<Packet>,
}

/// The view of one survey's outputs, into an MCAP writer in memory.
fn view(o: &Outputs, image_period_s: f64) -> usize {
    let ctx = foxglove::Context::new();
    let writer = ctx
        .mcap_writer_with_options(foxglove::McapWriteOptions::new().compression(None))
        .create(Cursor::new(Vec::new()))
        .expect("writer");
    let edges = [
        edge("normalize.pings", MsgType::of::<SidescanPing>()),
        edge("sim.nav", MsgType::of::<NavState>()),
        edge("map.maps", MsgType::of::<SonarMap>()),
        edge("landmarks.landmarks", MsgType::of::<LandmarkList>()),
    ];
    let config = ViewConfig {
        image_period_s,
        ..ViewConfig::default()
    };
    let mut p = Publisher::new(&ctx, &edges, config, false).expect("publisher");
    for (k, (ping, n)) in o.pings.iter().zip(&o.nav).enumerate() {
        p.publish(0, ping).expect("ping");
        p.publish(1, n).expect("nav");
        if (k + 1) % BATCH == 0 {
            let b = k / BATCH;
            if let (Some(m), Some(l)) = (o.maps.get(b), o.lists.get(b)) {
                p.publish(2, m).expect("map");
                p.publish(3, l).expect("landmarks");
            }
        }
    }
    writer.close().expect("close").into_inner().len()
}

fn main() {
    let s = survey();
    let mut ws = Workspace::default();
    let (pings, maps, lists) = pipeline(&s, &mut ws);
    println!(
        "{} pings of {} + {} bins, {} maps, {} landmarks",
        pings.len(),
        pings[0].port.len(),
        pings[0].starboard.len(),
        maps.len(),
        lists.iter().map(|l| l.landmarks.len()).sum::<usize>()
    );
    let o = Outputs {
        pings: pings
            .iter()
            .map(|p| Packet::new(p.time, p.clone()))
            .collect(),
        nav: s
            .nav
            .iter()
            .map(|n| Packet::new(n.time, n.clone()))
            .collect(),
        maps: maps
            .iter()
            .map(|m| Packet::new(m.time, m.clone()))
            .collect(),
        lists: lists
            .iter()
            .map(|l| Packet::new(l.time, l.clone()))
            .collect(),
    };
    let mut c = Criterion::default().without_plots().configure_from_args();
    let mut g = c.benchmark_group("foxglove");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("pipeline_200_pings", |b| b.iter(|| pipeline(&s, &mut ws)));
    g.bench_function("view_200_pings_image_every_ping", |b| {
        b.iter(|| view(&o, 0.0))
    });
    g.bench_function("view_200_pings_default", |b| b.iter(|| view(&o, 0.1)));
    g.finish();

    let base = timing::median_time(
        || {
            pipeline(&s, &mut ws);
        },
        7,
    );
    let worst = timing::median_time(
        || {
            view(&o, 0.0);
        },
        7,
    );
    let default = timing::median_time(
        || {
            view(&o, 0.1);
        },
        7,
    );
    let per = |t: f64| t / PINGS as f64 * 1e3;
    println!(
        "pipeline {:.3} ms/ping; view, an image every ping {:.3} ms/ping; view, default {:.3} ms/ping",
        per(base),
        per(worst),
        per(default)
    );
    println!(
        "ratio: view (image every ping) / pipeline = {:.3}",
        worst / base
    );
    println!(
        "ratio: view (default, 10 images/s) / pipeline = {:.3}",
        default / base
    );
}
