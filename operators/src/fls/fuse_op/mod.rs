//! `fuse.fls_ps`: the fusion of Sections 3.4-3.5 on each submap's line features. The FLS map's
//! front slopes are moved onto the PS map by the critical points (eqs. 32-34) and turned to
//! the PS's slope (eq. 35); the narrow PS profile is padded into the occupied slices and carved
//! at each slice's critical point; the submaps' maps join the global map (eq. 36).
//!
//! How the steps are read (the paper describes them in prose):
//! - Objects. A slice is occupied when it holds an object line. Its front line is the object
//!   line of most inliers (Section 3.2's "largest number of inliers") whose slope read as a
//!   front ([`super::fronts::front_deg`]) lies between `min_front_deg` and `max_front_deg`
//!   and whose upper end is at least `min_height_m` above the seabed (lower ones are speckle).
//!   Its critical point is the corner where the front meets the top: the front end of a level
//!   object line above the front line's upper end, or the highest upper end of the rising
//!   lines near it (RANSAC cuts a front that bends near the top into pieces; eq. 32 on the
//!   lower piece alone would put the corner half-way up). A level line's front end is its
//!   frontmost point within σ_r / 2 of its highest: a line within ε of a top also takes the
//!   last points of the slope before it, and its frontmost point would put the corner
//!   several centimetres low and ahead. Slices whose critical points lie
//!   within `gate_m` of their neighbours' in x are one object; slices more than
//!   `slice_tol_m` from the object's median critical x are dropped from it (a line in the
//!   speckle behind a top, rising to the top's back edge, is no front).
//! - The object's PS front (`ps_front`): by default the front envelope of the PS map near
//!   the object ([`super::fronts`] says why), else the PS object line of most inliers (as
//!   `ps.lines` found it) when the envelope gives none. Either must span at least
//!   `min_cover` of the object's height (the median of its slices' critical heights): a
//!   corner's few echoes make short lines of any slope, which would turn a good front the
//!   wrong way. An object the PS does not describe keeps its FLS points as they are.
//! - Eqs. 33-34, once per object: Δp from the critical point of the slice nearest the PS's
//!   plane to the PS's critical point, along x only: the FLS's height at its critical point
//!   (eq. 16) is exact to its range resolution (1 cm), while the PS's 1.8° beam smears a
//!   corner's echo up and down its arc (±7 cm at 4.5 m; the simulator shows the PS's critical
//!   points 0-11 cm above the true tops), so moving the FLS map up to the PS's would add the
//!   PS's error to the heights the FLS has right. Along x both critical points are
//!   measurements, so Δp is the inverse-variance weighted one: w (x_c,A − x_c,D), w =
//!   σ_r² / (σ_r² + σ_PS²), with σ_r the FLS's range uncertainty and σ_PS (`ps_sigma_m`) the
//!   PS's along the track at its critical point (w = 0.2 by default; eq. 33 as printed is
//!   w = 1). R is the turn between the two maps' seabed slopes, about the PS's critical
//!   point (the paper's eq. 34 turns about the origin, which would swing a map tens of
//!   metres from it by the smallest seabed difference). Applied to every object point of the
//!   object's slices: one rigid move of the FLS local map per object. A slice's object
//!   points are its object lines' inliers and every other point of it near the object
//!   more than σ_r above the seabed (RANSAC leaves the scattered foot of a front slope in
//!   no line, and those points are as much the slope as the line's).
//! - Eq. 35: Δα = α_est − ᾱ', α_est the PS front line's slope, ᾱ' the mean of the slices'
//!   front slopes; each slice's front-slope points (its object points in front of and below
//!   its critical point, no farther ahead than its front line meets the seabed, plus 0.1 m)
//!   are turned by Δα about that (moved) critical point. A front turned upright is longer
//!   than the face (it keeps the slope's length), so the points it takes below the seabed
//!   (z < −2σ_r) are dropped, counted. Δα is never negative (`steepen_only`): the FLS's
//!   ambiguity only lays a face back, so its front is a lower bound on the face's slope and
//!   a shallower PS front is the PS's error (as printed, eq. 35 would turn the front
//!   forward too). Nor is any point turned past the PS front (`clamp_to_ps`): each turns
//!   by Δα or by what brings it, seen from the critical point, to the PS front's slope,
//!   whichever is less. One Δα assumes the FLS front is straight; where it is upright
//!   below and laid back near the top (the cylinder with the 3° concentrator), the mean
//!   front's Δα, right for the top, would lean the lower part past the face.
//! - Padding and carving (Section 3.5): the points of the PS's front line (the face the FLS
//!   cannot see; the top the FLS sees better) are copied into each occupied slice (at the
//!   slice's centre y), shifted along x so that the PS front at the slice's critical height
//!   lands on the slice's critical point, and carved: copies above the slice's critical
//!   height (by more than σ_r) are dropped, so the padded profile takes the FLS's plan shape
//!   and the slice's height.
//! - Overlapping submaps (see `fls.submaps`): every submap corrects every object it holds,
//!   and sends the points (corrected or not) that lie in its own band: nothing is lost or
//!   sent twice; an object across two bands gets each part from the submap whose own band
//!   holds it.

use super::fuse::align;
use super::lines::correct_slope;
use crate::msg::{Cloud, CloudPoint, LineFeature, PointSource, SliceLines, SubmapLines};
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    check, BuildContext, ConfigError, In, Kind, NodeImpl, OpError, Operator, Out, Outputs,
    PortSpec, Process, Received,
};
use std::collections::HashSet;

mod objects;

use objects::Object;

/// Parameters of `fuse.fls_ps`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Least slope of a front line, degrees. Default 30: the front slopes eq. 21 predicts for
    /// Table 3's set-ups are 37.5-52.5° and faces are steeper, while a line through a top and
    /// the upper end of the slope before it (RANSAC finds those) lies under 25°.
    #[serde(default = "min_front")]
    pub min_front_deg: f64,
    /// Greatest slope of a front line, degrees from the seabed ahead (above 90°, a face
    /// leaning over its foot towards the sonar). Default 120.
    #[serde(default = "max_front")]
    pub max_front_deg: f64,
    /// Least height of a front line's upper end above the seabed, metres. Default 0.09
    /// (3σ_r: the FLS's speckle on a flat seabed makes short steep lines below it).
    #[serde(default = "min_height")]
    pub min_height_m: f64,
    /// Greatest distance along x of a slice's critical point from the object's median,
    /// metres. Default 0.15 (an upright cylinder's corners span 0.05 m over the slices that
    /// see its front, a sphere's 0.1 m).
    #[serde(default = "slice_tol")]
    pub slice_tol_m: f64,
    /// Where an object's PS front comes from: `envelope` (the least-x echo per height band,
    /// see the module docs) or `line` (the PS object line of `ps.lines`, the paper's).
    /// Default envelope.
    #[serde(default)]
    pub ps_front: PsFront,
    /// Height of an envelope band, metres. Default 0.02 (the PS's range bin).
    #[serde(default = "band")]
    pub band_m: f64,
    /// Farthest an envelope echo lies from the face's line, metres. Default 0.02 (RANSAC's ε
    /// in `ps.lines`).
    #[serde(default = "epsilon")]
    pub epsilon_m: f64,
    /// σ_PS: the PS critical point's uncertainty along the track, metres, for the weight of
    /// eq. 33. Default 0.06 (half the 1.8° beam at 4 m).
    #[serde(default = "ps_sigma")]
    pub ps_sigma_m: f64,
    /// Largest x distance between an FLS and a PS critical point of one object, metres.
    /// Default 0.6.
    #[serde(default = "gate")]
    pub gate_m: f64,
    /// How far in front of its critical point an object's points reach, metres. Default 1.2.
    #[serde(default = "reach_front")]
    pub reach_front_m: f64,
    /// How far behind its critical point an object's points reach, metres. Default 0.8.
    #[serde(default = "reach_back")]
    pub reach_back_m: f64,
    /// Least height a PS front line's points must span, as a fraction of the FLS's
    /// critical height, for the PS to correct the object. Default 0.5.
    #[serde(default = "half")]
    pub min_cover: f64,
    /// Turn each slice's front by the PS slope less its own slope, instead of less the mean
    /// over the slices (the paper's ᾱ'). Default false.
    #[serde(default)]
    pub per_slice: bool,
    /// Turn no point past the PS front: a point is turned by Δα or up to the PS front's
    /// slope as seen from the critical point, whichever is less (a point already as steep
    /// is not turned). The FLS's front need not be straight: with the 3° concentrator the
    /// simulated FLS draws a cylinder's face upright below and laid back near the top, so
    /// one Δα from the front line, right for the top, leans the lower part past the face.
    /// Default true; false turns every front point by Δα, as printed.
    #[serde(default = "yes")]
    pub clamp_to_ps: bool,
    /// Turn a front only towards upright (Δα ≥ 0). The FLS's ambiguity only ever lays a face
    /// back (a face steeper than the front slope shows as the front slope, a shallower one
    /// as itself), so the FLS's front is a lower bound on the face's slope, and a PS front
    /// below it is the PS's own error. Default true; false turns by Δα as printed.
    #[serde(default = "yes")]
    pub steepen_only: bool,
    /// σ_r, metres (as in `ps.lines`). Default 0.03.
    #[serde(default = "sigma_r")]
    pub sigma_r_m: f64,
}

fn yes() -> bool {
    true
}
fn min_front() -> f64 {
    30.0
}
fn max_front() -> f64 {
    120.0
}
fn min_height() -> f64 {
    0.09
}
fn slice_tol() -> f64 {
    0.15
}
fn band() -> f64 {
    0.02
}
fn epsilon() -> f64 {
    0.02
}
fn ps_sigma() -> f64 {
    0.06
}

/// Where an object's PS front comes from.
#[derive(Clone, Copy, Debug, Default, Deserialize, JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PsFront {
    /// The least-x echo in each height band, and the line of most of them.
    #[default]
    Envelope,
    /// The PS object line of most inliers found by `ps.lines`.
    Line,
}
fn gate() -> f64 {
    0.6
}
fn reach_front() -> f64 {
    1.2
}
fn reach_back() -> f64 {
    0.8
}
fn half() -> f64 {
    0.5
}
fn sigma_r() -> f64 {
    0.03
}

/// What the fusion counted over the run.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counts {
    pub objects: u64,
    pub corrected_slices: u64,
    pub below_seabed: u64,
    pub padded: u64,
    pub carved: u64,
    /// Points outside the submap's own band (another submap sends them).
    pub outside_band: u64,
}

pub struct Fuse {
    c: Config,
    counts: Counts,
}

const LINES: In<SubmapLines> = In::new("lines", "submaps with line features (ps.lines)");
const FUSED: Out<Cloud> = Out::new("fused", "the corrected FLS points and the padded PS points");
const SINGLE: Out<Cloud> = Out::new("single", "the FLS points alone, for comparison");

impl Operator for Fuse {
    const NAME: &'static str = "fuse.fls_ps";
    const SUMMARY: &'static str =
        "FLS front slopes corrected by the profiling sonar, PS padded by the FLS (eqs. 32-36)";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![LINES.spec()]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![FUSED.spec(), SINGLE.spec()]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, ConfigError> {
        check::in_range("min_front_deg", c.min_front_deg, 0.0, 90.0)?;
        check::in_range("max_front_deg", c.max_front_deg, c.min_front_deg, 180.0)?;
        check::non_negative("min_height_m", c.min_height_m)?;
        check::positive("slice_tol_m", c.slice_tol_m)?;
        check::positive("band_m", c.band_m)?;
        check::positive("epsilon_m", c.epsilon_m)?;
        check::positive("ps_sigma_m", c.ps_sigma_m)?;
        check::positive("gate_m", c.gate_m)?;
        check::non_negative("reach_front_m", c.reach_front_m)?;
        check::non_negative("reach_back_m", c.reach_back_m)?;
        check::positive("sigma_r_m", c.sigma_r_m)?;
        check::in_range("min_cover", c.min_cover, 0.0, 1.0)?;
        Ok(NodeImpl::Process(Box::new(Fuse::new(c))))
    }
}

/// Weighted mean slope of the seabed lines, radians (0 without any).
fn seabed_slope<'a>(lines: impl Iterator<Item = &'a LineFeature>) -> f64 {
    let (mut s, mut w) = (0.0, 0.0);
    for l in lines.filter(|l| l.seabed) {
        s += l.alpha_deg.to_radians() * l.inliers.len() as f64;
        w += l.inliers.len() as f64;
    }
    if w > 0.0 {
        s / w
    } else {
        0.0
    }
}

impl Fuse {
    pub fn new(c: Config) -> Self {
        Fuse {
            c,
            counts: Counts::default(),
        }
    }

    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Eq. 35's Δα = α_est − ᾱ' (radians) for a PS front at `ps_deg` and an FLS front at
    /// `fls_deg`; never negative with `steepen_only` (see [`Config::steepen_only`]).
    fn turn(&self, ps_deg: f64, fls_deg: f64) -> f64 {
        let d = ps_deg - fls_deg;
        if self.c.steepen_only {
            d.max(0.0).to_radians()
        } else {
            d.to_radians()
        }
    }

    /// The turn of the front point `p` about the critical point `crit` (both x, z): `d`, or
    /// with `clamp_to_ps` at most what brings `p` to the PS front's slope `ps_deg` as seen
    /// from `crit`, and nothing for a point already as steep.
    fn clamp(&self, d: f64, ps_deg: f64, crit: [f64; 2], p: [f64; 2]) -> f64 {
        if !self.c.clamp_to_ps {
            return d;
        }
        // The point's slope from the seabed ahead, seen from the critical point (90° right
        // below it).
        let beta = (crit[1] - p[1]).atan2(crit[0] - p[0]).to_degrees();
        d.min((ps_deg - beta).max(0.0).to_radians())
    }

    /// An object's corrected FLS points and padded PS points; marks the FLS points it takes.
    fn correct(
        &mut self,
        sl: &SubmapLines,
        o: &Object,
        seabed: (f64, f64),
        used: &mut HashSet<usize>,
    ) -> Vec<CloudPoint> {
        let fls = &sl.submap.fls;
        let centre = |s: &SliceLines| (s.y[0] + s.y[1]) / 2.0;
        let (c_a, alpha_est) = (o.ps.critical, o.ps.alpha_deg);
        // Eq. 33 along x only, weighted by the two critical points' uncertainties: the
        // heights stay the FLS's (see the module docs).
        let c_d = o.reference;
        let (var_d, var_a) = (self.c.sigma_r_m.powi(2), self.c.ps_sigma_m.powi(2));
        let c_a = [c_d[0] + var_d / (var_d + var_a) * (c_a[0] - c_d[0]), c_d[1]];
        let mean_front =
            o.slices.iter().map(|s| s.1.alpha_deg).sum::<f64>() / o.slices.len() as f64;
        let d_alpha = self.turn(alpha_est, mean_front); // Δα = α_est − ᾱ'
        tracing::debug!(
            "fuse.fls_ps: submap {}: object at x {:.2} m, FLS front {:.1}° over {} slices, critical point {:.2}, {:.2} m; PS front {:.1}° from {} points, critical point {:.2}, {:.2} m",
            sl.submap.index,
            c_d[0],
            mean_front,
            o.slices.len(),
            c_d[0],
            c_d[1],
            alpha_est,
            o.ps.inliers.len(),
            o.ps.critical[0],
            o.ps.critical[1]
        );
        let mut out = Vec::new();
        for (s, front) in &o.slices {
            let near = |x: f64| {
                x >= front.critical[0] - self.c.reach_front_m
                    && x <= front.critical[0] + self.c.reach_back_m
            };
            // The object's points: its lines' inliers and every other point of the slice
            // near it more than σ_r above the seabed (the FLS's seabed points lie within σ_r
            // of it; RANSAC leaves the scattered foot of a front slope in no line).
            let floor = self.c.sigma_r_m;
            let mut ids: Vec<usize> = (s.lines.iter().filter(|l| !l.seabed))
                .flat_map(|l| l.inliers.iter().copied())
                .chain(s.points.iter().copied().filter(|&i| fls[i][2] > floor))
                .filter(|&i| near(fls[i][0]) && !used.contains(&i))
                .collect();
            ids.sort_unstable();
            ids.dedup();
            let top = front.critical;
            // Eqs. 33-34: the move onto the PS map, one per object.
            let mut moved: Vec<[f64; 2]> = ids.iter().map(|&i| [fls[i][0], fls[i][2]]).collect();
            align(&mut moved, c_d, c_a, seabed.0, seabed.1);
            let mut crit = [top];
            align(&mut crit, c_d, c_a, seabed.0, seabed.1);
            let crit = [crit[0][0], top[1]];
            for (&i, m) in ids.iter().zip(&moved) {
                used.insert(i);
                let mut p = [[m[0], fls[i][1], m[1]]];
                let mut source = PointSource::Fls;
                // The points composing the front slope: in front of and below the critical
                // point, no farther ahead than the front line reaches the seabed (points
                // farther out are not part of it, and turning them would lift them).
                let reach = crit[1] / front.alpha_deg.clamp(10.0, 90.0).to_radians().tan() + 0.1;
                if m[0] < crit[0] + self.c.sigma_r_m && m[0] >= crit[0] - reach && m[1] < crit[1] {
                    let d = if self.c.per_slice {
                        self.turn(alpha_est, front.alpha_deg)
                    } else {
                        d_alpha
                    };
                    let d = self.clamp(d, alpha_est, crit, *m);
                    correct_slope(&mut p, [crit[0], fls[i][1], crit[1]], d); // eq. 35
                    source = PointSource::FlsCorrected;
                }
                if p[0][2] < -2.0 * self.c.sigma_r_m {
                    self.counts.below_seabed += 1;
                    continue;
                }
                if !sl.submap.owns(fls[i][0]) {
                    self.counts.outside_band += 1;
                    continue;
                }
                out.push(CloudPoint {
                    p: p[0],
                    source,
                    object: true,
                });
            }
            self.counts.corrected_slices += 1;
            out.extend(self.pad(sl, o, centre(s), crit));
        }
        out
    }

    /// Section 3.5: the PS's object points near `o` copied into the slice at `y`, moved to its
    /// critical point `crit` along x and carved at its height.
    fn pad(&mut self, sl: &SubmapLines, o: &Object, y: f64, crit: [f64; 2]) -> Vec<CloudPoint> {
        let ps = &sl.submap.ps;
        // Where the PS front reaches this slice's critical height: the copies are moved so
        // that point lands on the slice's critical point (for an upright face, the PS's own
        // critical point; for a slope, lower and nearer).
        let c_a = o.ps.critical;
        let (sin, cos) = o.ps.alpha_deg.to_radians().sin_cos();
        let c_a = [
            c_a[0] - (c_a[1] - crit[1]).max(0.0) * cos / sin.max(1e-3),
            c_a[1],
        ];
        let mut out = Vec::new();
        // The PS front line's points: the face the FLS could not see. (The top behind it the
        // FLS has already, sharper than the PS's grazing echoes, which smear along x.)
        let mut ids = o.ps.inliers.clone();
        ids.sort_unstable();
        ids.dedup();
        for i in ids {
            let p = ps[i];
            if p[2] > crit[1] + self.c.sigma_r_m {
                self.counts.carved += 1;
                continue;
            }
            let x = p[0] + crit[0] - c_a[0];
            if !sl.submap.owns(x) {
                self.counts.outside_band += 1;
                continue;
            }
            self.counts.padded += 1;
            out.push(CloudPoint {
                p: [x, y, p[2]],
                source: PointSource::PsPadded,
                object: true,
            });
        }
        out
    }

    /// One submap's fused and single-sonar clouds.
    pub fn fuse(&mut self, sl: &SubmapLines) -> (Vec<CloudPoint>, Vec<CloudPoint>) {
        let s = &sl.submap;
        let own = |x: f64| s.owns(x);
        let seabed = (
            seabed_slope(sl.fls.iter().flat_map(|s| s.lines.iter())),
            seabed_slope(sl.ps.lines.iter()),
        );
        let object_ids: HashSet<usize> = (sl.fls.iter().flat_map(|s| s.lines.iter()))
            .filter(|l| !l.seabed)
            .flat_map(|l| l.inliers.iter().copied())
            .collect();
        let point = |i: usize, source| CloudPoint {
            p: s.fls[i],
            source,
            object: object_ids.contains(&i),
        };
        let single: Vec<CloudPoint> = (0..s.fls.len())
            .filter(|&i| own(s.fls[i][0]))
            .map(|i| point(i, PointSource::Fls))
            .collect();
        let mut fused = Vec::new();
        let mut used = HashSet::new();
        for o in self.objects(sl) {
            if own(o.reference[0]) {
                self.counts.objects += 1;
            }
            let pts = self.correct(sl, &o, seabed, &mut used);
            fused.extend(pts);
        }
        fused.extend(
            (0..s.fls.len())
                .filter(|&i| own(s.fls[i][0]) && !used.contains(&i))
                .map(|i| point(i, PointSource::Fls)),
        );
        // The PS map's corrected form (l'_A of eq. 36): its seabed, and its object points as
        // padded into the occupied slices above; the raw object echoes, smeared by the PS's
        // 20° across-track opening, are not sent on.
        let seabed_ps = (sl.ps.lines.iter().filter(|l| l.seabed)).flat_map(|l| l.inliers.iter());
        let mut seabed_ps: Vec<usize> = seabed_ps.copied().filter(|&i| own(s.ps[i][0])).collect();
        seabed_ps.sort_unstable();
        seabed_ps.dedup();
        fused.extend(seabed_ps.into_iter().map(|i| CloudPoint {
            p: s.ps[i],
            source: PointSource::Ps,
            object: false,
        }));
        (fused, single)
    }
}

#[async_trait]
impl Process for Fuse {
    async fn on_message(&mut self, msg: Received, out: &mut Outputs) -> Result<(), OpError> {
        let sl = msg.as_ref(&LINES)?;
        let (fused, single) = self.fuse(sl);
        let cloud = |points| Cloud {
            time: sl.submap.time,
            points,
            predicted_slope_deg: sl.submap.predicted_slope_deg,
            vehicle_x_m: sl.submap.x1_m,
        };
        out.send(&FUSED, msg.time(), cloud(fused)).await;
        out.send(&SINGLE, msg.time(), cloud(single)).await;
        Ok(())
    }

    async fn on_finish(&mut self, _: &mut Outputs) -> Result<(), OpError> {
        let c = self.counts;
        tracing::info!(
            "fuse.fls_ps: {} objects, {} slices corrected, {} points padded, {} carved, {} below the seabed dropped, {} outside a submap's own band (sent by its neighbour)",
            c.objects,
            c.corrected_slices,
            c.padded,
            c.carved,
            c.below_seabed,
            c.outside_band
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fuse() -> Fuse {
        Fuse::new(serde_json::from_str("{}").unwrap())
    }

    fn line(fls: &mut Vec<[f64; 3]>, pts: &[[f64; 2]], alpha_deg: f64) -> LineFeature {
        let first = fls.len();
        fls.extend(pts.iter().map(|p| [p[0], 0.0, p[1]]));
        let top = pts
            .iter()
            .copied()
            .fold(pts[0], |a, b| if b[1] > a[1] { b } else { a });
        LineFeature {
            s: pts[pts.len() / 2],
            alpha_deg,
            inliers: (first..fls.len()).collect(),
            seabed: false,
            critical: top,
        }
    }

    /// A front RANSAC cut below its bend (the lower piece has the most inliers) and a level
    /// top behind it: the slice's critical point is where the bend reaches the top's height
    /// (the frontmost end within σ_r of the highest), not half-way up.
    #[test]
    fn the_critical_point_is_where_the_front_meets_the_top() {
        let mut fls = Vec::new();
        let lower: Vec<[f64; 2]> = (0..12)
            .map(|k| [0.70 + 0.01 * k as f64, 0.02 * k as f64])
            .collect();
        let upper: Vec<[f64; 2]> = (0..5)
            .map(|k| [0.82 + 0.035 * k as f64, 0.23 + 0.017 * k as f64])
            .collect();
        let top: Vec<[f64; 2]> = (0..10).map(|k| [1.0 + 0.03 * k as f64, 0.3]).collect();
        let lines = vec![
            line(&mut fls, &lower, 63.4),
            line(&mut fls, &upper, 26.0),
            line(&mut fls, &top, 0.0),
        ];
        let s = SliceLines {
            y: [0.0, 0.08],
            points: (0..fls.len()).collect(),
            lines,
        };
        let f = fuse().front(&fls, &s).expect("a front");
        assert_eq!(f.alpha_deg, 63.4);
        // The bend's upper end: 0.82 + 4 × 0.035, 0.23 + 4 × 0.017.
        assert!((f.critical[0] - 0.96).abs() < 1e-9, "{:?}", f.critical);
        assert!((f.critical[1] - 0.298).abs() < 1e-9, "{:?}", f.critical);
    }

    /// A top line that also took the last points of the slope before it (within ε of a line
    /// 9° off level): its front end is the first point at the top's height, not the slope's.
    #[test]
    fn a_top_line_starts_at_the_tops_height() {
        let mut fls = Vec::new();
        let slope: Vec<[f64; 2]> = (0..10)
            .map(|k| [5.76 + 0.012 * k as f64, 0.012 * k as f64])
            .collect();
        // The slope's last three points (z 0.15-0.17) and the flat top at 0.19 from 5.90.
        let mut top: Vec<[f64; 2]> = (0..3)
            .map(|k| [5.85 + 0.02 * k as f64, 0.15 + 0.01 * k as f64])
            .collect();
        top.extend((0..10).map(|k| [5.90 + 0.02 * k as f64, 0.19]));
        let lines = vec![line(&mut fls, &slope, 45.0), line(&mut fls, &top, 8.7)];
        let s = SliceLines {
            y: [0.0, 0.08],
            points: (0..fls.len()).collect(),
            lines,
        };
        let f = fuse().front(&fls, &s).expect("a front");
        assert_eq!(f.critical, [5.90, 0.19]);
    }

    /// The FLS's front is a lower bound on a face's slope: a PS front steeper than it turns
    /// it, one shallower leaves it (unless `steepen_only` is off, the paper's eq. 35).
    #[test]
    fn fronts_are_only_turned_towards_upright() {
        let f = fuse();
        assert!((f.turn(90.0, 50.0) - 40f64.to_radians()).abs() < 1e-12);
        assert_eq!(f.turn(40.0, 60.0), 0.0);
        let printed = Fuse::new(serde_json::from_str(r#"{"steepen_only": false}"#).unwrap());
        assert!((printed.turn(40.0, 60.0) + 20f64.to_radians()).abs() < 1e-12);
    }

    /// A front upright below and laid back near the top (as the concentrator's FLS draws a
    /// cylinder) under a PS front of 90°: the mean front's Δα, 30°, turns the top upright
    /// and would lean the lower part past the face; clamped, no point passes it, and the
    /// foot lands under the corner.
    #[test]
    fn no_point_is_turned_past_the_ps_front() {
        let crit = [1.0, 0.5];
        let mut front: Vec<[f64; 2]> = (0..8).map(|k| [0.88, 0.05 * k as f64]).collect();
        front.extend((1..6).map(|k| [0.88 + 0.024 * k as f64, 0.35 + 0.03 * k as f64]));
        let turned = |f: &Fuse| -> Vec<[f64; 3]> {
            (front.iter())
                .map(|&p| {
                    let d = f.clamp(30f64.to_radians(), 90.0, crit, p);
                    let mut q = [[p[0], 0.0, p[1]]];
                    correct_slope(&mut q, [crit[0], 0.0, crit[1]], d);
                    q[0]
                })
                .collect()
        };
        let clamped = turned(&fuse());
        assert!(
            clamped.iter().all(|q| q[0] <= crit[0] + 1e-9),
            "{clamped:?}"
        );
        assert!((clamped[0][0] - crit[0]).abs() < 1e-9, "{:?}", clamped[0]);
        // The laid-back top is turned by the whole Δα (its slope from the corner is under 60°).
        let top = clamped[9];
        let (dx, dz) = (crit[0] - top[0], crit[1] - top[2]);
        let (bx, bz) = (crit[0] - front[9][0], crit[1] - front[9][1]);
        let turn = dz.atan2(dx) - bz.atan2(bx);
        assert!((turn - 30f64.to_radians()).abs() < 1e-9, "{turn}");
        let printed = Fuse::new(serde_json::from_str(r#"{"clamp_to_ps": false}"#).unwrap());
        let unclamped = turned(&printed);
        assert!(unclamped[0][0] > crit[0] + 0.1, "{:?}", unclamped[0]);
    }

    /// A face fitted as leaning 5° towards the sonar (eq. 31 gives −85°) is a front of 95°;
    /// a line rising 2 cm is speckle, not a front.
    #[test]
    fn fronts_are_read_as_slopes_from_the_seabed_ahead() {
        let f = fuse();
        let mut fls = Vec::new();
        let face: Vec<[f64; 2]> = (0..10)
            .map(|k| [1.0 - 0.004 * k as f64, 0.03 * k as f64])
            .collect();
        let l = line(&mut fls, &face, -85.0);
        assert_eq!(f.as_front(&l).map(|l| l.alpha_deg), Some(95.0));
        let falling = LineFeature {
            alpha_deg: -40.0,
            ..l.clone()
        };
        assert!(f.as_front(&falling).is_none(), "a back slope is no front");
        let bump: Vec<[f64; 2]> = (0..8)
            .map(|k| [2.0 + 0.003 * k as f64, 0.003 * k as f64])
            .collect();
        let s = SliceLines {
            y: [0.0, 0.08],
            points: vec![],
            lines: vec![line(&mut fls, &bump, 45.0)],
        };
        assert!(f.front(&fls, &s).is_none());
    }
}
