//! How a reconstructed object is measured against the truth (Section 3.6 of the fusion
//! paper): its points are cropped from the cloud, then height, width, front slope, depth and
//! the volume of eq. 37 are measured, and the projections compared by IoU (eq. 39).
//!
//! Choices (the paper does not say how it measured its point clouds):
//! - The crop: points within the object's plan bounds widened by `FRONT_M` in front (a front
//!   slope reaches up to h / tan α ahead), `BACK_M` behind and `SIDE_M` to the sides, and
//!   higher than `SEABED_M` above the seabed.
//! - Height: the 95th percentile of the crop's heights (robust to a stray point); width: the
//!   spread across of the points (2nd to 98th percentile).
//! - Front slope: the frontmost point of each of eight height bands from 15 % to 85 % of the
//!   height, among the points within a quarter width of the object's centre line, fitted with
//!   eq. 30-31; the angle from the seabed, 90° upright, more than 90° overhanging. A band's
//!   front point must have `NEIGHBOURS` others within `NEIGHBOUR_M`: one speckle point
//!   0.65 m ahead of the panel in one band once read its 35° slope as 1° (and eq. 37's
//!   volume, which divides by tan α, as 44 times the truth).
//! - The true volume is the solid's (`Shape::volume`): eq. 37 models the volume of the
//!   generated point cloud, the object is measured against what it is. For the blocks the
//!   two agree; eq. 37 on the truth's own height, width, depth and slope (`volume_error_eq37`,
//!   also reported) is the box around a cylinder or a sphere and a constant-width wedge for
//!   the panel, whose width halves from its foot to its top (eq. 37 is 50 % above it).
//! - Slope and volume errors are relative: |measured − true| / true. That is how the paper's
//!   Table 4 reads: its single-sonar slope errors are Table 1's measured slopes against an
//!   upright face ((90° − 35.74°) / 90° = 0.6029 for experiment 1, (90° − 51°) / 90° ≈ 0.43
//!   for experiment 2, (90° − 48.23°) / 90° ≈ 0.46 for experiment 3).
//! - IoU: cells of `CELL_M`. From above, the cells holding a point, closed by `CLOSE` cells
//!   (a dilation, then an erosion) to fill the gaps between beams; from the side, each column
//!   filled from the seabed up to its highest point (the surface the points describe).

use super::errors::{iou, volume};
use super::lines::fit_line;
use crate::msg::{ObjectTruth, Shape};
use serde::Serialize;

pub const FRONT_M: f64 = 1.0;
pub const BACK_M: f64 = 0.3;
pub const SIDE_M: f64 = 0.1;
pub const SEABED_M: f64 = 0.05;
pub const CELL_M: f64 = 0.02;
/// A front point needs `NEIGHBOURS` other points within `NEIGHBOUR_M` (the FLS's points lie
/// about 2 cm apart across and along a face).
pub const NEIGHBOUR_M: f64 = 0.03;
pub const NEIGHBOURS: usize = 2;
pub const CLOSE: usize = 2;

/// One object's measures from one cloud.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measured {
    pub points: usize,
    pub height_m: f64,
    pub width_m: f64,
    pub depth_m: f64,
    pub slope_deg: Option<f64>,
    pub volume_m3: f64,
    pub height_error: f64,
    pub width_error: f64,
    pub slope_error: Option<f64>,
    /// Against the solid's volume.
    pub volume_error: f64,
    /// Against eq. 37 on the truth's height, width, depth and front slope.
    pub volume_error_eq37: f64,
    pub iou_bottom: f64,
    pub iou_lateral: f64,
}

/// The points of `cloud` that belong to the object `o` (see the module docs).
pub fn crop(cloud: &[[f64; 3]], o: &Shape) -> Vec<[f64; 3]> {
    let b = o.bounds();
    cloud
        .iter()
        .filter(|p| {
            p[0] >= b[0] - FRONT_M
                && p[0] <= b[1] + BACK_M
                && p[1] >= b[2] - SIDE_M
                && p[1] <= b[3] + SIDE_M
                && p[2] > SEABED_M
        })
        .copied()
        .collect()
}

/// The `q` quantile of `v` (sorted in place): the element at the rounded rank; 0 when empty.
pub(super) fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The front slope of an object's points, degrees from the seabed.
pub fn front_slope(points: &[[f64; 3]], height: f64, centre_y: f64, width: f64) -> Option<f64> {
    let mut band: Vec<&[f64; 3]> = points
        .iter()
        .filter(|p| (p[1] - centre_y).abs() <= width / 4.0)
        .collect();
    band.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut front = Vec::new();
    for k in 0..8 {
        let lo = height * (0.15 + 0.7 * k as f64 / 8.0);
        let hi = height * (0.15 + 0.7 * (k + 1) as f64 / 8.0);
        let first = (0..band.len())
            .find(|&i| band[i][2] >= lo && band[i][2] < hi && has_neighbours(&band, i))
            .map(|i| band[i]);
        if let Some(p) = first {
            front.push([p[0], p[2]]);
        }
    }
    if front.len() < 3 {
        return None;
    }
    let a = fit_line(&front, &vec![1.0; front.len()]).alpha.to_degrees();
    Some(if a < 0.0 { 180.0 + a } else { a })
}

/// Whether `band[i]` (`band` sorted by x) has at least `NEIGHBOURS` others within
/// `NEIGHBOUR_M` of it: a lone speckle point ahead of a face is not the face.
fn has_neighbours(band: &[&[f64; 3]], i: usize) -> bool {
    let p = band[i];
    let near = |q: &[f64; 3]| {
        (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
            <= NEIGHBOUR_M * NEIGHBOUR_M
    };
    // Only points within NEIGHBOUR_M in x can be near: scan out from i both ways.
    let ahead = (0..i)
        .rev()
        .take_while(|&j| p[0] - band[j][0] <= NEIGHBOUR_M);
    let behind = (i + 1..band.len()).take_while(|&j| band[j][0] - p[0] <= NEIGHBOUR_M);
    (ahead.chain(behind))
        .filter(|&j| near(band[j]))
        .nth(NEIGHBOURS - 1)
        .is_some()
}

/// A grid of `CELL_M` cells over [x0, x1) × [v0, v1).
struct Grid {
    x0: f64,
    v0: f64,
    nx: usize,
    nv: usize,
}

impl Grid {
    fn new(x: (f64, f64), v: (f64, f64)) -> Grid {
        let n = |a: f64, b: f64| (((b - a) / CELL_M).ceil().max(1.0) as usize).min(4000);
        Grid {
            x0: x.0,
            v0: v.0,
            nx: n(x.0, x.1),
            nv: n(v.0, v.1),
        }
    }
    fn centre(&self, i: usize, j: usize) -> (f64, f64) {
        (
            self.x0 + (i as f64 + 0.5) * CELL_M,
            self.v0 + (j as f64 + 0.5) * CELL_M,
        )
    }
    fn cell(&self, x: f64, v: f64) -> Option<(usize, usize)> {
        let (i, j) = ((x - self.x0) / CELL_M, (v - self.v0) / CELL_M);
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.nv)
            .then_some((i as usize, j as usize))
    }
    fn truth(&self, f: impl Fn(f64, f64) -> bool) -> Vec<bool> {
        (0..self.nv)
            .flat_map(|j| (0..self.nx).map(move |i| (i, j)))
            .map(|(i, j)| {
                let (x, v) = self.centre(i, j);
                f(x, v)
            })
            .collect()
    }
    /// Dilation (grow) or erosion (shrink) by `r` cells (a square neighbourhood).
    fn morph(&self, g: &[bool], r: usize, grow: bool) -> Vec<bool> {
        let r = r as isize;
        let mut out = vec![false; g.len()];
        for j in 0..self.nv as isize {
            for i in 0..self.nx as isize {
                let mut any = !grow;
                'n: for dj in -r..=r {
                    for di in -r..=r {
                        let (a, b) = (i + di, j + dj);
                        let inside =
                            a >= 0 && b >= 0 && a < self.nx as isize && b < self.nv as isize;
                        let v = inside && g[(b * self.nx as isize + a) as usize];
                        if grow && v || !grow && !v {
                            any = grow;
                            break 'n;
                        }
                    }
                }
                out[(j * self.nx as isize + i) as usize] = any;
            }
        }
        out
    }
}

/// IoU from above and from the side of an object's points against its shape (eq. 39).
pub fn ious(points: &[[f64; 3]], s: &Shape) -> (f64, f64) {
    let b = s.bounds();
    let x = (b[0] - FRONT_M, b[1] + BACK_M);
    let top = Grid::new(x, (b[2] - SIDE_M, b[3] + SIDE_M));
    let mut g = vec![false; top.nx * top.nv];
    for p in points {
        if let Some((i, j)) = top.cell(p[0], p[1]) {
            g[j * top.nx + i] = true;
        }
    }
    let g = top.morph(&top.morph(&g, CLOSE, true), CLOSE, false);
    let bottom = iou(&g, &top.truth(|x, y| s.covers_xy(x, y))).unwrap_or(0.0);
    let side = Grid::new(x, (0.0, b[4] * 2.0 + 0.2));
    let mut highest = vec![f64::NEG_INFINITY; side.nx];
    for p in points {
        if let Some((i, _)) = side.cell(p[0], 0.0) {
            highest[i] = highest[i].max(p[2]);
        }
    }
    let filled = side.truth(|x, z| side.cell(x, 0.0).is_some_and(|(i, _)| z <= highest[i]));
    let lateral = iou(&filled, &side.truth(|x, z| s.covers_xz(x, z))).unwrap_or(0.0);
    (bottom, lateral)
}

/// Every measure of one object from one cloud.
pub fn measure(cloud: &[[f64; 3]], o: &ObjectTruth) -> Measured {
    let pts = crop(cloud, &o.shape);
    let mut z: Vec<f64> = pts.iter().map(|p| p[2]).collect();
    let mut y: Vec<f64> = pts.iter().map(|p| p[1]).collect();
    let height = percentile(&mut z, 0.95);
    let width = percentile(&mut y, 0.98) - percentile(&mut y, 0.02);
    let b = o.shape.bounds();
    let slope = front_slope(&pts, height, (b[2] + b[3]) / 2.0, o.width_m);
    let mut top: Vec<f64> = (pts.iter().filter(|p| p[2] > 0.8 * height))
        .map(|p| p[0])
        .collect();
    let depth = percentile(&mut top, 0.98) - percentile(&mut top, 0.02);
    let alpha = slope.unwrap_or(90.0).to_radians();
    let v = volume(height, width, depth, alpha); // eq. 37
    let v_eq37 = volume(o.height_m, o.width_m, o.depth_m, o.slope_deg.to_radians());
    let (iou_bottom, iou_lateral) = ious(&pts, &o.shape);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-9);
    Measured {
        points: pts.len(),
        height_m: height,
        width_m: width,
        depth_m: depth,
        slope_deg: slope,
        volume_m3: v,
        height_error: rel(height, o.height_m),
        width_error: rel(width, o.width_m),
        slope_error: slope.map(|s| rel(s, o.slope_deg)),
        volume_error: rel(v, o.shape.volume()),
        volume_error_eq37: rel(v, v_eq37),
        iou_bottom,
        iou_lateral,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block() -> ObjectTruth {
        ObjectTruth {
            name: "block".into(),
            shape: Shape::Block {
                centre: [5.0, 0.0],
                size_m: [0.4, 0.4, 0.3],
            },
            height_m: 0.3,
            width_m: 0.4,
            depth_m: 0.4,
            slope_deg: 90.0,
        }
    }

    /// The block's surface sampled exactly (its front face and its top) measures as the
    /// block: no errors, IoUs near 1.
    #[test]
    fn an_exact_surface_measures_as_the_truth() {
        let mut pts = Vec::new();
        // Points at cell centres (points on the cells' edges fall either side by rounding).
        for iy in 0..20 {
            let y = -0.19 + iy as f64 * 0.02;
            for k in 0..=15 {
                pts.push([4.81, y, k as f64 * 0.02]);
            }
            for ix in 0..20 {
                pts.push([4.81 + ix as f64 * 0.02, y, 0.3]);
            }
        }
        let m = measure(&pts, &block());
        // The points span 0.38 m across (cell centres): 5 % narrow.
        assert!(m.height_error < 0.01 && m.width_error < 0.06, "{m:?}");
        assert!(m.slope_error.unwrap() < 0.01, "{m:?}");
        assert!(m.volume_error < 0.11, "{m:?}");
        assert!(m.iou_bottom > 0.85 && m.iou_lateral > 0.85, "{m:?}");
    }

    /// A lone point ahead of the face, in one height band, is not the front: the slope is
    /// the face's.
    #[test]
    fn a_stray_point_ahead_does_not_bend_the_front() {
        let face = |pts: &mut Vec<[f64; 3]>| {
            for iy in 0..20 {
                let y = -0.19 + iy as f64 * 0.02;
                for k in 0..=15 {
                    let z = k as f64 * 0.02;
                    pts.push([4.81 - (0.3 - z), y, z]);
                }
            }
        };
        let mut pts = Vec::new();
        face(&mut pts);
        let clean = front_slope(&pts, 0.3, 0.0, 0.4).unwrap();
        pts.push([4.0, 0.0, 0.2]);
        let stray = front_slope(&pts, 0.3, 0.0, 0.4).unwrap();
        assert!((clean - 45.0).abs() < 1.0, "{clean}");
        assert_eq!(stray, clean);
    }

    /// The same block with a 45° front slope in front of it: the slope is measured, and the
    /// lateral IoU drops.
    #[test]
    fn a_front_slope_is_measured_and_costs_iou() {
        let mut pts = Vec::new();
        for iy in 0..20 {
            let y = -0.19 + iy as f64 * 0.02;
            for k in 0..=15 {
                let z = k as f64 * 0.02;
                pts.push([4.81 - (0.3 - z), y, z]);
            }
            for ix in 0..20 {
                pts.push([4.81 + ix as f64 * 0.02, y, 0.3]);
            }
        }
        let m = measure(&pts, &block());
        assert!((m.slope_deg.unwrap() - 45.0).abs() < 2.0, "{m:?}");
        assert!((m.slope_error.unwrap() - 0.5).abs() < 0.03, "{m:?}");
        assert!(m.iou_lateral < 0.75, "{m:?}");
        let exact = {
            let mut e = pts.clone();
            e.retain(|p| p[0] >= 4.81);
            measure(&e, &block())
        };
        assert!(
            exact.iou_lateral > m.iou_lateral + 0.1,
            "{exact:?} vs {m:?}"
        );
    }
}
