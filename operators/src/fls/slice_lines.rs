//! `ps.lines`: the line features of Section 3.3 for every sectional slice of a submap's FLS
//! points and for its PS map: PCA split-and-merge clusters (eqs. 22-28), RANSAC lines with the
//! weighted fit (eqs. 29-31) in each cluster, the seabed / object label, and each line's
//! critical point (eq. 32).
//!
//! Resolved here:
//! - The seabed criterion: a line is the seabed when α' < Θ_thr = 2 tan⁻¹ σ_r (as printed,
//!   σ_r taken in metres) and it lies within 2σ_r of the seabed. The paper writes the second
//!   test as the line's distance from the sonar against the altitude h_r; our points' z is
//!   already the height above the seabed (the altitude subtracted), so it reads |s_z| < 2σ_r.
//!   We take |α'| (a seabed line may fall as well as rise). σ_r has no value in the paper:
//!   0.03 m by default (three range rows of the DIDSON window, and the spread of the seabed
//!   points' heights in the simulator), a parameter.
//! - Eq. 32's argmax has two answers on a line sampled evenly (its two ends are equally far
//!   from the mean); the critical point "contains the height and location" of the object, so
//!   we take the upper of the two ends (the front of a top on a front slope).
//! - The PS map's object lines are sought among its points above the seabed (z ≥ 2σ_r) once
//!   its seabed lines are found: "a line feature with the largest number of inliers, except
//!   for lines representing the seabed" (Section 3.2), where a face gives a handful of points
//!   per sweep that RANSAC would otherwise join to the seabed around them.
//! - RANSAC's inliers are every point within ε of the line (Section 3.3); a line keeps only
//!   its longest run of inliers with no gap above `max_gap_m` (no value in the paper): a
//!   stray point within ε of a front's extension, 0.6 m above the top, otherwise becomes the
//!   front's critical point (eq. 32's upper end).
//! - The weights w_i of eq. 30-31 ("the measurement uncertainty") are all 1: every point of
//!   a slice comes from the same sonar at nearly the same range.

use super::lines::{ransac_lines, split_merge, Ransac, SplitMerge};
use crate::msg::{LineFeature, SliceLines, Submap, SubmapLines};
use crate::rng::Rng;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `ps.lines`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// σ_r: the FLS's range uncertainty, metres, for the seabed criterion. Default 0.03.
    #[serde(default = "sigma_r")]
    pub sigma_r_m: f64,
    /// T1 of the split-and-merge (eqs. 23-24, 27): split along the major axis above it, m².
    /// Default 0.0004.
    #[serde(default = "t1")]
    pub t1: f64,
    /// T2 (eqs. 25-26): split along the minor axis above it, m². Default 0.01.
    #[serde(default = "t2")]
    pub t2: f64,
    /// T3 (eq. 27): the merge's linearity factor. Default 50.
    #[serde(default = "t3")]
    pub t3: f64,
    /// RANSAC's ε: the farthest an inlier lies from its line, metres. Default 0.02.
    #[serde(default = "epsilon")]
    pub epsilon_m: f64,
    /// RANSAC's η: the fewest inliers of a line. Default 6.
    #[serde(default = "six")]
    pub min_inliers: usize,
    /// RANSAC's S: stop when fewer points remain. Default 6.
    #[serde(default = "six")]
    pub min_remaining: usize,
    /// RANSAC's draws of two points per line. Default 200.
    #[serde(default = "draws")]
    pub draws: usize,
    /// Largest gap between neighbouring inliers along a line, metres (no value in the
    /// paper): a line keeps its longest run of inliers without a larger gap, so a stray
    /// point on a front's extension does not become its critical point. Default 0.1 (the
    /// FLS's points along a face lie 1-2 cm apart, the PS's a few centimetres).
    #[serde(default = "max_gap")]
    pub max_gap_m: f64,
    /// η for the PS map's object lines: the PS is sparse (a 0.2 m face gives one or two
    /// points a sweep at 4 m, two or three sweeps a submap). Default 4.
    #[serde(default = "four")]
    pub ps_min_inliers: usize,
    /// Seed of RANSAC's draws. Default 1.
    #[serde(default = "seed")]
    pub seed: u64,
}

fn sigma_r() -> f64 {
    0.03
}
fn t1() -> f64 {
    SplitMerge::default().t1
}
fn t2() -> f64 {
    SplitMerge::default().t2
}
fn t3() -> f64 {
    SplitMerge::default().t3
}
fn epsilon() -> f64 {
    Ransac::default().tolerance_m
}
fn six() -> usize {
    6
}
fn four() -> usize {
    4
}
fn draws() -> usize {
    Ransac::default().draws
}
fn max_gap() -> f64 {
    Ransac::default().max_gap_m
}
fn seed() -> u64 {
    1
}

pub struct Lines {
    c: Config,
    split: SplitMerge,
    ransac: Ransac,
}

/// The upper of the two ends of `inliers` along the line at `alpha` (eq. 32, resolved).
fn upper_end(points: &[[f64; 2]], alpha: f64) -> [f64; 2] {
    let (s, c) = alpha.sin_cos();
    let along = |p: &[f64; 2]| p[0] * c + p[1] * s;
    let lo = points.iter().min_by(|a, b| along(a).total_cmp(&along(b)));
    let hi = points.iter().max_by(|a, b| along(a).total_cmp(&along(b)));
    match (lo, hi) {
        (Some(a), Some(b)) if a[1] > b[1] || (a[1] == b[1] && a[0] < b[0]) => *a,
        (_, Some(b)) => *b,
        _ => [0.0, 0.0],
    }
}

impl Lines {
    /// The line features of one profile (x, z); inliers index into `points`.
    pub fn features(&self, points: &[[f64; 2]], rng: &mut Rng) -> Vec<LineFeature> {
        let theta = 2.0 * self.c.sigma_r_m.atan(); // Θ_thr = 2 tan⁻¹ σ_r
        let mut out = Vec::new();
        for cluster in split_merge(points, &self.split) {
            if cluster.len() < self.ransac.min_inliers {
                continue;
            }
            let pts: Vec<[f64; 2]> = cluster.iter().map(|&i| points[i]).collect();
            for (line, inl) in ransac_lines(&pts, &vec![1.0; pts.len()], &self.ransac, rng) {
                let ends: Vec<[f64; 2]> = inl.iter().map(|&i| pts[i]).collect();
                out.push(LineFeature {
                    s: line.s,
                    alpha_deg: line.alpha.to_degrees(),
                    inliers: inl.iter().map(|&i| cluster[i]).collect(),
                    seabed: line.alpha.abs() < theta && line.s[1].abs() < 2.0 * self.c.sigma_r_m,
                    critical: upper_end(&ends, line.alpha),
                });
            }
        }
        out
    }

    fn slice(&self, all: &[[f64; 3]], y: [f64; 2], rng: &mut Rng) -> SliceLines {
        let idx: Vec<usize> = (0..all.len())
            .filter(|&i| all[i][1] >= y[0] && all[i][1] < y[1])
            .collect();
        let xz: Vec<[f64; 2]> = idx.iter().map(|&i| [all[i][0], all[i][2]]).collect();
        let lines = self
            .features(&xz, rng)
            .into_iter()
            .map(|mut l| {
                l.inliers = l.inliers.iter().map(|&k| idx[k]).collect();
                l
            })
            .collect();
        SliceLines {
            y,
            points: idx,
            lines,
        }
    }
}

impl Map for Lines {
    const NAME: &'static str = "ps.lines";
    const SUMMARY: &'static str =
        "Line features of each FLS slice and of the PS map: PCA split-merge, RANSAC (eqs. 22-32)";
    type Config = Config;
    type In = Submap;
    type Out = SubmapLines;
    const INPUT: In<Submap> = In::new("submaps", "submaps with their slices (fls.submaps)");
    const OUTPUT: Out<SubmapLines> = Out::new("lines", "each submap with its line features");

    fn new(c: Config, _: &BuildContext) -> Result<Self, ConfigError> {
        check::positive("sigma_r_m", c.sigma_r_m)?;
        check::positive("t1", c.t1)?;
        check::positive("t2", c.t2)?;
        check::positive("t3", c.t3)?;
        check::positive("epsilon_m", c.epsilon_m)?;
        check::at_least("min_inliers", c.min_inliers, 2)?;
        check::at_least("ps_min_inliers", c.ps_min_inliers, 2)?;
        check::count_in("draws", c.draws, 1, 1_000_000)?;
        check::positive("max_gap_m", c.max_gap_m)?;
        let split = SplitMerge {
            t1: c.t1,
            t2: c.t2,
            t3: c.t3,
            ..SplitMerge::default()
        };
        let ransac = Ransac {
            tolerance_m: c.epsilon_m,
            min_inliers: c.min_inliers,
            min_remaining: c.min_remaining,
            draws: c.draws,
            max_gap_m: c.max_gap_m,
        };
        Ok(Lines { c, split, ransac })
    }

    fn map(&mut self, s: &Submap) -> Result<Option<SubmapLines>, OpError> {
        let mut rng = Rng::derive(self.c.seed, s.index as u64);
        let fls = s
            .slices
            .iter()
            .map(|&y| self.slice(&s.fls, y, &mut rng))
            .collect();
        // The PS map is one profile: every PS point, whatever its y. Its few object points
        // (a face gives a handful per sweep) are easily taken into a line with the seabed
        // around them, so the object lines are sought among the points above the seabed
        // (z ≥ 2σ_r), the seabed lines among all.
        let mut ps = self.slice(&s.ps, [f64::NEG_INFINITY, f64::INFINITY], &mut rng);
        ps.lines.retain(|l| l.seabed);
        let above: Vec<usize> = (0..s.ps.len())
            .filter(|&i| s.ps[i][2] >= 2.0 * self.c.sigma_r_m)
            .collect();
        let xz: Vec<[f64; 2]> = above.iter().map(|&i| [s.ps[i][0], s.ps[i][2]]).collect();
        let sparse = Lines {
            ransac: Ransac {
                min_inliers: self.c.ps_min_inliers,
                min_remaining: self.c.ps_min_inliers.min(self.ransac.min_remaining),
                ..self.ransac
            },
            split: SplitMerge {
                min_points: self.c.ps_min_inliers.min(self.split.min_points),
                ..self.split
            },
            c: self.c.clone(),
        };
        for mut l in sparse.features(&xz, &mut rng) {
            l.inliers = l.inliers.iter().map(|&k| above[k]).collect();
            ps.lines.push(l);
        }
        Ok(Some(SubmapLines {
            submap: s.clone(),
            fls,
            ps,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines() -> Lines {
        let c: Config = serde_json::from_str("{}").unwrap();
        Lines::new(c, &BuildContext::new("test", ".")).unwrap()
    }

    /// A profile of seabed, a 50° front slope up to 0.4 m, and a top: the seabed line is
    /// labelled seabed, the slope an object line with its critical point at the top.
    #[test]
    fn a_profile_gives_seabed_and_object_lines() {
        let a = 50f64.to_radians();
        let mut p: Vec<[f64; 2]> = (0..60).map(|i| [i as f64 * 0.02, 0.0]).collect();
        let foot = 1.2;
        let n = 20;
        for i in 1..=n {
            let d = i as f64 * 0.4 / a.sin() / n as f64;
            p.push([foot + d * a.cos(), d * a.sin()]);
        }
        let top = foot + 0.4 / a.tan();
        p.extend((1..15).map(|i| [top + i as f64 * 0.02, 0.4]));
        let f = lines().features(&p, &mut Rng::derive(1, 0));
        let seabed: Vec<&LineFeature> = f.iter().filter(|l| l.seabed).collect();
        assert_eq!(seabed.len(), 1, "{f:?}");
        let front = f
            .iter()
            .find(|l| !l.seabed && l.alpha_deg > 20.0)
            .expect("a front line");
        assert!((front.alpha_deg - 50.0).abs() < 3.0, "{front:?}");
        // Its upper end near the top's front edge (RANSAC may leave the last points of the
        // slope to the top's line).
        assert!((front.critical[1] - 0.4).abs() < 0.05, "{front:?}");
        assert!((front.critical[0] - top).abs() < 0.06, "{front:?}");
        // The top is an object line too (level, but 0.4 m up).
        assert!(f.iter().any(|l| !l.seabed && l.alpha_deg.abs() < 5.0));
    }

    #[test]
    fn the_upper_end_is_the_critical_point() {
        let p = [[0.0, 0.0], [0.5, 0.5], [0.25, 0.25]];
        assert_eq!(upper_end(&p, 45f64.to_radians()), [0.5, 0.5]);
        // A level line: the front end.
        assert_eq!(upper_end(&[[1.0, 0.2], [0.0, 0.2]], 0.0), [0.0, 0.2]);
    }
}
