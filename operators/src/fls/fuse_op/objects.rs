//! How `fuse.fls_ps` finds a submap's objects: each slice's front line and the corner where
//! it meets the top, the slices grouped into objects by their corners, and each object's PS
//! front (the module above says how each step is read).

use super::{Fuse, PsFront};
use crate::fls::fronts::{best_line, envelope, front_deg};
use crate::fls::measure::percentile;
use crate::msg::{LineFeature, SliceLines, SubmapLines};

/// One object: the PS front line and the slices matched to it, with their front lines (each
/// with its slope as a front's and its critical point at the corner).
pub(super) struct Object<'a> {
    pub(super) ps: LineFeature,
    /// The critical point of the slice nearest the PS's plane.
    pub(super) reference: [f64; 2],
    pub(super) slices: Vec<(&'a SliceLines, LineFeature)>,
}

/// The y of the PS's plane: the mean of its points'.
fn ps_plane(sl: &SubmapLines) -> f64 {
    let ps = &sl.submap.ps;
    ps.iter().map(|p| p[1]).sum::<f64>() / ps.len().max(1) as f64
}

impl Fuse {
    /// `l`'s slope read as a front's, when it is an object line and that lies between
    /// `min_front_deg` and `max_front_deg`.
    pub(super) fn front_angle(&self, l: &LineFeature) -> Option<f64> {
        let a = front_deg(l.alpha_deg);
        (!l.seabed && a >= self.c.min_front_deg && a <= self.c.max_front_deg).then_some(a)
    }

    /// `l` as a front line, its slope read as a front's (see [`Self::front_angle`]).
    pub(super) fn as_front(&self, l: &LineFeature) -> Option<LineFeature> {
        self.front_angle(l).map(|a| LineFeature {
            alpha_deg: a,
            ..l.clone()
        })
    }

    /// A slice's front line, its critical point moved to the corner.
    pub(super) fn front(&self, fls: &[[f64; 3]], s: &SliceLines) -> Option<LineFeature> {
        let best = (s.lines.iter())
            .filter(|l| self.front_angle(l).is_some() && l.critical[1] >= self.c.min_height_m)
            .max_by_key(|l| l.inliers.len())?;
        let mut f = self.as_front(best)?;
        f.critical = self.corner(fls, s, &f);
        Some(f)
    }

    /// Where a slice's front meets its top: among the front line's upper end, the upper ends
    /// of the rising lines within `gate_m / 2` of it in x, and the front ends of the level
    /// object lines no lower than it and at most `gate_m / 2` behind it, the frontmost of
    /// those within σ_r of the highest.
    fn corner(&self, fls: &[[f64; 3]], s: &SliceLines, front: &LineFeature) -> [f64; 2] {
        let c = front.critical;
        let (reach, sigma) = (self.c.gate_m / 2.0, self.c.sigma_r_m);
        let mut ends = vec![c];
        for l in s.lines.iter().filter(|l| !l.seabed) {
            if self.front_angle(l).is_some() {
                if (l.critical[0] - c[0]).abs() <= reach {
                    ends.push(l.critical);
                }
            } else if l.alpha_deg.abs() < self.c.min_front_deg {
                // The top's front end: the frontmost of its points within σ_r / 2 of its
                // highest (a line within ε of a top also takes the last few points of the
                // slope before it).
                let zmax = (l.inliers.iter().map(|&i| fls[i][2])).fold(f64::NEG_INFINITY, f64::max);
                let xz = (l.inliers.iter().map(|&i| [fls[i][0], fls[i][2]]))
                    .filter(|p| p[1] >= zmax - sigma / 2.0);
                if let Some(e) = xz.min_by(|a, b| a[0].total_cmp(&b[0])) {
                    if e[1] >= c[1] - sigma && e[0] >= c[0] - sigma && e[0] <= c[0] + reach {
                        ends.push(e);
                    }
                }
            }
        }
        let top = ends.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        (ends.into_iter())
            .filter(|p| p[1] >= top - sigma)
            .min_by(|a, b| a[0].total_cmp(&b[0]))
            .unwrap_or(c)
    }

    /// The PS front of an object whose corner is `reference` and height `height`: the line of
    /// most echoes of the PS map's front envelope between 1.5σ_r above the seabed and the
    /// height, within `gate_m` of the corner in x (see [`super::fronts`]).
    fn envelope(&self, sl: &SubmapLines, reference: [f64; 2], height: f64) -> Option<LineFeature> {
        let ps = &sl.submap.ps;
        let x = [reference[0] - self.c.gate_m, reference[0] + self.c.gate_m];
        // At most 256 bands, so the exact line search stays small whatever the height.
        let floor = 1.5 * self.c.sigma_r_m;
        let band = self.c.band_m.max((height - floor) / 256.0);
        let ids = envelope(ps, x, [floor, height], band);
        let xz: Vec<[f64; 2]> = ids.iter().map(|&i| [ps[i][0], ps[i][2]]).collect();
        let (line, inliers) = best_line(&xz, self.c.epsilon_m, 3)?;
        // The highest inlier (the first of equals).
        let critical =
            (inliers.iter().map(|&k| xz[k])).reduce(|a, b| if b[1] > a[1] { b } else { a })?;
        self.as_front(&LineFeature {
            s: line.s,
            alpha_deg: line.alpha.to_degrees(),
            inliers: inliers.iter().map(|&k| ids[k]).collect(),
            seabed: false,
            critical,
        })
    }

    /// The objects of a submap: the slices' front lines grouped by their critical points'
    /// x (within `gate_m` of the group's last), each group with the PS front line of the most
    /// inliers within `gate_m` of its reference slice (the one nearest the PS's plane).
    pub(super) fn objects<'a>(&self, sl: &'a SubmapLines) -> Vec<Object<'a>> {
        let mut fronts: Vec<(&SliceLines, LineFeature)> = (sl.fls.iter())
            .filter_map(|s| Some((s, self.front(&sl.submap.fls, s)?)))
            .collect();
        fronts.sort_by(|a, b| a.1.critical[0].total_cmp(&b.1.critical[0]));
        let mut groups: Vec<Vec<(&SliceLines, LineFeature)>> = Vec::new();
        for f in fronts {
            match groups.last_mut() {
                Some(g) if f.1.critical[0] - g[g.len() - 1].1.critical[0] <= self.c.gate_m => {
                    g.push(f)
                }
                _ => groups.push(vec![f]),
            }
        }
        let ps_y = ps_plane(sl);
        let centre = |s: &SliceLines| (s.y[0] + s.y[1]) / 2.0;
        let mut objects = Vec::new();
        for mut slices in groups {
            // (A group holds at least one slice, and the median's own slice stays.)
            let x = percentile(
                &mut slices.iter().map(|s| s.1.critical[0]).collect::<Vec<_>>(),
                0.5,
            );
            slices.retain(|s| (s.1.critical[0] - x).abs() <= self.c.slice_tol_m);
            let Some((_, rf)) = slices.iter().min_by(|a, b| {
                (centre(a.0) - ps_y)
                    .abs()
                    .total_cmp(&(centre(b.0) - ps_y).abs())
            }) else {
                continue;
            };
            let reference = rf.critical;
            let height = percentile(
                &mut slices.iter().map(|s| s.1.critical[1]).collect::<Vec<_>>(),
                0.5,
            );
            // The PS front must describe the front's height: its points span at least
            // `min_cover` of the object's height (a corner's few echoes make short lines of
            // any slope).
            let span = |l: &LineFeature| {
                let z = l.inliers.iter().map(|&i| sl.submap.ps[i][2]);
                let (lo, hi) = z.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
                hi - lo
            };
            let covers = |l: &LineFeature| span(l) >= self.c.min_cover * height;
            let line = (sl.ps.lines.iter())
                .filter(|l| self.front_angle(l).is_some())
                .filter(|l| (l.critical[0] - reference[0]).abs() <= self.c.gate_m)
                .filter(|l| covers(l))
                .max_by_key(|l| l.inliers.len())
                .and_then(|l| self.as_front(l));
            let ps = match self.c.ps_front {
                PsFront::Envelope => (self.envelope(sl, reference, height).filter(covers)).or(line),
                PsFront::Line => line,
            };
            match ps {
                Some(ps) => objects.push(Object {
                    ps,
                    reference,
                    slices,
                }),
                None => tracing::debug!(
                    "fuse.fls_ps: submap {}: object at x {:.2} m, height {:.2} m over {} slices: no PS front covers half its height, its FLS points stay",
                    sl.submap.index,
                    reference[0],
                    height,
                    slices.len()
                ),
            }
        }
        objects
    }
}
