//! The mapper's tests: against the paper's equations, the baselines, and itself (strip
//! against general fill, reused against fresh workspaces).

use super::*;
use crate::msg::{NavState, SampleFormat};
use sonarflow_runtime::Timestamp;

fn params() -> MapParams {
    MapParams::default()
}

/// α_h of the test pings (the default geometry's 1°).
const ALPHA_H: f64 = 1.0 * std::f64::consts::PI / 180.0;

#[test]
fn observation_probability_is_a_gaussian_mass() {
    let s = 0.5f64.to_radians();
    let total = observation_probability(-10.0 * s, 10.0 * s, s);
    assert!((total - 1.0).abs() < 1e-12);
    // Symmetry about the acoustic axis, and ±1σ holds 68.27 %.
    let a = observation_probability(0.1 * s, 0.4 * s, s);
    let b = observation_probability(-0.4 * s, -0.1 * s, s);
    assert!((a - b).abs() < 1e-15);
    assert!((observation_probability(-s, s, s) - 0.682_689_492).abs() < 1e-8);
    // Adjacent intervals add up.
    let (x, y, z) = (-0.3 * s, 0.2 * s, 0.9 * s);
    let sum = observation_probability(x, y, s) + observation_probability(y, z, s);
    assert!((sum - observation_probability(x, z, s)).abs() < 1e-15);
}

/// Pings along a straight northward track over flat ground, each bin holding the
/// reflectivity of the seabed point it sees.
fn synthetic_pings(reflectivity: impl Fn(f64, f64) -> f64) -> Vec<SidescanPing> {
    let (alt, bin, bins) = (10.0, 0.03, 1000);
    (0..300)
        .map(|k| {
            let n = k as f64 * 0.125;
            let mut nav = NavState::at(Timestamp(k), 0.0, 0.0, n, 0.0);
            nav.altitude_m = Some(alt);
            nav.roll_deg = Some(0.0);
            nav.pitch_deg = Some(0.0);
            nav.heading_deg = Some(0.0);
            let side = |sign: f64| -> Vec<f32> {
                (0..bins)
                    .map(|i| {
                        let r = (i as f64 + 0.5) * bin;
                        if r <= alt {
                            return f32::NAN;
                        }
                        let g = (r * r - alt * alt).sqrt();
                        reflectivity(n, sign * g) as f32
                    })
                    .collect()
            };
            SidescanPing {
                time: Timestamp(k),
                ping_number: k as u64,
                port: side(-1.0),
                starboard: side(1.0),
                bin_size_m: bin,
                range_m: bin * bins as f64,
                sample_format: SampleFormat::F32,
                frequency_hz: 640e3,
                sound_speed_m_s: 1500.0,
                nav: Some(nav),
                sensor: std::sync::Arc::new(crate::msg::SidescanGeometry::default()),
            }
        })
        .collect()
}

#[test]
fn a_flat_seabed_of_known_reflectivity_is_reproduced_within_2_percent() {
    let refl = |_n: f64, e: f64| 1.0 + 0.3 * (std::f64::consts::TAU * e / 8.0).sin();
    let pings = synthetic_pings(refl);
    let refs: Vec<&SidescanPing> = pings.iter().collect();
    let (map, counts) = map_batch(&refs, &params(), 0).unwrap();
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for r in 0..map.rows {
        for c in 0..map.cols {
            let (n, e) = map.cell_centre(r, c);
            // Away from the edges: inside the track's length and the usable swath.
            let inside = n > 3.0 && n < 34.0 && e.abs() > 9.0 && e.abs() < 26.0;
            let v = map.intensity[map.index(r, c)];
            if inside {
                assert!(v.is_finite(), "unobserved cell at {n:.2}, {e:.2}");
                let rel = ((v as f64) - refl(n, e)).abs() / refl(n, e);
                worst = worst.max(rel);
                checked += 1;
            }
        }
    }
    assert!(checked > 50_000, "{checked} cells checked");
    assert!(worst < 0.02, "worst relative error {worst}");
    assert!(counts.eq3 > counts.eq5 && counts.eq5 > 0);
    // Every observed cell knows which swaths saw it.
    let k = map.index(map.rows / 2, map.cols / 2 + 150);
    assert!(!map.observers_of(k).is_empty());
}

#[test]
fn the_baselines_map_the_same_seabed() {
    let refl = |_n: f64, e: f64| 1.0 + 0.3 * (std::f64::consts::TAU * e / 8.0).sin();
    let pings = synthetic_pings(refl);
    let refs: Vec<&SidescanPing> = pings[..60].iter().collect();
    let (ours, c_ours) = map_batch_with(&refs, &params(), 0, Method::Proposed).unwrap();
    let (orig, c_orig) = map_batch_with(&refs, &params(), 0, Method::Original).unwrap();
    // Same equations: where both observed a cell, the same value; the exhaustive method
    // also reaches the few cells the flood fill cannot (and fills more gaps from them).
    assert_eq!(ours.intensity.len(), orig.intensity.len());
    let (mut both, mut only_orig) = (0, 0);
    for (k, (a, b)) in ours.intensity.iter().zip(&orig.intensity).enumerate() {
        if ours.weight[k] > 0.0 && orig.weight[k] > 0.0 {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            both += 1;
        } else if orig.weight[k] > 0.0 {
            only_orig += 1;
        }
        assert!(
            !(ours.weight[k] > 0.0 && orig.weight[k] == 0.0),
            "flood fill found a cell the exhaustive search did not"
        );
    }
    assert!(
        only_orig * 100 < both,
        "{only_orig} of {both} cells missed by the flood fill"
    );
    assert!(c_ours.eq5 <= c_orig.eq5);
    assert!(c_orig.eq3 > 2 * c_ours.eq3, "{c_orig:?} vs {c_ours:?}");
    let (knn, _) = map_batch_with(&refs, &params(), 0, Method::Knn).unwrap();
    let mut worst: f64 = 0.0;
    for r in 0..knn.rows {
        for c in 0..knn.cols {
            let (n, e) = knn.cell_centre(r, c);
            let v = knn.intensity[knn.index(r, c)];
            if n > 1.0 && n < 6.0 && e.abs() > 9.0 && e.abs() < 26.0 && v.is_finite() {
                worst = worst.max(((v as f64) - refl(n, e)).abs() / refl(n, e));
            }
        }
    }
    assert!(worst < 0.05, "kNN worst relative error {worst}");
}

#[test]
fn a_reused_workspace_maps_exactly_as_a_fresh_one() {
    // The same track over two different seabeds: the second map lands on the same grid
    // with the same swath numbering, where anything left over from the first would show.
    let first = synthetic_pings(|n: f64, e: f64| 1.0 + 0.3 * (n * 0.9).sin() * (e * 0.4).cos());
    let second = synthetic_pings(|n: f64, e: f64| 0.8 + 0.2 * (e * 1.7).sin() + 0.01 * n);
    let a: Vec<&SidescanPing> = first[100..].iter().collect();
    let b: Vec<&SidescanPing> = second[100..].iter().collect();
    let mut ws = Workspace::default();
    map_batch_in(&a, &params(), 0, Method::Proposed, &mut ws).unwrap();
    let (reused, c_reused) = map_batch_in(&b, &params(), 1, Method::Proposed, &mut ws).unwrap();
    let (fresh, c_fresh) = map_batch_with(&b, &params(), 1, Method::Proposed).unwrap();
    assert_eq!(c_reused, c_fresh);
    assert_eq!((reused.rows, reused.cols), (fresh.rows, fresh.cols));
    assert_eq!(reused.observer_offsets, fresh.observer_offsets);
    assert_eq!(reused.observers, fresh.observers);
    for (x, y) in reused.intensity.iter().zip(&fresh.intensity) {
        assert!(x.to_bits() == y.to_bits(), "{x} vs {y}");
    }
    assert_eq!(reused.weight, fresh.weight);
}

/// The strip's fill against the general one, bit for bit, on a track that turns through
/// every heading (so the strip runs along rows and along columns), at 10 m and at 2 cm,
/// where the two sides' fills meet under the track (the second side must skip what the
/// first one queued).
#[test]
fn the_strip_fill_maps_exactly_as_the_general_fill() {
    for alt in [10.0, 0.02] {
        let mut pings =
            synthetic_pings(|n: f64, e: f64| 1.0 + 0.3 * (n * 0.9).sin() * (e * 0.4).cos());
        for (k, p) in pings.iter_mut().enumerate() {
            let h = k as f64 * 1.3; // degrees
            let nav = p.nav.as_mut().unwrap();
            nav.heading_deg = Some(h);
            nav.north_m = 20.0 * h.to_radians().sin();
            nav.east_m = 20.0 * (1.0 - h.to_radians().cos());
            nav.altitude_m = Some(alt);
        }
        let refs: Vec<&SidescanPing> = pings.iter().collect();
        let grid = Grid::around_swaths(&refs, 0.1, ALPHA_H).unwrap();
        let map = |strip: bool| {
            let mut m = ProbabilisticMapper::new(grid, params(), ALPHA_H);
            m.use_strip = strip;
            for p in &refs {
                m.add_swath(p);
            }
            let fills = m.strip_fills;
            let (map, counts, _) = m.finish_reusing(0);
            (map, counts, fills)
        };
        let ((a, ca, fills), (b, cb, none)) = (map(true), map(false));
        // Nearly every side goes through the strip; none when it is off.
        assert!(fills >= 2 * 300 * 9 / 10 && none == 0, "{fills} of 600");
        assert_eq!(ca, cb);
        assert!(ca.eq5 > 100_000, "{ca:?}");
        assert_eq!(a.observer_offsets, b.observer_offsets);
        assert_eq!(a.observers, b.observers);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.intensity), bits(&b.intensity));
        assert_eq!(bits(&a.weight), bits(&b.weight));
    }
}

/// Each cell's observing swaths are exactly the swaths that observe it when each is mapped
/// alone on the same grid, in increasing order; and only cells with a weight have any.
#[test]
fn each_cell_lists_the_swaths_that_observed_it() {
    let pings = synthetic_pings(|n: f64, e: f64| 1.0 + 0.3 * (n * 0.9).sin() * (e * 0.4).cos());
    // Every other swath of a stretch, so neighbouring cells see different sets.
    let refs: Vec<&SidescanPing> = pings[100..160].iter().step_by(2).collect();
    let grid = Grid::around_swaths(&refs, 0.1, ALPHA_H).unwrap();
    let map = |swaths: &[&SidescanPing]| {
        let mut m = ProbabilisticMapper::new(grid, params(), ALPHA_H);
        for p in swaths {
            m.add_swath(p);
        }
        m.finish(0)
    };
    let all = map(&refs);
    let alone: Vec<SonarMap> = refs.iter().map(|p| map(&[p])).collect();
    let cells = all.rows * all.cols;
    assert_eq!(all.observer_offsets.len(), cells + 1);
    assert_eq!(all.observer_offsets[cells] as usize, all.observers.len());
    let mut listed = 0;
    for k in 0..cells {
        let want: Vec<u32> = (0..alone.len() as u32)
            .filter(|&i| alone[i as usize].weight[k] > 0.0)
            .collect();
        assert_eq!(all.observers_of(k), want, "cell {k}");
        assert_eq!(all.weight[k] > 0.0, !want.is_empty(), "cell {k}");
        listed += want.len();
    }
    assert!(listed > 20_000, "{listed} observations");
}

#[test]
fn pings_without_a_finite_position_are_not_mapped() {
    let pings = synthetic_pings(|_, _| 1.0);
    let mut bad = pings[150].clone();
    assert!(mappable(&bad));
    bad.nav.as_mut().unwrap().east_m = f64::NAN;
    assert!(!mappable(&bad));
    let mut no_heading = pings[151].clone();
    no_heading.nav.as_mut().unwrap().heading_deg = Some(f64::INFINITY);
    assert!(!mappable(&no_heading));
    let grid = Grid::around_swaths(&[&pings[150]], 0.1, 0.02).unwrap();
    let mut m = ProbabilisticMapper::new(grid, params(), ALPHA_H);
    assert!(!m.add_swath(&bad));
    assert!(m.add_swath(&pings[150]));
    let (map, counts, _) = m.finish_reusing(0);
    assert_eq!(map.swaths.len(), 1);
    assert!(counts.eq5 > 0);
}

/// A batch with one far-off fix (as an XTF longitude of 91° or a Humminbird northing of 0
/// gives) is refused before anything is allocated, naming that swath; the same batch
/// without it maps.
#[test]
fn a_batch_whose_map_would_be_huge_is_refused_naming_the_swath() {
    let pings = synthetic_pings(|_, _| 1.0);
    let mut batch: Vec<SidescanPing> = pings[100..200].to_vec();
    let good: Vec<&SidescanPing> = batch.iter().collect();
    assert!(batch_grid(&good, &params()).is_ok());
    assert!(map_batch_in(
        &good,
        &params(),
        0,
        Method::Proposed,
        &mut Workspace::default()
    )
    .is_some());
    for far in [1e6, 1e12, 1e300] {
        batch[37].nav.as_mut().unwrap().east_m = far;
        let refs: Vec<&SidescanPing> = batch.iter().collect();
        let Err(Unmapped::TooLarge(why)) = batch_grid(&refs, &params()) else {
            panic!("a map reaching east {far} m was not refused");
        };
        assert!(
            why.contains("swath 37") && why.contains("max_map_cells"),
            "{why}"
        );
        let mapped = map_batch_in(
            &refs,
            &params(),
            0,
            Method::Proposed,
            &mut Workspace::default(),
        );
        assert!(mapped.is_none());
    }
}

#[test]
fn map_values_stay_within_the_swath_values() {
    let pings = synthetic_pings(|n, e| 0.5 + 0.5 * ((n * 0.7).sin() * (e * 1.3).cos()).abs());
    let refs: Vec<&SidescanPing> = pings.iter().collect();
    let (map, _) = map_batch(&refs, &params(), 0).unwrap();
    for &v in map.intensity.iter().filter(|v| v.is_finite()) {
        assert!((0.5 - 1e-6..=1.0 + 1e-6).contains(&(v as f64)), "{v}");
    }
}
