//! Semantic shadow landmark detection with height estimation (*Side-scan sonar based landmark
//! detection for underwater vehicles*, Section V).
//!
//! 1. Candidates by intensity thresholding: cells below `t_i,l` and below `t_i,h`, each mask
//!    cleaned by a 3×3 opening then closing.
//! 2. Geometric filter on both masks' connected components (8-connected): area between `t_A,l`
//!    and `t_A,h` and fill ratio `area / max(w, h)²` of the bounding box at least `t_ρbb`. Area
//!    is the component's cell count × δ_m² (not OpenCV's `contourArea` through pixel centres,
//!    which is smaller by about half a perimeter of cells). A `t_i,h` component is kept if it
//!    shares a cell with a kept `t_i,l` component and touches no unobserved cell.
//!    Ours, not the paper's: the darkest tenth of the component's cells must lie below
//!    `max_shadow_intensity` (0.5). Table I's thresholds sit just under the seabed's mean of 1,
//!    so on the simulator most candidates that passed them were seabed a few per cent darker
//!    than average (sediment patches, speckle): their darkest tenth lay at 0.73-0.90, true
//!    shadows' at 0.03-0.11 (seed 1; one shallow hole at 0.78). Precision went from 0.22 to
//!    the figure in docs/pipelines/sss-landmarks.md.
//!    Also ours: a candidate too large or too sparse is split into its darker parts, at
//!    thresholds `split_step` apart down to `split_floor`, each part judged in turn.
//! 3. Ours, not the paper's: the shadow's body, the candidate's largest part below
//!    `max_shadow_intensity` (the candidate itself when it has none), stands for it in what
//!    follows; seabed just under `t_i,h` that touches a shadow would otherwise move its far end
//!    (area and extent stay the candidate's). A body that is one dark run among several alike
//!    along the middle swath's ray is seabed texture, the lee sides of ripples
//!    ([`super::ray::Texture`]).
//! 4. Class by the vote of the middle half of the swaths that observed it (first and last
//!    quarters by time dropped; one more middle swath when the count is even): along each
//!    swath's across-track line through the landmark, the profile (here sampled from the map
//!    the swaths made, an approximation of fitting the raw swath), smoothed with σ_lc, is
//!    fitted with the Gaussian derivative of eq. (9) twice, from a < 0 and from a > 0; the two
//!    agree or the one with the smaller squared error wins; a < 0 (echo before shadow) votes
//!    elevated.
//!    Every `t_i,h` component is counted at the test it fails ([`StageCounts`], carried on
//!    the landmark list and summed by `eval.landmarks`), so the stage that loses an object
//!    is visible.
//! 5. Height from the body's nearest and farthest ground range `g1, g2` seen from the middle
//!    swath at transducer altitude `H`: `h = H (g2 − g1) / g2` (similar triangles); kept if at
//!    least `t_h`. Position: the body's cell nearest the middle swath for elevated landmarks,
//!    the farthest for lowered ones.

use super::fit::{fit_gaussian_derivative, Bounds};
use super::ray::{on_ray, seen_from, Texture};
use crate::geo::LocalFrame;
use crate::msg::{Landmark, LandmarkClass, SonarMap, StageCounts};

/// Parameters of the detector and of `sss.landmarks` (Table I of the paper).
#[derive(Clone, Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorParams {
    /// Low intensity threshold t_i,l. Table I: 0.96.
    pub low_threshold: f64,
    /// High intensity threshold t_i,h. Table I: 0.98.
    pub high_threshold: f64,
    /// Smallest area t_A,l, m². Table I: 0.4.
    pub min_area_m2: f64,
    /// Largest area t_A,h, m². Table I: 10.
    pub max_area_m2: f64,
    /// Smallest bounding-box fill ratio t_ρbb. Table I: 0.15.
    pub min_fill_ratio: f64,
    /// Profile smoothing σ_lc, samples. Table I: 10.
    pub sigma_lc: f64,
    /// Smallest height t_h, metres. Table I: 0.15.
    pub min_height_m: f64,
    /// Darkness of a shadow (ours, not the paper's): the darkest tenth of a candidate's
    /// cells must lie below this normalised intensity (see the module documentation).
    /// Default 0.5; 1 or more turns it off.
    pub max_shadow_intensity: f64,
    /// Splitting of candidates too large for `t_A,h` (ours, not the paper's): such a
    /// component is searched for darker parts at thresholds this far apart below `t_i,h`,
    /// down to `split_floor`, each part judged as a candidate in turn. A shadow that runs into
    /// a dark stripe of seabed (a ripple trough, a sediment edge) separates from it at a lower
    /// threshold. 0 (off, as is `max_shadow_intensity` ≥ 1) or 0.01-1; default 0.1.
    pub split_step: f64,
    /// The lowest threshold the split goes down to, in [0, 1]. Default 0.2: below the lee
    /// sides of steep ripples (about 0.14 of the seabed for 1.5 m ripples of 6 cm), which a
    /// shadow touching them only leaves at such a threshold.
    pub split_floor: f64,
    /// Spacing of the profile samples the class fit takes, metres: the swath's ground-range
    /// resolution (the paper's sonar: 30 m in 1000 bins, 0.03 m), so that σ_lc counts the
    /// same samples as the paper's fit on the raw swath. Default 0.03.
    pub profile_step_m: f64,
    /// Seabed texture (ours, not the paper's): along the middle swath's ray, within this many
    /// metres of the candidate, the dark runs (below `max_shadow_intensity`) at least
    /// `texture_run_ratio` times as long as the candidate's own are counted; at
    /// `texture_runs` or more the candidate is the lee side of ripples, not a shadow. Default
    /// 5 m; 0 turns the test off.
    pub texture_window_m: f64,
    /// See `texture_window_m`. Default 0.7.
    pub texture_run_ratio: f64,
    /// See `texture_window_m`. Default 2.
    pub texture_runs: usize,
}

impl Default for DetectorParams {
    fn default() -> Self {
        DetectorParams {
            low_threshold: 0.96,
            high_threshold: 0.98,
            min_area_m2: 0.4,
            max_area_m2: 10.0,
            min_fill_ratio: 0.15,
            sigma_lc: 10.0,
            min_height_m: 0.15,
            max_shadow_intensity: 0.5,
            split_step: 0.1,
            split_floor: 0.2,
            profile_step_m: 0.03,
            texture_window_m: 5.0,
            texture_run_ratio: 0.7,
            texture_runs: 2,
        }
    }
}

fn threshold(map: &SonarMap, t: f64) -> Vec<bool> {
    map.intensity
        .iter()
        .map(|&v| v.is_finite() && (v as f64) < t)
        .collect()
}

fn morph(mask: &[bool], rows: usize, cols: usize, dilate: bool) -> Vec<bool> {
    let mut out = vec![false; mask.len()];
    for r in 0..rows {
        for c in 0..cols {
            let mut acc = !dilate;
            for dr in -1i64..=1 {
                for dc in -1i64..=1 {
                    let (nr, nc) = (r as i64 + dr, c as i64 + dc);
                    let v = nr >= 0
                        && nc >= 0
                        && (nr as usize) < rows
                        && (nc as usize) < cols
                        && mask[nr as usize * cols + nc as usize];
                    if dilate {
                        acc |= v
                    } else {
                        acc &= v
                    }
                }
            }
            out[r * cols + c] = acc;
        }
    }
    out
}

/// 3×3 opening then closing.
pub fn open_close(mask: &[bool], rows: usize, cols: usize) -> Vec<bool> {
    let opened = morph(&morph(mask, rows, cols, false), rows, cols, true);
    morph(&morph(&opened, rows, cols, true), rows, cols, false)
}

/// 8-connected components: the cells of each.
pub fn components(mask: &[bool], rows: usize, cols: usize) -> Vec<Vec<usize>> {
    let mut seen = vec![false; mask.len()];
    let mut out = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        let mut comp = vec![start];
        seen[start] = true;
        let mut i = 0;
        while i < comp.len() {
            let k = comp[i];
            i += 1;
            let (r, c) = ((k / cols) as i64, (k % cols) as i64);
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let (nr, nc) = (r + dr, c + dc);
                    if nr < 0 || nc < 0 || nr as usize >= rows || nc as usize >= cols {
                        continue;
                    }
                    let n = nr as usize * cols + nc as usize;
                    if mask[n] && !seen[n] {
                        seen[n] = true;
                        comp.push(n);
                    }
                }
            }
        }
        out.push(comp);
    }
    out
}

/// Why a component fails the geometric filter, if it does.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Geometry {
    Ok,
    Small,
    Large,
    Sparse,
}

fn geometry(cells: &[usize], cols: usize, res: f64, p: &DetectorParams) -> Geometry {
    let area = cells.len() as f64 * res * res;
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for &k in cells {
        let (r, c) = (k / cols, k % cols);
        r0 = r0.min(r);
        r1 = r1.max(r);
        c0 = c0.min(c);
        c1 = c1.max(c);
    }
    let side = ((r1 - r0 + 1).max(c1 - c0 + 1)) as f64 * res;
    if area < p.min_area_m2 {
        Geometry::Small
    } else if area > p.max_area_m2 {
        Geometry::Large
    } else if area / (side * side) < p.min_fill_ratio {
        Geometry::Sparse
    } else {
        Geometry::Ok
    }
}

fn gaussian_smooth(y: &[f64], sigma: f64) -> Vec<f64> {
    if sigma <= 0.0 {
        return y.to_vec();
    }
    let half = (3.0 * sigma).ceil() as i64;
    let w: Vec<f64> = (-half..=half)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    (0..y.len() as i64)
        .map(|i| {
            let (mut s, mut n) = (0.0, 0.0);
            for (j, wj) in (-half..=half).zip(&w) {
                let k = i + j;
                if k >= 0 && (k as usize) < y.len() {
                    s += wj * y[k as usize];
                    n += wj;
                }
            }
            s / n
        })
        .collect()
}

/// The class vote of one swath, or None when its profile is too short.
fn vote(map: &SonarMap, cells: &[usize], swath: usize, p: &DetectorParams) -> Option<bool> {
    let s = &map.swaths[swath];
    let (sn, se) = (s.north_m, s.east_m);
    // Ground ranges of the landmark's cells from this swath, and which side it is on.
    let (g1, g2, dir) = seen_from(map, cells, swath)?;
    let extent = (g2 - g1).max(map.resolution_m);
    let (from, to) = ((g1 - 2.0 * extent).max(0.0), g2 + 2.0 * extent);
    let step = p.profile_step_m;
    let mut x = Vec::new();
    let mut y = Vec::new();
    let mut g = from;
    while g <= to {
        let v = on_ray(map, (sn, se), dir, g);
        if v.is_finite() {
            x.push(g);
            y.push(v);
        }
        g += step;
    }
    if x.len() < 8 {
        return None;
    }
    let y = gaussian_smooth(&y, p.sigma_lc);
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let amp = 10.0 * extent.powi(2);
    let bounds = Bounds {
        lo: [-amp, from, 0.05, 0.0],
        hi: [amp, to, to - from, 2.0 * mean.max(1.0)],
    };
    let c0 = (extent / 2.0).max(0.1);
    let scale = extent.powi(2) * 0.5;
    let mid = 0.5 * (g1 + g2);
    let (pn, en) = fit_gaussian_derivative(&x, &y, [-scale, mid, c0, mean], bounds);
    let (pp, ep) = fit_gaussian_derivative(&x, &y, [scale, mid, c0, mean], bounds);
    // Both starts agree, or the better fit decides.
    let agree = pn[0].signum() == pp[0].signum();
    let a = if agree || en <= ep { pn[0] } else { pp[0] };
    Some(a < 0.0) // a < 0: echo before shadow: elevated
}

/// Whether the darkest tenth of the component's cells lies below `max` (a shadow is the
/// absence of an echo, not a slightly darker seabed).
fn dark_enough(map: &SonarMap, comp: &[usize], max: f64) -> bool {
    if max >= 1.0 {
        return true;
    }
    let mut v: Vec<f32> = comp.iter().map(|&k| map.intensity[k]).collect();
    let k = v.len() / 10;
    let (_, tenth, _) = v.select_nth_unstable_by(k, f32::total_cmp);
    (*tenth as f64) < max
}

/// The parts of `comp` darker than `t`, cleaned by the masks' opening and closing (within
/// the component's bounding box, and kept inside the component).
fn parts_below(map: &SonarMap, comp: &[usize], t: f64) -> Vec<Vec<usize>> {
    let cols = map.cols;
    let (r0, c0) = comp.iter().fold((usize::MAX, usize::MAX), |(r, c), &k| {
        (r.min(k / cols), c.min(k % cols))
    });
    let (r1, c1) = comp
        .iter()
        .fold((0, 0), |(r, c), &k| (r.max(k / cols), c.max(k % cols)));
    // The box with a margin of two cells, so that the opening and closing see the part's
    // edge as the seabed around it, not as the box's end (which would erode it by a cell).
    const PAD: usize = 2;
    let (h, w) = (r1 - r0 + 1 + 2 * PAD, c1 - c0 + 1 + 2 * PAD);
    let local = |k: usize| (k / cols + PAD - r0) * w + (k % cols + PAD - c0);
    let (mut inside, mut dark) = (vec![false; h * w], vec![false; h * w]);
    for &k in comp {
        inside[local(k)] = true;
        dark[local(k)] = (map.intensity[k] as f64) < t;
    }
    let cleaned: Vec<bool> = (open_close(&dark, h, w).into_iter().zip(&inside))
        .map(|(d, &i)| d && i)
        .collect();
    components(&cleaned, h, w)
        .into_iter()
        .map(|part| {
            part.into_iter()
                .map(|l| (l / w + r0 - PAD) * cols + l % w + c0 - PAD)
                .collect()
        })
        .collect()
}

/// Landmarks of one map, with ids from `next_id`, and what became of the candidates.
pub fn detect(
    map: &SonarMap,
    p: &DetectorParams,
    next_id: &mut u64,
) -> (Vec<Landmark>, StageCounts) {
    let (rows, cols, res) = (map.rows, map.cols, map.resolution_m);
    let mut n = StageCounts::default();
    let low = open_close(&threshold(map, p.low_threshold), rows, cols);
    let high = open_close(&threshold(map, p.high_threshold), rows, cols);
    let mut low_keep = vec![false; low.len()];
    for comp in components(&low, rows, cols) {
        n.low_components += 1;
        if geometry(&comp, cols, res, p) == Geometry::Ok {
            n.low_kept += 1;
            for k in comp {
                low_keep[k] = true;
            }
        }
    }
    let unobserved = |k: usize| -> bool {
        let (r, c) = ((k / cols) as i64, (k % cols) as i64);
        [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|(dr, dc)| {
            let (nr, nc) = (r + dr, c + dc);
            nr < 0
                || nc < 0
                || nr as usize >= rows
                || nc as usize >= cols
                || !map.intensity[nr as usize * cols + nc as usize].is_finite()
        })
    };
    let mut out = Vec::new();
    // Candidates and the threshold that cut them out.
    let mut work: Vec<(Vec<usize>, f64)> = (components(&high, rows, cols).into_iter())
        .map(|c| (c, p.high_threshold))
        .collect();
    n.high_components = work.len() as u64;
    while let Some((comp, t)) = work.pop() {
        let shape = geometry(&comp, cols, res, p);
        let darker = t - p.split_step;
        let splits = matches!(shape, Geometry::Large | Geometry::Sparse);
        let may_split = p.split_step > 0.0 && p.max_shadow_intensity < 1.0;
        if splits && may_split && darker >= p.split_floor - 1e-9 {
            let parts = parts_below(map, &comp, darker);
            n.split += 1;
            n.parts += parts.len() as u64;
            work.extend(parts.into_iter().map(|c| (c, darker)));
            continue;
        }
        // A part cut out below t_i,l is its own low-threshold core.
        let cored = t <= p.low_threshold || comp.iter().any(|&k| low_keep[k]);
        let count = match shape {
            Geometry::Small => Some(&mut n.too_small),
            Geometry::Large => Some(&mut n.too_large),
            Geometry::Sparse => Some(&mut n.too_sparse),
            Geometry::Ok if !cored => Some(&mut n.no_low_core),
            Geometry::Ok if comp.iter().any(|&k| unobserved(k)) => Some(&mut n.touches_unobserved),
            Geometry::Ok if !dark_enough(map, &comp, p.max_shadow_intensity) => {
                Some(&mut n.too_bright)
            }
            Geometry::Ok => None,
        };
        if let Some(count) = count {
            *count += 1;
            continue;
        }
        match landmark(map, &comp, p, *next_id) {
            Judged::Landmark(l) => {
                n.landmarks += 1;
                *next_id += 1;
                out.push(l);
            }
            Judged::NoVote => n.no_class_vote += 1,
            Judged::Texture => n.texture += 1,
            Judged::TooLow => n.too_low += 1,
        }
    }
    (out, n)
}

/// A candidate past the masks' tests: a landmark, or why not.
enum Judged {
    Landmark(Landmark),
    NoVote,
    TooLow,
    Texture,
}

/// Steps 3 and 4 on one candidate: class by the swaths' vote, height and position.
fn landmark(map: &SonarMap, comp: &[usize], p: &DetectorParams, id: u64) -> Judged {
    let (cols, res) = (map.cols, map.resolution_m);
    let mut swaths: Vec<u32> = comp
        .iter()
        .flat_map(|&k| map.observers_of(k).iter().copied())
        .collect();
    swaths.sort_unstable();
    swaths.dedup();
    if swaths.is_empty() {
        return Judged::NoVote;
    }
    // The shadow's body: the largest part of the candidate below `max_shadow_intensity`.
    let parts = if p.max_shadow_intensity < 1.0 {
        parts_below(map, comp, p.max_shadow_intensity)
    } else {
        Vec::new()
    };
    let core = parts
        .iter()
        .max_by_key(|c| c.len())
        .filter(|c| !c.is_empty());
    let body: &[usize] = core.map_or(comp, |c| c.as_slice());
    // Middle half of the observing swaths (by time), one more if the count is even.
    let n = swaths.len();
    let (mut a, b) = (n / 4, n - n / 4);
    let mut middle: Vec<u32> = swaths[a..b.max(a + 1)].to_vec();
    if middle.len().is_multiple_of(2) && a > 0 {
        a -= 1;
        middle.insert(0, swaths[a]);
    }
    let centre = swaths[n / 2] as usize;
    let test = Texture {
        window_m: p.texture_window_m,
        run_ratio: p.texture_run_ratio,
        runs: p.texture_runs,
        step_m: p.profile_step_m,
    };
    if test.applies(map, body, centre) {
        return Judged::Texture;
    }
    let votes: Vec<bool> = middle
        .iter()
        .filter_map(|&s| vote(map, body, s as usize, p))
        .collect();
    if votes.is_empty() {
        return Judged::NoVote;
    }
    let elevated = votes.iter().filter(|&&v| v).count() * 2 > votes.len();
    let class = if elevated {
        LandmarkClass::Elevated
    } else {
        LandmarkClass::Lowered
    };
    // Height and position from the middle swath.
    let s = &map.swaths[centre];
    let seen: Vec<usize> = body
        .iter()
        .copied()
        .filter(|&k| map.observers_of(k).contains(&(centre as u32)))
        .collect();
    let cells = if seen.is_empty() { body } else { &seen };
    let range = |k: usize| {
        let (nn, ee) = map.cell_centre(k / cols, k % cols);
        ((nn - s.north_m).powi(2) + (ee - s.east_m).powi(2)).sqrt()
    };
    let near = *cells
        .iter()
        .min_by(|&&x, &&y| range(x).total_cmp(&range(y)))
        .expect("non-empty");
    let far = *cells
        .iter()
        .max_by(|&&x, &&y| range(x).total_cmp(&range(y)))
        .expect("non-empty");
    let (g1, g2) = (range(near), range(far));
    let height = s.altitude_m * (g2 - g1) / g2.max(1e-9);
    if height < p.min_height_m {
        return Judged::TooLow;
    }
    let at = if elevated { near } else { far };
    let (north, east) = map.cell_centre(at / cols, at % cols);
    let (lat, lon, _) = LocalFrame::new(s.lat_deg, s.lon_deg).to_geodetic([
        north - s.north_m,
        east - s.east_m,
        0.0,
    ]);
    let area = comp.len() as f64 * res * res;
    let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
    for &k in comp {
        r0 = r0.min(k / cols);
        r1 = r1.max(k / cols);
        c0 = c0.min(k % cols);
        c1 = c1.max(k % cols);
    }
    Judged::Landmark(Landmark {
        id,
        north_m: north,
        east_m: east,
        lat_deg: lat,
        lon_deg: lon,
        class,
        height_m: height,
        extent_m: ((r1 - r0 + 1).max(c1 - c0 + 1)) as f64 * res,
        area_m2: area,
        observing_swaths: n as u32,
        score: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::SwathPose;
    use sonarflow_runtime::Timestamp;

    /// A 10 m × 30 m map east of a vehicle driving north along east = 0 at 10 m altitude,
    /// reflectance 1, with a boulder's echo (1.8) and shadow (0.05) at 15-16.6 m east and a
    /// patch of seabed 10 % darker (0.9) at 22-24 m east, both 2 m along the track.
    fn scene() -> SonarMap {
        let (rows, cols, res) = (100, 300, 0.1);
        let mut intensity = vec![1.0f32; rows * cols];
        for r in 40..60 {
            for c in 144..150 {
                intensity[r * cols + c] = 1.8;
            }
            for c in 150..166 {
                intensity[r * cols + c] = 0.05;
            }
            for c in 220..240 {
                intensity[r * cols + c] = 0.9;
            }
        }
        let swaths: Vec<SwathPose> = (0..100)
            .map(|k| SwathPose {
                time: Timestamp(k),
                ping_number: k as u64,
                north_m: 9.95 - k as f64 * 0.1,
                east_m: 0.0,
                heading_deg: 180.0,
                altitude_m: 10.0,
                lat_deg: 63.0,
                lon_deg: 10.0,
            })
            .collect();
        // Each cell is seen by the swaths within 1 m along the track (row = swath index).
        let (mut offsets, mut observers) = (vec![0u32], Vec::new());
        for r in 0..rows {
            for _ in 0..cols {
                observers.extend((r.saturating_sub(10)..(r + 10).min(100)).map(|s| s as u32));
                offsets.push(observers.len() as u32);
            }
        }
        SonarMap {
            time: Timestamp(99),
            batch: 0,
            origin_north_m: 10.0,
            origin_east_m: 0.0,
            resolution_m: res,
            rows,
            cols,
            intensity,
            weight: vec![1.0; rows * cols],
            observer_offsets: offsets,
            observers,
            swaths,
        }
    }

    #[test]
    fn a_boulder_is_found_and_a_slightly_darker_patch_is_not() {
        let map = scene();
        let mut id = 0;
        let (found, n) = detect(&map, &DetectorParams::default(), &mut id);
        assert_eq!(found.len(), 1, "{found:?}");
        // Both masks hold the shadow and the patch; the patch is too bright to be a shadow.
        assert_eq!(
            (n.high_components, n.too_bright, n.landmarks),
            (2, 1, 1),
            "{n:?}"
        );
        let ended: u64 = n.fields()[5..].iter().map(|f| f.1).sum();
        assert_eq!(
            ended, n.high_components,
            "every candidate counted once: {n:?}"
        );
        let b = &found[0];
        assert_eq!(b.class, LandmarkClass::Elevated);
        // Elevated: at the shadow's nearest cell; height from the shadow's ground extent,
        // h = H (g2 − g1) / g2 with g1 = 15.0, g2 = 16.6 m (cell centres).
        assert!((b.east_m - 15.05).abs() < 0.11, "east {}", b.east_m);
        assert!((b.north_m - 5.0).abs() < 1.1, "north {}", b.north_m);
        let h = 10.0 * (16.55 - 15.05) / 16.55;
        assert!(
            (b.height_m - h).abs() < 0.05,
            "height {} vs {h}",
            b.height_m
        );
        assert!((b.area_m2 - 3.2).abs() < 0.05, "area {}", b.area_m2);
        // Table I's thresholds alone take the darker patch for a landmark too.
        let paper_only = DetectorParams {
            max_shadow_intensity: 1.0,
            ..DetectorParams::default()
        };
        let (found, n) = detect(&map, &paper_only, &mut id);
        assert_eq!(found.len(), 2, "{found:?}");
        assert_eq!((n.too_bright, n.landmarks), (0, 2), "{n:?}");
        assert!(found.iter().any(|l| (l.east_m - 22.0).abs() < 2.1));
    }

    /// A ripple trough along the track, 0.9 of the seabed and 1.5 m wide, runs through the
    /// boulder's shadow from one end of the map to the other: one component of 17 m² below
    /// t_i,h, too large for t_A,h. At 0.88 the shadow is a part of its own.
    #[test]
    fn a_shadow_running_into_a_dark_stripe_is_split_from_it() {
        let mut map = scene();
        let cols = map.cols;
        for r in 0..map.rows {
            for c in 160..175 {
                let v = &mut map.intensity[r * cols + c];
                *v = v.min(0.9);
            }
        }
        let (found, n) = detect(&map, &DetectorParams::default(), &mut 0);
        assert_eq!(found.len(), 1, "{found:?} {n:?}");
        assert_eq!((n.split, n.parts, n.too_large), (1, 1, 0), "{n:?}");
        assert!(
            (found[0].east_m - 15.05).abs() < 0.11,
            "{}",
            found[0].east_m
        );
        let h = 10.0 * (16.55 - 15.05) / 16.55;
        assert!(
            (found[0].height_m - h).abs() < 0.05,
            "{}",
            found[0].height_m
        );
        let ended: u64 = n.fields()[5..].iter().map(|f| f.1).sum();
        assert_eq!(ended + n.split, n.high_components + n.parts, "{n:?}");
        // Without the split the stripe hides the boulder.
        let whole = DetectorParams {
            split_step: 0.0,
            ..DetectorParams::default()
        };
        let (found, n) = detect(&map, &whole, &mut 0);
        assert!(found.is_empty(), "{found:?}");
        assert_eq!(n.too_large, 1, "{n:?}");
    }

    #[test]
    fn an_echo_after_the_shadow_is_a_hole() {
        // The same scene with the echo behind the shadow: the far wall of a hole.
        let mut map = scene();
        let cols = map.cols;
        for r in 40..60 {
            for c in 144..150 {
                map.intensity[r * cols + c] = 1.0;
            }
            for c in 166..172 {
                map.intensity[r * cols + c] = 1.8;
            }
        }
        let (found, _) = detect(&map, &DetectorParams::default(), &mut 0);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].class, LandmarkClass::Lowered);
        // Lowered: at the shadow's farthest cell.
        assert!(
            (found[0].east_m - 16.55).abs() < 0.11,
            "{}",
            found[0].east_m
        );
    }

    /// The lee sides of steep ripples: dark bands 0.5 m wide every metre along the ray
    /// (2 m along the track each, rows 30-50: 1 m², fill ratio 0.25, height 0.26-0.28 m by
    /// the shadow rule), beyond the boulder's 1.6 m shadow (rows 40-60).
    fn rippled_scene() -> SonarMap {
        let mut map = scene();
        let cols = map.cols;
        for r in 70..90 {
            for band in 0..4 {
                for c in 180 + band * 10..185 + band * 10 {
                    map.intensity[r * cols + c] = 0.1;
                }
            }
        }
        map
    }

    #[test]
    fn ripple_lee_sides_are_texture_and_the_boulder_among_them_is_not() {
        let map = rippled_scene();
        let (found, n) = detect(&map, &DetectorParams::default(), &mut 0);
        // Each band is one dark run among three alike on its ray: texture.
        assert_eq!((n.texture, n.landmarks), (4, 1), "{n:?}");
        assert!((found[0].east_m - 15.05).abs() < 0.11, "{found:?}");
        let ended: u64 = n.fields()[5..].iter().map(|f| f.1).sum();
        assert_eq!(ended + n.split, n.high_components + n.parts, "{n:?}");
        // Without the test every band is a landmark of its own.
        let off = DetectorParams {
            texture_window_m: 0.0,
            ..DetectorParams::default()
        };
        let (found, n) = detect(&map, &off, &mut 0);
        assert_eq!((n.texture, found.len()), (0, 5), "{n:?}");
    }

    #[test]
    fn a_boulder_with_one_neighbour_on_its_ray_is_not_texture() {
        // Two of the bands only: one other run on each band's ray, fewer than texture_runs.
        let mut map = rippled_scene();
        let cols = map.cols;
        for r in 70..90 {
            for c in 200..220 {
                map.intensity[r * cols + c] = 1.0;
            }
        }
        let (found, n) = detect(&map, &DetectorParams::default(), &mut 0);
        assert_eq!((n.texture, found.len()), (0, 3), "{n:?}");
    }

    #[test]
    fn class_height_and_position_come_from_the_shadow_body_not_the_seabed_it_touches() {
        // Seabed just under t_i,h (0.97) joins the shadow for 1.5 m beyond its far end, as
        // the seabed after a shadow does once the luminance fit no longer lifts it: the
        // candidate's far end moves, the shadow body's does not.
        let mut map = scene();
        let cols = map.cols;
        for r in 45..55 {
            for c in 166..181 {
                map.intensity[r * cols + c] = 0.97;
            }
        }
        let (found, _) = detect(&map, &DetectorParams::default(), &mut 0);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].class, LandmarkClass::Elevated);
        let h = 10.0 * (16.55 - 15.05) / 16.55;
        assert!(
            (found[0].height_m - h).abs() < 0.05,
            "{}",
            found[0].height_m
        );
        // The candidate itself is the larger: shadow plus seabed.
        assert!(found[0].area_m2 > 3.2 + 1.0, "{}", found[0].area_m2);
    }
}
