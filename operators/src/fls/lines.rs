//! Line features in a vertical sectional slice (Section 3.3 of the FLS + PS fusion paper):
//! PCA split-and-merge clustering (eqs. 22-28, after Gerogiannis et al. 2011), lines fitted by
//! weighted least squares (eqs. 29-31, after Arras and Siegwart 1998) inside RANSAC, and the
//! rotation that corrects a front slope (eq. 35). Points are (x, z): along the track and up,
//! metres.
//!
//! Resolved here:
//! - Eq. 31 is Arras and Siegwart's formula, which gives the angle of the line's *normal*;
//!   eq. 29 writes the line with α' as its *direction* (z − s_z = tan α' (x − s_x)). The line's
//!   α' is the normal's angle plus 90°, folded into (−90°, 90°].
//! - Eq. 35 prints cos² Δα in its last diagonal entry; a rotation in the x-z plane has cos Δα
//!   there (with cos², the corrected points would shrink towards the critical point's height).
//! - The paper's split thresholds T1, T2, T3 and RANSAC's ε, η, S have no values in the paper:
//!   they are parameters here ([`SplitMerge`], [`Ransac`]), with defaults chosen for the
//!   simulator's 0.08 m slices and stated there.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use std::collections::HashSet;

/// A point's mean and covariance's eigenpairs, largest first: (μ, (λ1, e1), (λ2, e2)).
type Principal = (Vector2<f64>, (f64, Vector2<f64>), (f64, Vector2<f64>));

/// The principal axes of `points` (at least one).
pub fn principal(points: &[[f64; 2]]) -> Principal {
    let n = points.len().max(1) as f64;
    let mu = points
        .iter()
        .fold(Vector2::zeros(), |s, p| s + Vector2::new(p[0], p[1]))
        / n;
    let c = points.iter().fold(Matrix2::zeros(), |s, p| {
        let d = Vector2::new(p[0], p[1]) - mu;
        s + d * d.transpose()
    }) / n;
    let e = c.symmetric_eigen();
    let (i, j) = if e.eigenvalues[0] >= e.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    let v = |k: usize| Vector2::new(e.eigenvectors[(0, k)], e.eigenvectors[(1, k)]);
    (
        mu,
        (e.eigenvalues[i].max(0.0), v(i)),
        (e.eigenvalues[j].max(0.0), v(j)),
    )
}

/// The thresholds of the PCA split-and-merge (eqs. 23-27), on eigenvalues in m².
#[derive(Clone, Copy, Debug)]
pub struct SplitMerge {
    /// T1: a cluster whose minor eigenvalue exceeds it is split along its principal axis
    /// (eqs. 23-24). Default 0.0004 m² (a 2 cm spread across the line).
    pub t1: f64,
    /// T2: above it, along its minor axis (eqs. 25-26). Default 0.01 m² (10 cm).
    pub t2: f64,
    /// T3: two clusters merge when the union's minor spread 2 √λ'2 is under T1 T3 (eq. 27, with
    /// T1 in m² and the spread in m as printed; see `merge`). Default 50.
    pub t3: f64,
    /// Fewest points a cluster is split into. Default 4.
    pub min_points: usize,
}

impl Default for SplitMerge {
    fn default() -> Self {
        SplitMerge {
            t1: 0.0004,
            t2: 0.01,
            t3: 50.0,
            min_points: 4,
        }
    }
}

/// Perpendicular distance of `p` from the line through `mu` along `e` (eq. 22's d).
fn off_axis(p: &[f64; 2], mu: &Vector2<f64>, e: &Vector2<f64>) -> f64 {
    let d = Vector2::new(p[0], p[1]) - mu;
    (d - e * d.dot(e)).norm()
}

/// Clusters `points` into line-like groups (eqs. 22-28); each cluster lists point indices.
pub fn split_merge(points: &[[f64; 2]], cfg: &SplitMerge) -> Vec<Vec<usize>> {
    let mut done: Vec<Vec<usize>> = Vec::new();
    let mut todo: Vec<Vec<usize>> = vec![(0..points.len()).collect()];
    let pts = |ix: &[usize]| ix.iter().map(|&i| points[i]).collect::<Vec<_>>();
    while let Some(c) = todo.pop() {
        if c.len() < 2 * cfg.min_points {
            done.push(c);
            continue;
        }
        let (mu, (l1, e1), (l2, e2)) = principal(&pts(&c));
        // Eqs. 23-26: two new centres a principal spread either side, along the major axis
        // when the minor spread is moderate, along the minor axis when it is large.
        let axis = if l2 > cfg.t2 {
            l2.sqrt() * e2
        } else if l2 > cfg.t1 {
            l1.sqrt() * e1
        } else {
            done.push(c);
            continue;
        };
        let centres = [mu + axis, mu - axis];
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for &i in &c {
            let p = Vector2::new(points[i][0], points[i][1]);
            if (p - centres[0]).norm() <= (p - centres[1]).norm() {
                a.push(i);
            } else {
                b.push(i);
            }
        }
        // Refine the halves as lines (eq. 22): each point to the nearer principal axis.
        for _ in 0..10 {
            if a.len() < 2 || b.len() < 2 {
                break;
            }
            let (pa, pb) = (principal(&pts(&a)), principal(&pts(&b)));
            let (mut na, mut nb) = (Vec::new(), Vec::new());
            for &i in &c {
                if off_axis(&points[i], &pa.0, &pa.1 .1) <= off_axis(&points[i], &pb.0, &pb.1 .1) {
                    na.push(i);
                } else {
                    nb.push(i);
                }
            }
            if na == a {
                break;
            }
            (a, b) = (na, nb);
        }
        if a.len() < cfg.min_points || b.len() < cfg.min_points {
            done.push(c);
        } else {
            todo.push(a);
            todo.push(b);
        }
    }
    merge(points, done, cfg)
}

/// Eqs. 27-28: clusters i, j merge when their centres are within 2 (√λ_i1 + √λ_j1) and the
/// union stays a line: 2 √λ'2 < T1 T3.
fn merge(points: &[[f64; 2]], mut cs: Vec<Vec<usize>>, cfg: &SplitMerge) -> Vec<Vec<usize>> {
    let pts = |ix: &[usize]| ix.iter().map(|&i| points[i]).collect::<Vec<_>>();
    loop {
        let mut merged = false;
        'pairs: for i in 0..cs.len() {
            for j in i + 1..cs.len() {
                let (pi, pj) = (principal(&pts(&cs[i])), principal(&pts(&cs[j])));
                let near = (pi.0 - pj.0).norm() < 2.0 * (pi.1 .0.sqrt() + pj.1 .0.sqrt());
                let union: Vec<usize> = cs[i].iter().chain(&cs[j]).copied().collect();
                let pu = principal(&pts(&union));
                if near && 2.0 * pu.2 .0.sqrt() < cfg.t1 * cfg.t3 {
                    cs[i] = union;
                    cs.remove(j);
                    merged = true;
                    break 'pairs;
                }
            }
        }
        if !merged {
            return cs;
        }
    }
}

/// A line of eq. 29: through (s_x, s_z) at slope `alpha` (radians from the x axis, in
/// (−π/2, π/2]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub s: [f64; 2],
    pub alpha: f64,
}

impl Line {
    /// Distance of `p` from the line.
    pub fn distance(&self, p: &[f64; 2]) -> f64 {
        let (sa, ca) = self.alpha.sin_cos();
        (sa * (p[0] - self.s[0]) - ca * (p[1] - self.s[1])).abs()
    }
}

/// The weighted least-squares line (eqs. 30-31) of `points` with weights `w`.
pub fn fit_line(points: &[[f64; 2]], w: &[f64]) -> Line {
    let sw: f64 = w.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let sx = points.iter().zip(w).map(|(p, w)| w * p[0]).sum::<f64>() / sw; // eq. 30
    let sz = points.iter().zip(w).map(|(p, w)| w * p[1]).sum::<f64>() / sw;
    let (mut num, mut den) = (0.0, 0.0);
    for (p, w) in points.iter().zip(w) {
        let (dx, dz) = (sx - p[0], sz - p[1]);
        num += -2.0 * w * dz * dx; // eq. 31
        den += w * (dz * dz - dx * dx);
    }
    // Eq. 31 gives the normal's angle; the line's direction is a right angle from it.
    let normal = 0.5 * num.atan2(den);
    let mut alpha = normal + std::f64::consts::FRAC_PI_2;
    if alpha > std::f64::consts::FRAC_PI_2 {
        alpha -= std::f64::consts::PI;
    }
    Line { s: [sx, sz], alpha }
}

/// RANSAC's settings (Section 3.3).
#[derive(Clone, Copy, Debug)]
pub struct Ransac {
    /// ε: largest distance of an inlier from the line, metres. Default 0.02.
    pub tolerance_m: f64,
    /// η: fewest inliers for a line to be adopted. Default 6.
    pub min_inliers: usize,
    /// S: stop when fewer points than this remain. Default 6.
    pub min_remaining: usize,
    /// Draws of two points per line. Default 200.
    pub draws: usize,
    /// Largest gap between neighbouring inliers along a line, metres: an adopted line keeps
    /// its longest run of inliers without a larger gap. Default 0.1.
    pub max_gap_m: f64,
}

impl Default for Ransac {
    fn default() -> Self {
        Ransac {
            tolerance_m: 0.02,
            min_inliers: 6,
            min_remaining: 6,
            draws: 200,
            max_gap_m: 0.1,
        }
    }
}

/// Lines by RANSAC with the weighted fit (Section 3.3): two points drawn, a line through them,
/// its inliers within ε; the best line over the draws is refitted on its inliers (eqs. 30-31)
/// and adopted when it has at least η; its inliers leave, and the search goes on until fewer
/// than S points remain or no line is found. Returns each line with its inliers' indices.
pub fn ransac_lines(
    points: &[[f64; 2]],
    w: &[f64],
    cfg: &Ransac,
    rng: &mut crate::rng::Rng,
) -> Vec<(Line, Vec<usize>)> {
    let mut left: Vec<usize> = (0..points.len()).collect();
    let mut lines = Vec::new();
    while left.len() >= cfg.min_remaining.max(2) {
        let mut best: Vec<usize> = Vec::new();
        for _ in 0..cfg.draws {
            let a = left[(rng.uniform() * left.len() as f64) as usize % left.len()];
            let b = left[(rng.uniform() * left.len() as f64) as usize % left.len()];
            if a == b {
                continue;
            }
            let line = fit_line(&[points[a], points[b]], &[1.0, 1.0]);
            let inliers: Vec<usize> = (left.iter().copied())
                .filter(|&i| line.distance(&points[i]) <= cfg.tolerance_m)
                .collect();
            if inliers.len() > best.len() {
                best = inliers;
            }
        }
        if best.len() < cfg.min_inliers {
            break;
        }
        let fit = |ids: &[usize]| {
            let (p, pw): (Vec<[f64; 2]>, Vec<f64>) = ids.iter().map(|&i| (points[i], w[i])).unzip();
            fit_line(&p, &pw)
        };
        // A line is one stretch of surface: points within ε of it but beyond a gap (a stray
        // echo on the line's extension, another object in line with it) are left for later
        // lines. Refitted when the run is shorter.
        let run = longest_run(points, &best, &fit(&best), cfg.max_gap_m);
        // A run too short is no line, only scattered points in a row: then all the best
        // line's inliers are set aside (at least η, so the search still ends within n / η
        // rounds) and the search goes on.
        let is_line = run.len() >= cfg.min_inliers;
        let taken: HashSet<usize> = (if is_line { &run } else { &best })
            .iter()
            .copied()
            .collect();
        left.retain(|i| !taken.contains(i));
        if is_line {
            lines.push((fit(&run), run));
        }
    }
    lines
}

/// The longest run of `ids` along `line` whose neighbours lie at most `gap` apart (in the
/// order of `ids` within the run).
fn longest_run(points: &[[f64; 2]], ids: &[usize], line: &Line, gap: f64) -> Vec<usize> {
    let (s, c) = line.alpha.sin_cos();
    let along = |i: usize| points[i][0] * c + points[i][1] * s;
    let mut sorted = ids.to_vec();
    sorted.sort_by(|&a, &b| along(a).total_cmp(&along(b)));
    let (mut best, mut start) = ((0, 0), 0);
    for k in 1..=sorted.len() {
        if k == sorted.len() || along(sorted[k]) - along(sorted[k - 1]) > gap {
            if k - start > best.1 - best.0 {
                best = (start, k);
            }
            start = k;
        }
    }
    let keep: HashSet<usize> = sorted[best.0..best.1].iter().copied().collect();
    ids.iter().copied().filter(|i| keep.contains(i)).collect()
}

/// Eq. 35 (with its cos² misprint resolved): the points of a front slope rotated by Δα in the
/// x-z plane about the critical point `c`.
pub fn correct_slope(points: &mut [[f64; 3]], c: [f64; 3], delta_alpha: f64) {
    let (s, co) = delta_alpha.sin_cos();
    let r = Matrix3::new(co, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, co);
    let c = Vector3::from(c);
    for p in points {
        let q = r * (Vector3::from(*p) - c) + c;
        *p = [q.x, q.y, q.z];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L-shaped profile: 40 points of seabed along x, then 25 of a vertical face.
    fn l_shape() -> Vec<[f64; 2]> {
        let mut p: Vec<[f64; 2]> = (0..40).map(|i| [i as f64 * 0.02, 0.0]).collect();
        p.extend((1..=25).map(|i| [0.8, i as f64 * 0.02]));
        p
    }

    #[test]
    fn an_l_shaped_profile_splits_into_two_lines() {
        let p = l_shape();
        let clusters = split_merge(&p, &SplitMerge::default());
        assert_eq!(clusters.len(), 2, "{clusters:?}");
        let mut slopes: Vec<f64> = clusters
            .iter()
            .map(|c| {
                let pts: Vec<[f64; 2]> = c.iter().map(|&i| p[i]).collect();
                fit_line(&pts, &vec![1.0; pts.len()])
                    .alpha
                    .to_degrees()
                    .abs()
            })
            .collect();
        slopes.sort_by(f64::total_cmp);
        assert!(
            slopes[0] < 2.0 && (slopes[1] - 90.0).abs() < 2.0,
            "{slopes:?}"
        );
        // And one straight line stays one cluster.
        let line: Vec<[f64; 2]> = (0..50)
            .map(|i| [i as f64 * 0.02, i as f64 * 0.01])
            .collect();
        assert_eq!(split_merge(&line, &SplitMerge::default()).len(), 1);
    }

    #[test]
    fn the_weighted_fit_gives_the_lines_slope_not_its_normal() {
        for deg in [-60.0f64, -10.0, 0.0, 30.0, 75.0] {
            let (s, c) = deg.to_radians().sin_cos();
            let p: Vec<[f64; 2]> = (0..20)
                .map(|i| [1.0 + c * i as f64 * 0.05, 2.0 + s * i as f64 * 0.05])
                .collect();
            let l = fit_line(&p, &[1.0; 20]);
            assert!(
                (l.alpha.to_degrees() - deg).abs() < 1e-6,
                "{deg}: {}",
                l.alpha.to_degrees()
            );
            assert!(p.iter().all(|q| l.distance(q) < 1e-9));
        }
        // Weights pull the centre (eq. 30).
        let l = fit_line(&[[0.0, 0.0], [1.0, 0.0]], &[3.0, 1.0]);
        assert!((l.s[0] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn ransac_finds_the_two_lines_of_the_l() {
        let p = l_shape();
        let mut rng = crate::rng::Rng::derive(1, 0);
        let lines = ransac_lines(&p, &vec![1.0; p.len()], &Ransac::default(), &mut rng);
        assert_eq!(lines.len(), 2, "{lines:?}");
        // The seabed first (the most inliers; the face's lowest point is within ε of it).
        assert!((40..=42).contains(&lines[0].1.len()), "{lines:?}");
        assert!(lines[0].0.alpha.abs() < 1f64.to_radians(), "{lines:?}");
        assert!((lines[1].0.alpha.abs() - std::f64::consts::FRAC_PI_2).abs() < 0.05);
    }

    /// A stray point on a face's extension, 0.6 m beyond its top, is within ε of its line
    /// but beyond the gap: it is no inlier, and the face's upper end stays its top.
    #[test]
    fn a_line_ends_at_a_gap() {
        let mut pts: Vec<[f64; 2]> = (0..20)
            .map(|k| [5.76 + 0.007 * k as f64, 0.01 * k as f64])
            .collect();
        pts.push([5.76 + 0.007 * 80.0, 0.8]);
        let mut rng = crate::rng::Rng::new(3);
        let lines = ransac_lines(&pts, &vec![1.0; pts.len()], &Ransac::default(), &mut rng);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert_eq!(lines[0].1.len(), 20);
        assert!(!lines[0].1.contains(&20));
        let wide = Ransac {
            max_gap_m: 1.0,
            ..Ransac::default()
        };
        let lines = ransac_lines(&pts, &vec![1.0; pts.len()], &wide, &mut rng);
        assert!(
            lines[0].1.contains(&20),
            "without the gap, the stray point is an inlier"
        );
    }

    /// A front slope of 50° (points from the critical point down and forward) rotated by
    /// Δα = α_est − ᾱ' = 90° − 50° (the paper's definition, for an upright face) stands
    /// upright, and keeps its length.
    #[test]
    fn a_known_slope_is_corrected_by_eq_35() {
        let c = [1.0, 0.0, 0.5];
        let a = 50f64.to_radians();
        let mut pts: Vec<[f64; 3]> = (1..=10)
            .map(|i| {
                let d = i as f64 * 0.05;
                [c[0] - d * a.cos(), 0.0, c[2] - d * a.sin()]
            })
            .collect();
        let before: Vec<f64> = pts
            .iter()
            .map(|p| ((p[0] - c[0]).powi(2) + (p[2] - c[2]).powi(2)).sqrt())
            .collect();
        correct_slope(&mut pts, c, (90f64 - 50.0).to_radians());
        for (p, d) in pts.iter().zip(&before) {
            assert!((p[0] - c[0]).abs() < 1e-9, "{p:?}");
            let len = ((p[0] - c[0]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
            assert!((len - d).abs() < 1e-9);
        }
    }
}
