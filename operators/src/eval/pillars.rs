//! The measures of *Underwater feature extraction and pillar mapping*, Section VI-B/C, on a
//! pillar map against the simulator's truth:
//! - Table IV: per mapped pillar the hits, their RMS about the estimated centre and the 95 %
//!   confidence ellipse of the hits (semi-axes √(5.991·λ) of their covariance, major and minor:
//!   the paper's "Ellipse x / y" do not say which axes; ours are the principal ones); the
//!   averages weighted by hits (eq. 46), the hit count's plain mean (Table IV's 149.78 is one).
//! - Against the truth, which the paper did not have: each confirmed pillar paired one to one
//!   with a true pillar within `match_m`, the centre error of each, and their hit-weighted RMS
//!   (eq. 46's weights); true pillars not mapped and mapped pillars with no true one.
//! - Table VI: the least-squares fit of the pier's grid pillars to a regular rectangular grid
//!   of five parameters (origin, spacing along and width across, the angle to due east),
//!   with the width, the RMS of all hits about their fitted grid centres, and the linearity
//!   (the hit-weighted RMS of the centres' distances from their row's fitted line). The grid
//!   places come from the truth (the paper assigned them by eye), and the USBL pole, off the
//!   grid, is left out as the paper does.

use crate::msg::{PierTruth, PillarMap};
use crate::slam::pillar_map::assign;
use nalgebra::{DMatrix, DVector, Matrix2, SymmetricEigen};
use serde::Serialize;

/// One row of Table IV, with its truth.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PillarRow {
    pub north_m: f64,
    pub east_m: f64,
    pub hits: usize,
    pub rms_m: f64,
    pub ellipse_major_m: f64,
    pub ellipse_minor_m: f64,
    /// Index of the true pillar it is paired with, and the centre's distance from it.
    pub truth: Option<usize>,
    pub error_m: Option<f64>,
}

/// Table VI's fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridFit {
    pub pillars: usize,
    pub width_m: f64,
    pub spacing_m: f64,
    pub angle_deg: f64,
    pub rms_m: f64,
    pub linearity_m: f64,
}

/// Everything `eval.pillars` reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PillarReport {
    pub rows: Vec<PillarRow>,
    pub mean_hits: f64,
    /// Eq. 46 averages.
    pub rms_m: f64,
    pub ellipse_major_m: f64,
    pub ellipse_minor_m: f64,
    pub true_pillars: usize,
    pub mapped_true: usize,
    pub false_pillars: usize,
    /// Hit-weighted RMS of the paired centres' errors against the truth.
    pub centre_error_m: f64,
    pub grid: Option<GridFit>,
    pub aligned_scans: u64,
    pub unaligned_scans: u64,
}

fn stats(hits: &[[f64; 2]]) -> ([f64; 2], f64, f64, f64) {
    let n = hits.len().max(1) as f64;
    let m = hits
        .iter()
        .fold([0.0, 0.0], |a, h| [a[0] + h[0] / n, a[1] + h[1] / n]);
    let mut c = Matrix2::<f64>::zeros();
    for h in hits {
        let d = nalgebra::Vector2::new(h[0] - m[0], h[1] - m[1]);
        c += d * d.transpose() / n;
    }
    let rms = c.trace().sqrt();
    let e = SymmetricEigen::new(c).eigenvalues;
    let (hi, lo) = (e[0].max(e[1]).max(0.0), e[0].min(e[1]).max(0.0));
    // χ²(2) at 95 %.
    (m, rms, (5.991 * hi).sqrt(), (5.991 * lo).sqrt())
}

/// Table IV and the comparison with the truth for the map's pillars that are fixed or at
/// `min_intensity` or above (what the map aligns to), with `min_hits` or more.
pub fn evaluate(
    map: &PillarMap,
    truth: &PierTruth,
    min_hits: usize,
    min_intensity: f64,
    match_m: f64,
) -> PillarReport {
    let kept: Vec<_> = map
        .pillars
        .iter()
        .filter(|p| (p.fixed || p.intensity >= min_intensity) && p.hits.len() >= min_hits)
        .collect();
    let cost: Vec<Vec<f64>> = kept
        .iter()
        .map(|p| {
            truth
                .pillars
                .iter()
                .map(|t| ((p.north_m - t.north_m).powi(2) + (p.east_m - t.east_m).powi(2)).sqrt())
                .collect()
        })
        .collect();
    let pairs = assign(&cost, match_m);
    let mut rows: Vec<PillarRow> = kept
        .iter()
        .map(|p| {
            let (_, rms, major, minor) = stats(&p.hits);
            PillarRow {
                north_m: p.north_m,
                east_m: p.east_m,
                hits: p.hits.len(),
                rms_m: rms,
                ellipse_major_m: major,
                ellipse_minor_m: minor,
                truth: None,
                error_m: None,
            }
        })
        .collect();
    for &(i, j) in &pairs {
        rows[i].truth = Some(j);
        rows[i].error_m = Some(cost[i][j]);
    }
    let total: f64 = rows.iter().map(|r| r.hits as f64).sum::<f64>().max(1.0);
    let avg =
        |f: &dyn Fn(&PillarRow) -> f64| rows.iter().map(|r| r.hits as f64 / total * f(r)).sum();
    let paired_hits: f64 = rows
        .iter()
        .filter(|r| r.error_m.is_some())
        .map(|r| r.hits as f64)
        .sum();
    let centre_error = (rows
        .iter()
        .filter_map(|r| r.error_m.map(|e| r.hits as f64 * e * e))
        .sum::<f64>()
        / paired_hits.max(1.0))
    .sqrt();
    PillarReport {
        mean_hits: total / rows.len().max(1) as f64,
        rms_m: avg(&|r| r.rms_m),
        ellipse_major_m: avg(&|r| r.ellipse_major_m),
        ellipse_minor_m: avg(&|r| r.ellipse_minor_m),
        true_pillars: truth.pillars.len(),
        mapped_true: pairs.len(),
        false_pillars: rows.len() - pairs.len(),
        centre_error_m: centre_error,
        grid: grid_fit(
            map,
            truth,
            &rows,
            &kept.iter().map(|p| p.hits.clone()).collect::<Vec<_>>(),
        ),
        aligned_scans: map.aligned,
        unaligned_scans: map.unaligned,
        rows,
    }
}

/// Least squares of the grid for a fixed angle: (origin n, origin e, spacing, width) and the
/// sum of squared residuals.
fn grid_at(angle: f64, places: &[([u32; 2], [f64; 2])]) -> Option<([f64; 4], f64)> {
    let (u, v) = ([angle.sin(), angle.cos()], [angle.cos(), -angle.sin()]);
    let n = places.len();
    let mut a = DMatrix::<f64>::zeros(2 * n, 4);
    let mut b = DVector::<f64>::zeros(2 * n);
    for (k, ([i, j], c)) in places.iter().enumerate() {
        for d in 0..2 {
            a[(2 * k + d, d)] = 1.0;
            a[(2 * k + d, 2)] = *i as f64 * u[d];
            a[(2 * k + d, 3)] = *j as f64 * v[d];
            b[2 * k + d] = c[d];
        }
    }
    let x = a.clone().svd(true, true).solve(&b, 1e-12).ok()?;
    let r = (a * &x - b).norm_squared();
    Some(([x[0], x[1], x[2], x[3]], r))
}

/// Table VI: the five-parameter grid fit of the paired grid pillars.
fn grid_fit(
    map: &PillarMap,
    truth: &PierTruth,
    rows: &[PillarRow],
    hits: &[Vec<[f64; 2]>],
) -> Option<GridFit> {
    let _ = map;
    let mut places = Vec::new();
    let mut own = Vec::new();
    for (k, r) in rows.iter().enumerate() {
        if let Some(g) = r.truth.and_then(|t| truth.pillars[t].grid) {
            places.push((g, [r.north_m, r.east_m]));
            own.push(k);
        }
    }
    let distinct = |d: usize| {
        let mut v: Vec<u32> = places.iter().map(|p| p.0[d]).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    if places.len() < 3 || distinct(0) < 2 || distinct(1) < 2 {
        return None;
    }
    // The angle: a 0.25° scan of the half circle, then a golden-section refinement.
    let cost = |a: f64| grid_at(a, &places).map_or(f64::INFINITY, |g| g.1);
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..720 {
        let a = (-90.0 + 0.25 * k as f64).to_radians();
        let c = cost(a);
        if c < best.0 {
            best = (c, a);
        }
    }
    let (mut lo, mut hi) = (best.1 - 0.25f64.to_radians(), best.1 + 0.25f64.to_radians());
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if cost(x1) < cost(x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    let angle = 0.5 * (lo + hi);
    let (p, _) = grid_at(angle, &places)?;
    let (u, v) = ([angle.sin(), angle.cos()], [angle.cos(), -angle.sin()]);
    let centre = |[i, j]: [u32; 2]| {
        [
            p[0] + i as f64 * p[2] * u[0] + j as f64 * p[3] * v[0],
            p[1] + i as f64 * p[2] * u[1] + j as f64 * p[3] * v[1],
        ]
    };
    let (mut sq, mut count, mut lin, mut weight) = (0.0, 0.0f64, 0.0, 0.0f64);
    for (&(g, c), &k) in places.iter().zip(&own) {
        let gc = centre(g);
        for h in &hits[k] {
            sq += (h[0] - gc[0]).powi(2) + (h[1] - gc[1]).powi(2);
            count += 1.0;
        }
        // Distance across the pier from the row's line through the fitted centres.
        let off = (c[0] - gc[0]) * v[0] + (c[1] - gc[1]) * v[1];
        let w = hits[k].len() as f64;
        lin += w * off * off;
        weight += w;
    }
    Some(GridFit {
        pillars: places.len(),
        width_m: p[3].abs(),
        spacing_m: p[2].abs(),
        angle_deg: angle.to_degrees(),
        rms_m: (sq / count.max(1.0)).sqrt(),
        linearity_m: (lin / weight.max(1.0)).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{MappedPillar, PillarTruth};
    use sonarflow_runtime::Timestamp;

    #[test]
    fn a_map_on_the_true_grid_fits_it_exactly_and_an_offset_pillar_shows_in_linearity() {
        let layout = crate::sim::pier::Layout::b(0.2);
        let (_, pillars) = crate::sim::pier::scene(&layout);
        let truth = PierTruth {
            time: Timestamp(0),
            pillars: pillars
                .iter()
                .map(|p| PillarTruth {
                    north_m: p.pillar.center[0],
                    east_m: p.pillar.center[1],
                    radius_m: 0.2,
                    grid: p.grid,
                })
                .collect(),
            walls: Vec::new(),
        };
        let mut map = PillarMap {
            time: Timestamp(0),
            pillars: truth
                .pillars
                .iter()
                .map(|t| MappedPillar {
                    north_m: t.north_m,
                    east_m: t.east_m,
                    intensity: 1.0,
                    fixed: true,
                    hits: vec![[t.north_m + 0.1, t.east_m], [t.north_m - 0.1, t.east_m]],
                })
                .collect(),
            aligned: 0,
            unaligned: 0,
        };
        let r = evaluate(&map, &truth, 1, 0.5, 1.0);
        assert_eq!((r.mapped_true, r.false_pillars), (9, 0));
        assert!(r.centre_error_m < 1e-9);
        // Two hits ±0.1 m: RMS 0.1, the ellipse's major semi-axis √5.991 · 0.1.
        assert!((r.rms_m - 0.1).abs() < 1e-9);
        assert!((r.ellipse_major_m - 5.991f64.sqrt() * 0.1).abs() < 1e-9);
        let g = r.grid.clone().unwrap();
        assert_eq!(g.pillars, 8);
        assert!(
            (g.width_m - 2.0).abs() < 1e-6 && (g.spacing_m - 7.5).abs() < 1e-6,
            "{g:?}"
        );
        assert!(
            (g.angle_deg - 12.0).abs() < 1e-3 && g.linearity_m < 1e-6,
            "{g:?}"
        );
        // One pillar 0.3 m off its row: linearity grows, the pole does not count.
        map.pillars[2].north_m += 0.3;
        let g2 = evaluate(&map, &truth, 1, 0.5, 1.0).grid.unwrap();
        assert!(g2.linearity_m > 0.05, "{g2:?}");
    }
}
