//! `msis.ransac_walls`: wall candidates of *Underwater feature extraction and pillar mapping*,
//! Section III-C-1: multi-line RANSAC on a scan buffer. For `iterations` draws, two points
//! define a line and the points within ε of it are counted; the line with the most inliers
//! is taken and its points removed; repeated until the best line has fewer than `min_points`.
//!
//! Added where the paper is silent: a line's inliers are split where consecutive points (along
//! the line) lie more than `max_gap_m` apart, and only runs of `min_points` or more become
//! candidates (the rest go back to the buffer). Without it a row of pillars, which is a line,
//! would be taken as one wall. The draws are seeded by the scan's time, so a replay gives the
//! same candidates.

use crate::msg::{Candidate, Scan, ScanPoint};
use crate::rng::Rng;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `msis.ransac_walls`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Draws of two points per line. Default 300.
    #[serde(default = "iterations")]
    pub iterations: usize,
    /// ε: inlier distance from the line, metres. Default 0.25.
    #[serde(default = "epsilon")]
    pub epsilon_m: f64,
    /// Fewest inliers (after splitting at gaps) that make a wall candidate. Default 20.
    #[serde(default = "min_points")]
    pub min_points: usize,
    /// Largest gap between consecutive inliers of one wall, metres. Default 1.
    #[serde(default = "max_gap")]
    pub max_gap_m: f64,
    /// Most walls per scan. Default 6.
    #[serde(default = "max_lines")]
    pub max_lines: usize,
}

fn iterations() -> usize {
    300
}
fn epsilon() -> f64 {
    0.25
}
fn min_points() -> usize {
    20
}
fn max_gap() -> f64 {
    1.0
}
fn max_lines() -> usize {
    6
}

impl Default for Config {
    fn default() -> Self {
        serde_json::from_str("{}").expect("every parameter has a default")
    }
}

fn xy(p: &ScanPoint) -> [f64; 2] {
    [p.north_m, p.east_m]
}

/// The inliers of the line through `a` and `b`.
fn inliers(points: &[ScanPoint], a: [f64; 2], b: [f64; 2], eps: f64) -> Vec<usize> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if len < 1e-9 {
        return Vec::new();
    }
    (0..points.len())
        .filter(|&i| {
            let p = xy(&points[i]);
            ((p[0] - a[0]) * d[1] - (p[1] - a[1]) * d[0]).abs() / len <= eps
        })
        .collect()
}

/// Splits a line's inliers into runs without a gap over `max_gap` along the line.
fn runs(points: &[ScanPoint], idx: &[usize], max_gap: f64) -> Vec<Vec<usize>> {
    let (Some(&f), Some(&l)) = (idx.first(), idx.last()) else {
        return Vec::new();
    };
    let (a, b) = (xy(&points[f]), xy(&points[l]));
    let d = [b[0] - a[0], b[1] - a[1]];
    let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-12);
    let along = |i: usize| {
        let p = xy(&points[i]);
        ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len
    };
    let mut sorted: Vec<(f64, usize)> = idx.iter().map(|&i| (along(i), i)).collect();
    sorted.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out: Vec<Vec<usize>> = vec![Vec::new()];
    let mut prev = f64::NEG_INFINITY;
    for (s, i) in sorted {
        if s - prev > max_gap && !out.last().is_some_and(Vec::is_empty) {
            out.push(Vec::new());
        }
        out.last_mut().expect("one run at least").push(i);
        prev = s;
    }
    out
}

/// Takes the wall candidates out of `points` (returned in scan order each).
pub fn walls(points: &mut Vec<ScanPoint>, c: &Config, seed: u64) -> Vec<Vec<ScanPoint>> {
    let mut rng = Rng::new(seed);
    let mut found = Vec::new();
    while found.len() < c.max_lines && points.len() >= c.min_points.max(2) {
        let mut best: Vec<usize> = Vec::new();
        for _ in 0..c.iterations {
            let i = (rng.uniform() * points.len() as f64) as usize % points.len();
            let j = (rng.uniform() * points.len() as f64) as usize % points.len();
            if i == j {
                continue;
            }
            let inl = inliers(points, xy(&points[i]), xy(&points[j]), c.epsilon_m);
            if inl.len() > best.len() {
                best = inl;
            }
        }
        let taken: Vec<Vec<usize>> = runs(points, &best, c.max_gap_m)
            .into_iter()
            .filter(|r| r.len() >= c.min_points)
            .collect();
        if taken.is_empty() {
            break;
        }
        let mut remove = vec![false; points.len()];
        for r in &taken {
            for &i in r {
                remove[i] = true;
            }
        }
        for r in taken {
            let mut idx = r;
            idx.sort_unstable();
            found.push(idx.iter().map(|&i| points[i].clone()).collect());
        }
        let mut k = 0;
        points.retain(|_| {
            k += 1;
            !remove[k - 1]
        });
    }
    found
}

/// The label most of the points carry (ties to the smaller label), None without truth.
pub fn majority(points: &[ScanPoint]) -> Option<i32> {
    let mut counts: Vec<(i32, usize)> = Vec::new();
    for t in points.iter().filter_map(|p| p.truth) {
        match counts.iter_mut().find(|c| c.0 == t) {
            Some(c) => c.1 += 1,
            None => counts.push((t, 1)),
        }
    }
    counts.sort();
    counts
        .iter()
        .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
        .map(|c| c.0)
}

/// A candidate of `points` (in scan order) with the label most of them carry.
pub fn candidate(points: Vec<ScanPoint>, line: bool) -> Candidate {
    Candidate {
        line,
        truth: majority(&points),
        points,
        features: None,
        class: None,
    }
}

/// A hit at (north, east) with no truth, for tests.
#[cfg(test)]
pub fn point(n: f64, e: f64) -> ScanPoint {
    ScanPoint {
        north_m: n,
        east_m: e,
        intensity: 1.0,
        range_m: 1.0,
        time: sonarflow_runtime::Timestamp(0),
        from: [0.0; 3],
        truth: None,
        truth_pillar: None,
    }
}

pub struct RansacWalls {
    c: Config,
}

impl Map for RansacWalls {
    const NAME: &'static str = "msis.ransac_walls";
    const SUMMARY: &'static str = "Wall candidates of a scan buffer by multi-line RANSAC";
    type Config = Config;
    type In = Scan;
    type Out = Scan;
    const INPUT: In<Scan> = In::new("scans", "scan buffers");
    const OUTPUT: Out<Scan> = Out::new("scans", "the scans with their wall candidates");

    fn new(c: Config, _: &BuildContext) -> Result<Self, ConfigError> {
        check::count_in("iterations", c.iterations, 1, 100_000)?;
        check::positive("epsilon_m", c.epsilon_m)?;
        check::count_in("min_points", c.min_points, 2, 100_000)?;
        check::positive("max_gap_m", c.max_gap_m)?;
        check::count_in("max_lines", c.max_lines, 0, 1000)?;
        Ok(RansacWalls { c })
    }

    fn map(&mut self, s: &Scan) -> Result<Option<Scan>, OpError> {
        let mut scan = s.clone();
        let lines = walls(&mut scan.points, &self.c, s.time.0 as u64);
        scan.candidates
            .extend(lines.into_iter().map(|points| Candidate {
                line: true,
                truth: majority(&points),
                points,
                features: None,
                class: None,
            }));
        Ok(Some(scan))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn two_walls_are_found_among_outliers_and_a_gap_splits_a_line() {
        let mut rng = Rng::new(4);
        let mut pts = Vec::new();
        for k in 0..60 {
            pts.push(point(0.1 * k as f64, 3.0 + 0.05 * rng.normal())); // a wall north
            pts.push(point(-2.0 + 0.05 * rng.normal(), -3.0 + 0.1 * k as f64)); // one east
        }
        for _ in 0..40 {
            pts.push(point(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0)));
        }
        // Two short runs on one line 4 m apart: not a wall each.
        for k in 0..8 {
            pts.push(point(10.0 + 0.1 * k as f64, -8.0));
            pts.push(point(14.0 + 0.1 * k as f64, -8.0));
        }
        let before = pts.len();
        let found = walls(&mut pts, &Config::default(), 1);
        assert_eq!(
            found.len(),
            2,
            "{:?}",
            found.iter().map(Vec::len).collect::<Vec<_>>()
        );
        for w in &found {
            assert!((58..=66).contains(&w.len()), "{}", w.len());
        }
        assert_eq!(
            before - pts.len(),
            found.iter().map(Vec::len).sum::<usize>()
        );
    }
}
