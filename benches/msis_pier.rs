//! Pillar-mapping speed (*Underwater feature extraction and pillar mapping*): one revolution
//! of the simulated Micron head under the pier (200 beams of 200 bins, 7.2 s of sensor time)
//! through segmentation, the scan buffer's placement, RANSAC walls, Euclidean clusters, the
//! 40-D features, the three-class SVM and one step of the ICP pillar map, against the
//! revolution's real time and against the baseline run in the same benchmark: one pass over
//! the revolution's bins (their sum), the least any stage that reads the beams costs.
//!
//! The data: pier "a", seed 1, the revolution that ends 100 s into the run (the ROV beside the
//! second pair), SNR beams, the true pose; the map holds the pillars of the revolutions before.

use criterion::Criterion;
use sonarflow_operators::classify::svm::Model;
use sonarflow_operators::msg::{BeamHit, BeamHits, Candidate, Scan, SonarBeam, PILLAR};
use sonarflow_operators::msis::chain::beam_snr;
use sonarflow_operators::msis::clusters::{self, clusters};
use sonarflow_operators::msis::pillar_features::features;
use sonarflow_operators::msis::ransac::{self, candidate, walls};
use sonarflow_operators::msis::scan_buffer::place;
use sonarflow_operators::msis::segment::{self, segment};
use sonarflow_operators::msis::{NOISE_BASE, NOISE_PER_M};
use sonarflow_operators::sim::pier::{sim, Layout};
use sonarflow_operators::slam::pillar_map::{Mode, Params, PillarMapper};
use sonarflow_operators::slam::pillar_map_op::measured_centre;
use sonarflow_operators::sources::sim_msis::sonar_beam;
use sonarflow_runtime::Timestamp;
use std::hint::black_box;
use std::time::Duration;

#[path = "common/timing.rs"]
mod timing;
use timing::median_time;

struct Revolution {
    beams: Vec<SonarBeam>,
    poses: Vec<[f64; 3]>,
}

fn revolution(end_s: f64) -> Revolution {
    let (s, _) = sim(&Layout::a(0.2), 1);
    let per = (360.0 / s.sonar.step_deg).round() as u64;
    let last = (end_s / s.beam_period_s()) as u64;
    let (mut beams, mut poses) = (Vec::new(), Vec::new());
    for k in last + 1 - per..=last {
        let b = s.beam(k);
        poses.push(b.pose);
        let t = Timestamp((b.time_s * 1e9) as i64);
        beams.push(beam_snr(
            &sonar_beam(b, t, s.sonar.bin_m, true),
            NOISE_BASE,
            NOISE_PER_M,
        ));
    }
    Revolution { beams, poses }
}

/// Segmentation, placement, RANSAC, clusters, features and the SVM: the scan's candidates.
fn extract(rev: &Revolution, model: &Model) -> Scan {
    let (sc, rc, cc) = (
        segment::Config::default(),
        ransac::Config::default(),
        clusters::Config::default(),
    );
    let mut points = Vec::new();
    for (b, pose) in rev.beams.iter().zip(&rev.poses) {
        let hits = segment(&b.bins, b.bin_size_m, &sc)
            .into_iter()
            .map(|(range_m, intensity, sigma_m)| BeamHit {
                range_m,
                intensity,
                sigma_m,
                truth: None,
                truth_pillar: None,
            })
            .collect();
        let beam = BeamHits {
            time: b.time,
            bearing_rad: b.bearing_rad,
            hits,
        };
        points.extend(place(&beam, *pose).0);
    }
    let mut candidates: Vec<Candidate> = walls(&mut points, &rc, 7)
        .into_iter()
        .map(|p| candidate(p, true))
        .collect();
    let (found, rest) = clusters(&points, &cc);
    candidates.extend(
        found
            .iter()
            .map(|idx| candidate(idx.iter().map(|&i| points[i].clone()).collect(), false)),
    );
    for c in &mut candidates {
        let f = features(c);
        c.class = Some(model.predict(&f));
        c.features = Some(f);
    }
    Scan {
        time: Timestamp(0),
        pose: *rev.poses.last().expect("a revolution has beams"),
        position_var_m2: None,
        points: rest.iter().map(|&i| points[i].clone()).collect(),
        candidates,
    }
}

fn centres(scan: &Scan) -> Vec<[f64; 2]> {
    scan.candidates
        .iter()
        .filter(|c| c.class == Some(PILLAR))
        .filter_map(|c| measured_centre(c, 0.2))
        .collect()
}

fn sum(rev: &Revolution) -> f64 {
    rev.beams
        .iter()
        .flat_map(|b| b.bins.iter())
        .map(|&v| v as f64)
        .sum()
}

fn main() {
    let model: Model = serde_json::from_str(
        &std::fs::read_to_string("graphs/models/msis_pier.json").expect("the shipped model"),
    )
    .expect("a model");
    let rev = revolution(100.0);
    // A map from the revolutions before.
    let mut mapper = PillarMapper::new(Params::default());
    for k in 1..8 {
        let r = revolution(100.0 - 7.2 * k as f64);
        mapper.step(&centres(&extract(&r, &model)), Mode::Absolute, 1.0);
    }
    let scan = extract(&rev, &model);
    let measured = centres(&scan);

    let mut c = Criterion::default().without_plots().configure_from_args();
    let mut g = c.benchmark_group("msis_pier");
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(4));
    g.bench_function("baseline/sum_of_revolution", |b| {
        b.iter(|| black_box(sum(black_box(&rev))))
    });
    g.bench_function("revolution/extract+classify", |b| {
        b.iter(|| extract(black_box(&rev), &model))
    });
    g.bench_function("revolution/pillar_map_step", |b| {
        b.iter(|| {
            let mut m = mapper.clone();
            m.step(black_box(&measured), Mode::Absolute, 1.0)
        })
    });
    g.finish();
    c.final_summary();

    let base = median_time(
        || {
            black_box(sum(&rev));
        },
        101,
    );
    let work = median_time(
        || {
            let s = extract(&rev, &model);
            let mut m = mapper.clone();
            black_box(m.step(&centres(&s), Mode::Absolute, 1.0));
        },
        31,
    );
    let hits: usize = scan
        .candidates
        .iter()
        .map(|c| c.points.len())
        .sum::<usize>()
        + scan.points.len();
    println!(
        "ratio: one revolution ({} beams, {hits} hits, {} candidates, {} pillars measured) through the whole chain in {:.2} ms = {:.1}x the sum-of-bins baseline ({:.3} ms); {:.0}x real time (7.2 s a revolution)",
        rev.beams.len(),
        scan.candidates.len(),
        measured.len(),
        work * 1e3,
        work / base,
        base * 1e3,
        7.2 / work
    );
}
