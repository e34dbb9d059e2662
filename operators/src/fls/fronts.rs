//! How `fuse.fls_ps` finds an object's front in each sonar's map (Section 3.4 describes the
//! step in prose: "the slope of the object [is estimated] from the local map of the PS using
//! the same method", line extraction after clustering).
//!
//! Resolved here:
//! - **A line's slope as a front's.** Eq. 31 gives angles in (−90°, 90°], so a face fitted as
//!   leaning 5° towards the sonar comes out as −85°: read as a front it is 95° from the seabed
//!   ahead ([`front_deg`]). A near-upright face is as likely to be fitted on either side of
//!   90°.
//! - **The PS face from the front envelope** ([`envelope`], [`best_line`]). The PS's range is
//!   its first echo's, placed on the beam's axis. A beam whose axis passes just over a top
//!   corner still catches the corner with its lower flank, so the corner's range is drawn up
//!   to half a beam higher and farther along: at 4 m, the 1.8° beam smears a corner up to
//!   6 cm up and away from the sonar (the simulator shows PS critical points 0-11 cm above
//!   the true tops). A smeared echo therefore always lies behind (larger x) the surface at its
//!   height, never in front of it, and the face is the frontmost echo at each height. So
//!   the PS's face is taken as the least-x echo in each height band (one PS range bin, 2 cm,
//!   high), from just above the seabed to the FLS's height (the FLS's heights are exact to
//!   its 1 cm range resolution; anything higher in the PS map is smear), and the line of
//!   most inliers through those echoes is the face. Without this, the few echoes a 0.19 m
//!   face gives (one or two a sweep) and the corner's smear make 38-60° lines of the brick's
//!   upright face.

use super::lines::{fit_line, Line};

/// A line's slope (degrees, eq. 31's (−90°, 90°]) read as a front: degrees from the seabed
/// ahead, in [0°, 180°). A line falling towards +x is a face leaning back over its foot.
pub fn front_deg(alpha_deg: f64) -> f64 {
    if alpha_deg < 0.0 {
        alpha_deg + 180.0
    } else {
        alpha_deg
    }
}

/// The front envelope of `points` (x, y, z): the indices of the least-x point in each band of
/// `band_m` in z, among the points with x in `x` and z in `z` (both inclusive), lowest band
/// first.
pub fn envelope(points: &[[f64; 3]], x: [f64; 2], z: [f64; 2], band_m: f64) -> Vec<usize> {
    let mut best: std::collections::BTreeMap<i64, usize> = Default::default();
    for (i, p) in points.iter().enumerate() {
        if p[0] < x[0] || p[0] > x[1] || p[2] < z[0] || p[2] > z[1] {
            continue;
        }
        let band = ((p[2] - z[0]) / band_m).floor() as i64;
        let e = best.entry(band).or_insert(i);
        if points[*e][0] > p[0] {
            *e = i;
        }
    }
    best.into_values().collect()
}

/// The line with the most points within `epsilon_m` of it among the lines through two of
/// `points` (every pair: an envelope has a few dozen points at most, so this is exact where
/// RANSAC's draws would be luck), refitted on those inliers by eqs. 30-31. None with fewer
/// than `min_inliers`. Ties go to the first pair found.
pub fn best_line(
    points: &[[f64; 2]],
    epsilon_m: f64,
    min_inliers: usize,
) -> Option<(Line, Vec<usize>)> {
    let mut best: Vec<usize> = Vec::new();
    for a in 0..points.len() {
        for b in a + 1..points.len() {
            let line = fit_line(&[points[a], points[b]], &[1.0, 1.0]);
            let inliers: Vec<usize> = (0..points.len())
                .filter(|&i| line.distance(&points[i]) <= epsilon_m)
                .collect();
            if inliers.len() > best.len() {
                best = inliers;
            }
        }
    }
    if best.len() < min_inliers.max(2) {
        return None;
    }
    let p: Vec<[f64; 2]> = best.iter().map(|&i| points[i]).collect();
    Some((fit_line(&p, &vec![1.0; p.len()]), best))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_near_upright_line_either_side_of_the_vertical_is_a_steep_front() {
        assert_eq!(front_deg(80.0), 80.0);
        assert_eq!(front_deg(-85.0), 95.0);
        assert_eq!(front_deg(0.0), 0.0);
    }

    /// An upright face at x = 1 m up to 0.3 m, seen by a beam that smears its top corner up and
    /// away from the sonar: the echoes' envelope gives the upright face, a fit to all of them
    /// does not.
    #[test]
    fn the_envelope_of_a_smeared_face_is_the_face() {
        let mut p: Vec<[f64; 3]> = (0..10)
            .map(|k| [1.0 + 0.004 * (k % 3) as f64, 0.0, 0.06 + 0.024 * k as f64])
            .collect();
        // The corner's smear: along the beam's normal at 40° depression, up to 6 cm.
        let (s, c) = 40f64.to_radians().sin_cos();
        for k in 1..=5 {
            let d = 0.012 * k as f64;
            p.push([1.0 + d * s, 0.0, 0.3 + d * c - 0.03]);
        }
        let ids = envelope(&p, [0.5, 1.5], [0.045, 0.3], 0.02);
        let xz: Vec<[f64; 2]> = ids.iter().map(|&i| [p[i][0], p[i][2]]).collect();
        let (line, inliers) = best_line(&xz, 0.02, 3).expect("a line");
        let a = front_deg(line.alpha.to_degrees());
        assert!((a - 90.0).abs() < 4.0, "{a}");
        assert!(inliers.len() >= 8, "{inliers:?}");
        let all: Vec<[f64; 2]> = p.iter().map(|q| [q[0], q[2]]).collect();
        let plain = front_deg(fit_line(&all, &vec![1.0; all.len()]).alpha.to_degrees());
        assert!(plain < 86.0, "a plain fit leans: {plain}");
        // Each band keeps its frontmost echo: the face's, but in the top band (just under the
        // corner), which only the smear reaches.
        let smeared = ids.iter().filter(|&&i| p[i][0] > 1.01).count();
        assert!(smeared <= 1, "{smeared} smeared echoes kept");
    }

    #[test]
    fn too_few_points_make_no_line() {
        assert!(best_line(&[[0.0, 0.0], [0.0, 0.1]], 0.02, 3).is_none());
        assert!(best_line(&[], 0.02, 3).is_none());
        // The median fuse.fls_ps takes of a group's corners and heights.
        assert_eq!(
            super::super::measure::percentile(&mut [3.0, 1.0, 2.0], 0.5),
            2.0
        );
    }
}
