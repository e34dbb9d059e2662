//! Smoke test of the wall filter chain (SNR, wall candidates, features F1-F9) on the real
//! Imagenex 852 recordings. These are echo-sounder records (head 0x11, looking down), so the
//! "wall" found in each is the seabed return; the files carry no noise levels for their
//! settings, so the noise of each bin is estimated as the 20th percentile of that bin over the
//! recording (an estimate, stated as such).

mod common;

use sonarflow_operators::formats::imagenex852::Reader852;
use sonarflow_operators::msis::chain::{snr, wall_candidate, wall_features, Windows};

fn noise_levels(echoes: &[Vec<f32>]) -> Vec<f32> {
    let bins = echoes.iter().map(Vec::len).max().unwrap_or(0);
    (0..bins)
        .map(|b| {
            let mut col: Vec<f32> = echoes.iter().filter_map(|e| e.get(b).copied()).collect();
            col.sort_by(|a, b| a.total_cmp(b));
            col[col.len() / 5].max(1.0)
        })
        .collect()
}

fn run(rel: &str) -> Option<(usize, usize, f64, f64)> {
    let path = common::shared_data(rel)?;
    let data = std::fs::read(&path).unwrap();
    let shots: Vec<_> = Reader852::new(rel, &data).unwrap().collect();
    let echoes: Vec<Vec<f32>> = shots
        .iter()
        .map(|s| s.echo.iter().map(|&b| b as f32).collect())
        .collect();
    let noise = noise_levels(&echoes);
    let mut found = 0;
    let mut previous = None;
    let mut ranges = Vec::new();
    let mut agree = 0;
    let mut twice = 0;
    for (shot, echo) in shots.iter().zip(&echoes) {
        let s = snr(echo, &noise);
        let Some(x_w) = wall_candidate(&s, 2.0, 4.0) else {
            previous = None;
            continue;
        };
        let f = wall_features(&s, x_w, previous, &Windows::default());
        assert!(f.iter().all(|v| v.is_finite()), "{rel}: {f:?}");
        assert!(
            f[0] >= 4.0 * 0.5,
            "{rel}: the peak near a crossing is strong: {f:?}"
        );
        previous = Some(x_w);
        found += 1;
        let r = (x_w as f64 + 0.5) * shot.range_m / echo.len() as f64;
        // The head's own first-return range (cm), for comparison.
        let own = shot.profile_range as f64 / 100.0;
        if (r - own).abs() < 0.5 {
            agree += 1;
        }
        // The bottom's multiple (sound down, up, down and up again) is at twice its range.
        if own > 0.0 && (r - 2.0 * own).abs() < 1.0 {
            twice += 1;
        }
        ranges.push(r);
    }
    ranges.sort_by(f64::total_cmp);
    let median = ranges.get(ranges.len() / 2).copied().unwrap_or(f64::NAN);
    let range = shots.first().map_or(0.0, |s| s.range_m);
    let mut own: Vec<f64> = shots
        .iter()
        .map(|s| s.profile_range as f64 / 100.0)
        .collect();
    own.sort_by(f64::total_cmp);
    println!(
        "{rel}: the head's own first-return range, median {:.2} m",
        own[own.len() / 2]
    );
    println!(
        "{rel}: {} beams, wall candidate in {found}; candidate range median {median:.2} m \
         (of {range} m), 10th-90th percentile {:.2}-{:.2} m; within 0.5 m of the head's own \
         first-return range in {agree}, within 1 m of twice it (the bottom multiple) in {twice}",
        shots.len(),
        ranges.get(ranges.len() / 10).copied().unwrap_or(f64::NAN),
        ranges
            .get(ranges.len() * 9 / 10)
            .copied()
            .unwrap_or(f64::NAN),
    );
    Some((shots.len(), found, median, range))
}

#[test]
fn the_filter_chain_finds_the_bottom_in_the_852_recordings() {
    for rel in [
        "imagenex852/19_26_51-2016_11_18-sonar.852",
        "imagenex852/hydroball.852",
    ] {
        let Some((beams, found, median, range)) = run(rel) else {
            continue;
        };
        assert!(
            found * 2 > beams,
            "{rel}: candidates in {found} of {beams} beams"
        );
        assert!(
            median > 0.0 && median < range,
            "{rel}: median {median} of {range} m"
        );
    }
}
