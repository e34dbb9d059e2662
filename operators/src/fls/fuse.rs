//! Putting the FLS and PS local maps together (Sections 3.2 and 3.4 of the FLS + PS fusion
//! paper): submaps every 2 m of track, vertical sectional slices 0.08 m wide overlapping by
//! half, the critical point of an object's front line (eq. 32) and the shift and rotation that
//! bring the FLS slice onto the PS one (eqs. 33-34).
//!
//! Resolved here:
//! - Eq. 34, s'_j = R(s_j + Δp), rotates about the map's origin, which would move a slice far
//!   from the vehicle by the rotation's lever arm. The rotation is meant to level the FLS
//!   seabed onto the PS seabed where the slice is (Fig. 11): here R turns about the PS critical
//!   point, after the shift (s' = R(s + Δp − x_c,A) + x_c,A).
//! - Slices are along the across-track axis (y): the paper's FLS spans 96 beams across and its
//!   slices are "the combination of four transducers" wide (0.08 m at 2 m altitude), so each
//!   slice is an x-z profile at one y.

use nalgebra::{Matrix2, Vector2};

/// Which slices (start, end) in y a span [y0, y1] is cut into: `width` wide, each starting
/// half a width after the last (the paper: 0.08 m, half overlapping).
pub fn slices(y0: f64, y1: f64, width: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    if !(width > 0.0 && y1 > y0) {
        return out;
    }
    let mut a = y0;
    while a < y1 {
        out.push((a, a + width));
        a += width / 2.0;
        if out.len() > 100_000 {
            break;
        }
    }
    out
}

/// The submap a track position belongs to: submaps every `length` metres (2 m in the paper).
pub fn submap_of(along_m: f64, length: f64) -> i64 {
    (along_m / length).floor() as i64
}

/// Eq. 32: the critical point of a front line's inliers, the one farthest from their mean.
pub fn critical_point(inliers: &[[f64; 2]]) -> Option<[f64; 2]> {
    let n = inliers.len();
    if n == 0 {
        return None;
    }
    let m = inliers
        .iter()
        .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
    let m = [m[0] / n as f64, m[1] / n as f64];
    inliers.iter().copied().max_by(|a, b| {
        let d = |p: &[f64; 2]| (p[0] - m[0]).hypot(p[1] - m[1]);
        d(a).total_cmp(&d(b))
    })
}

/// Eqs. 33-34 (with the rotation's centre resolved, see the module docs): the FLS slice's
/// points moved so its critical point `c_d` lands on the PS one `c_a`, then turned by the
/// difference of the seabed slopes (`seabed_a` − `seabed_d`, radians) about it.
pub fn align(points: &mut [[f64; 2]], c_d: [f64; 2], c_a: [f64; 2], seabed_d: f64, seabed_a: f64) {
    let dp = Vector2::new(c_a[0] - c_d[0], c_a[1] - c_d[1]); // eq. 33
    let (s, c) = (seabed_a - seabed_d).sin_cos();
    let r = Matrix2::new(c, -s, s, c);
    let ca = Vector2::new(c_a[0], c_a[1]);
    for p in points {
        let q = r * (Vector2::new(p[0], p[1]) + dp - ca) + ca; // eq. 34
        *p = [q.x, q.y];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_overlap_by_half() {
        let s = slices(0.0, 0.2, 0.08);
        assert_eq!(s.len(), 5);
        assert!((s[1].0 - 0.04).abs() < 1e-12 && (s[1].1 - 0.12).abs() < 1e-12);
        assert!(s.last().unwrap().1 >= 0.2);
        assert!(slices(0.0, 0.0, 0.08).is_empty());
        assert_eq!(
            (
                submap_of(3.9, 2.0),
                submap_of(4.0, 2.0),
                submap_of(-0.1, 2.0)
            ),
            (1, 2, -1)
        );
    }

    /// A front line from the seabed up to the top: its critical point is an end (the top,
    /// for more points near the seabed); an FLS slice shifted and tilted lands on the PS one.
    #[test]
    fn the_critical_points_bring_the_slices_together() {
        let front: Vec<[f64; 2]> = (0..10)
            .map(|i| [1.0 + 0.01 * i as f64, 0.05 * i as f64])
            .chain([[1.0, 0.0]; 5])
            .collect();
        assert_eq!(critical_point(&front), Some([1.09, 0.45]));
        assert_eq!(critical_point(&[]), None);
        let truth = [[2.0, 0.0], [2.0, 0.3], [1.5, 0.0]];
        // The FLS saw it 0.2 m farther and with its seabed tilted by 2°.
        let tilt = 2f64.to_radians();
        let mut seen: Vec<[f64; 2]> = truth
            .iter()
            .map(|p| {
                let (dx, dz) = (p[0] - 2.0, p[1]);
                [
                    2.2 + dx * tilt.cos() - dz * tilt.sin(),
                    dx * tilt.sin() + dz * tilt.cos(),
                ]
            })
            .collect();
        align(&mut seen, [2.2, 0.0], [2.0, 0.0], tilt, 0.0);
        for (p, q) in seen.iter().zip(&truth) {
            assert!(
                (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12,
                "{p:?} vs {q:?}"
            );
        }
    }
}
