//! The error measures of the FLS + PS fusion paper (Section 3.6): the simplified volume of a
//! reconstructed object (eq. 37) and its error (eq. 38), the intersection over union of
//! projected areas (eq. 39), and how the paper's "improved by X %" figures are made.
//!
//! Resolved here:
//! - Eq. 38, the differential of eq. 37 (V = h² w / (2 tan α) + d w h), drops the depth d from
//!   two terms and the sign of the third: ∂V/∂h = h w / tan α + d w, ∂V/∂w = h² / (2 tan α) + d h,
//!   ∂V/∂α = −h² w (tan² α + 1) / (2 tan² α). [`volume_error`] uses the derivatives and adds the
//!   terms' magnitudes (a bound on |ΔV|).
//! - The paper's improvements (Section 4.2) are mean differences in the measure's own units
//!   ("IOU better by 18.5 %" is a mean gain of 0.185 IoU points, not a relative change), and
//!   for the wood panel and the container, which were in two of the three experiments, the IoU
//!   means divide their four differences by six (6.8 % and 13.5 %; by four they would be
//!   10.2 % and 20.4 %). [`mean_gain`] computes either; the tests reproduce the printed values.

/// Eq. 37: the volume of an object of height `h`, width `w` and depth `d` (metres) whose front
/// is a slope at `alpha` (radians).
pub fn volume(h: f64, w: f64, d: f64, alpha: f64) -> f64 {
    h * h * w / (2.0 * alpha.tan()) + d * w * h
}

/// Eq. 38 (corrected, see the module docs): a bound on the volume's error from errors in the
/// height, width and slope.
pub fn volume_error(h: f64, w: f64, d: f64, alpha: f64, dh: f64, dw: f64, dalpha: f64) -> f64 {
    let t = alpha.tan();
    let dv_dh = h * w / t + d * w;
    let dv_dw = h * h / (2.0 * t) + d * h;
    let dv_da = -h * h * w * (t * t + 1.0) / (2.0 * t * t);
    (dv_dh * dh).abs() + (dv_dw * dw).abs() + (dv_da * dalpha).abs()
}

/// Eq. 39: the intersection over union of two occupancy grids of the same shape (a projected
/// point cloud and the ground truth); None when both are empty or the shapes differ.
pub fn iou(a: &[bool], b: &[bool]) -> Option<f64> {
    if a.len() != b.len() {
        return None;
    }
    let inter = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let union = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    (union > 0).then(|| inter as f64 / union as f64)
}

/// The cells of a `nx` × `ny` grid of `cell` metres from `origin` that hold a point (a point
/// cloud projected on a plane, for eq. 39); points outside are left out.
pub fn occupancy(
    points: &[[f64; 2]],
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
) -> Vec<bool> {
    let mut g = vec![false; nx * ny];
    for p in points {
        let (i, j) = ((p[0] - origin[0]) / cell, (p[1] - origin[1]) / cell);
        if i >= 0.0 && j >= 0.0 && (i as usize) < nx && (j as usize) < ny {
            g[j as usize * nx + i as usize] = true;
        }
    }
    g
}

/// The mean gain of `proposed` over `single` (single − proposed for errors, proposed − single
/// for scores: pass `higher_is_better`), over the pairs present, divided by `slots` when given
/// (the paper's way for objects missing from some experiments) or by the pairs present.
pub fn mean_gain(pairs: &[(f64, f64)], higher_is_better: bool, slots: Option<usize>) -> f64 {
    let sum: f64 = pairs
        .iter()
        .map(|&(single, proposed)| {
            if higher_is_better {
                proposed - single
            } else {
                single - proposed
            }
        })
        .sum();
    sum / slots.unwrap_or(pairs.len()).max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 6 (IoU, bottom then lateral, per experiment present): (single, proposed).
    const BRICK: [(f64, f64); 6] = [
        (0.2912, 0.6087),
        (0.3560, 0.5876),
        (0.2597, 0.4160),
        (0.3575, 0.4943),
        (0.4892, 0.6259),
        (0.4683, 0.6017),
    ];
    const PANEL: [(f64, f64); 4] = [
        (0.6062, 0.6697),
        (0.6381, 0.6206),
        (0.5740, 0.7420),
        (0.5146, 0.7083),
    ];
    const CONTAINER: [(f64, f64); 4] = [
        (0.3965, 0.6361),
        (0.4995, 0.7408),
        (0.4610, 0.6029),
        (0.5117, 0.7066),
    ];

    #[test]
    fn the_papers_iou_gains_are_mean_differences_some_over_six_slots() {
        assert!((mean_gain(&BRICK, true, None) - 0.185).abs() < 0.0005);
        // The wood panel and the container: four values over six slots gives the printed
        // 6.8 % and 13.5 % (13.6 here: the paper's rounding); over four, 10.2 % and 20.4 %.
        assert!((mean_gain(&PANEL, true, Some(6)) - 0.068).abs() < 0.0005);
        assert!((mean_gain(&CONTAINER, true, Some(6)) - 0.135).abs() < 0.0015);
        assert!((mean_gain(&PANEL, true, None) - 0.102).abs() < 0.0005);
        assert!((mean_gain(&CONTAINER, true, None) - 0.204).abs() < 0.0005);
    }

    /// Table 4's slope-error gains (brick 32.9 %, wood panel 1.5 %) are mean differences over
    /// the experiments present.
    #[test]
    fn the_papers_slope_gains_are_mean_differences() {
        let brick = [(0.6029, 0.2049), (0.4298, 0.1172), (0.4599, 0.1827)];
        assert!((mean_gain(&brick, false, None) - 0.329).abs() < 0.0005);
        let panel = [(0.0790, 0.0351), (0.0975, 0.1109)];
        assert!((mean_gain(&panel, false, None) - 0.015).abs() < 0.0005);
    }

    #[test]
    fn eq_38_is_the_differential_of_eq_37() {
        let (h, w, d, a) = (0.3, 0.4, 0.5, 50f64.to_radians());
        let e = 1e-7;
        let v = volume(h, w, d, a);
        for (dh, dw, da) in [(e, 0.0, 0.0), (0.0, e, 0.0), (0.0, 0.0, e)] {
            let numeric = (volume(h + dh, w + dw, d, a + da) - v).abs();
            let bound = volume_error(h, w, d, a, dh, dw, da);
            assert!((numeric - bound).abs() < 1e-12, "{numeric} vs {bound}");
        }
    }

    #[test]
    fn iou_of_projections() {
        let a = occupancy(&[[0.05, 0.05], [0.15, 0.05]], [0.0, 0.0], 0.1, 4, 4);
        let b = occupancy(
            &[[0.15, 0.05], [0.25, 0.05], [9.0, 9.0]],
            [0.0, 0.0],
            0.1,
            4,
            4,
        );
        assert_eq!(iou(&a, &b), Some(1.0 / 3.0));
        assert_eq!(iou(&[false; 4], &[false; 4]), None);
        assert_eq!(iou(&a, &[true]), None);
    }
}
