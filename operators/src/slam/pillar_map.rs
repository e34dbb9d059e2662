//! The pillar mapping of *Underwater feature extraction and pillar mapping*, Section IV: a map
//! of pillar centres with confidence intensities, scans aligned to it by ICP, and the map
//! updated from the aligned scan.
//!
//! Per scan (pillar measurements already in the odometry frame):
//! 1. The measurements are moved into the map frame by the correction so far (the frame
//!    offset the paper keeps as the filter's bias, eqs. 19-34; see `slam.pillar_map`'s docs).
//! 2. Data association (IV-A): map pillars with intensity below ε_m are left out; measurements
//!    further than d_m from every remaining map pillar are left out; the rest are paired one
//!    to one with the least total distance (the Hungarian method, [`assign`]).
//! 3. ICP (IV-B) on the associated sets: each map pillar takes its nearest measurement, the
//!    rigid transform of least squared error (closed form in 2-D) moves the measurements, and
//!    that repeats until the move is below a tolerance or for a fixed number of iterations.
//!    The alignment is a success when at least `min_pairs` pairs remain and their RMS is below
//!    `icp_max_rms_m`; a success updates the correction.
//! 4. Map update (IV-C) with the aligned scan: measurements paired one to one with map pillars
//!    within d_a raise those pillars' intensity (and join their hits, whose mean is the
//!    centre); an unpaired hypothesis with a measurement within d_u is lowered (as printed:
//!    a hypothesis next to a measurement that went elsewhere is taken for a duplicate);
//!    unpaired measurements become hypotheses with an intensity between ε_l and ε_h. A pillar
//!    above ε_h is fixed for good; a hypothesis below ε_l is removed.

use std::f64::consts::{PI, TAU};

/// A rigid 2-D transform of (north, east) points: rotation by `theta` (clockwise, as a
/// heading turns) then translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    pub theta: f64,
    pub t: [f64; 2],
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid {
        theta: 0.0,
        t: [0.0, 0.0],
    };

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [
            p[0] * c - p[1] * s + self.t[0],
            p[0] * s + p[1] * c + self.t[1],
        ]
    }

    /// `self` after `first`.
    pub fn after(&self, first: &Rigid) -> Rigid {
        Rigid {
            theta: wrap(self.theta + first.theta),
            t: self.apply(first.t),
        }
    }

    /// A pose (north, east, heading) moved by the transform.
    pub fn pose(&self, p: [f64; 3]) -> [f64; 3] {
        let q = self.apply([p[0], p[1]]);
        [q[0], q[1], wrap(p[2] + self.theta)]
    }
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The rigid transform of least squared error taking `from[i]` to `to[i]` (Kabsch in 2-D);
/// translation only for one pair.
pub fn fit_rigid(from: &[[f64; 2]], to: &[[f64; 2]]) -> Rigid {
    let n = from.len().min(to.len());
    if n == 0 {
        return Rigid::IDENTITY;
    }
    let mean = |v: &[[f64; 2]]| {
        let s = v[..n]
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        [s[0] / n as f64, s[1] / n as f64]
    };
    let (ma, mb) = (mean(from), mean(to));
    let theta = if n == 1 {
        0.0
    } else {
        let (mut c, mut s) = (0.0, 0.0);
        for k in 0..n {
            let a = [from[k][0] - ma[0], from[k][1] - ma[1]];
            let b = [to[k][0] - mb[0], to[k][1] - mb[1]];
            c += a[0] * b[0] + a[1] * b[1];
            s += a[0] * b[1] - a[1] * b[0];
        }
        s.atan2(c)
    };
    let r = Rigid { theta, t: [0.0; 2] };
    let ra = r.apply(ma);
    Rigid {
        theta,
        t: [mb[0] - ra[0], mb[1] - ra[1]],
    }
}

/// The one-to-one pairing of rows and columns with the least total cost (Hungarian method,
/// O(n²m)); pairs costing more than `cap` are not made. Returns (row, column) pairs.
pub fn assign(cost: &[Vec<f64>], cap: f64) -> Vec<(usize, usize)> {
    let rows = cost.len();
    let cols = cost.first().map_or(0, Vec::len);
    if rows == 0 || cols == 0 {
        return Vec::new();
    }
    // Square, with a pair over the cap priced as "no pair" (cap + 1 each way keeps real pairs
    // preferred).
    let n = rows.max(cols);
    let big = cap + 1.0;
    let c = |i: usize, j: usize| {
        if i < rows && j < cols && cost[i][j] <= cap {
            cost[i][j]
        } else {
            big
        }
    };
    let (mut u, mut v) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    let (mut p, mut way) = (vec![0usize; n + 1], vec![0usize; n + 1]);
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let (mut delta, mut j1) = (f64::INFINITY, 0);
            for j in 1..=n {
                if !used[j] {
                    let cur = c(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    (1..=n)
        .filter_map(|j| {
            let (i, j) = (p[j] - 1, j - 1);
            (i < rows && j < cols && cost[i][j] <= cap).then_some((i, j))
        })
        .collect()
}

/// The mapper's parameters (names as in the paper where it names them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// ε_m: least intensity of a map pillar ICP aligns to.
    pub eps_m: f64,
    /// d_m: measurements further than this from every map pillar are left out of ICP.
    pub gate_m: f64,
    /// d_a: the map update pairs within this distance.
    pub assoc_m: f64,
    /// d_u: an unpaired hypothesis with a measurement within this distance is lowered.
    pub unassoc_m: f64,
    /// ε_l, ε_h: below, a hypothesis is removed; above, a pillar is fixed.
    pub eps_low: f64,
    pub eps_high: f64,
    /// A new hypothesis's intensity, and the rise and fall per scan.
    pub initial: f64,
    pub increase: f64,
    pub decrease: f64,
    pub icp_iterations: usize,
    pub icp_tolerance_m: f64,
    pub icp_max_rms_m: f64,
    pub min_pairs: usize,
    /// Below this many pairs ICP estimates a translation only (two pillars 1.6 m apart fix
    /// a rotation poorly, and the compass holds the heading).
    pub rotation_pairs: usize,
    /// An alignment that would turn or move the scan further than these is refused.
    pub max_rotation_rad: f64,
    pub max_translation_m: f64,
    /// Two map pillars closer than this are one (merged after each update).
    pub merge_m: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            eps_m: 0.5,
            gate_m: 1.5,
            assoc_m: 0.8,
            unassoc_m: 1.2,
            eps_low: 0.1,
            eps_high: 0.9,
            initial: 0.3,
            increase: 0.1,
            decrease: 0.1,
            icp_iterations: 30,
            icp_tolerance_m: 1e-4,
            icp_max_rms_m: 0.5,
            min_pairs: 2,
            rotation_pairs: 3,
            max_rotation_rad: 5f64.to_radians(),
            max_translation_m: 1.5,
            merge_m: 1.0,
        }
    }
}

/// A pillar of the map.
#[derive(Clone, Debug, PartialEq)]
pub struct Pillar {
    pub centre: [f64; 2],
    pub intensity: f64,
    pub fixed: bool,
    /// The measurements the pillar took, map frame: all of them up to [`MAX_HITS`], then the
    /// most recent (between `MAX_HITS` and twice that), so a long live run keeps each pillar's
    /// memory and its update bounded. A pier does not move: recent hits are as good as old.
    pub hits: Vec<[f64; 2]>,
}

/// Hits a pillar keeps at least; at twice this many the oldest half goes.
pub const MAX_HITS: usize = 4096;

impl Pillar {
    /// Adds hits, dropping the oldest beyond the bound (see [`Pillar::hits`]).
    fn add_hits(&mut self, new: impl IntoIterator<Item = [f64; 2]>) {
        self.hits.extend(new);
        if self.hits.len() >= 2 * MAX_HITS {
            let excess = self.hits.len() - MAX_HITS;
            self.hits.drain(..excess);
        }
    }

    /// The centre is the mean of the hits.
    fn recentre(&mut self) {
        let n = self.hits.len().max(1) as f64;
        let s = (self.hits.iter()).fold([0.0, 0.0], |a, h| [a[0] + h[0], a[1] + h[1]]);
        self.centre = [s[0] / n, s[1] / n];
    }
}

/// What one scan did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The ICP transform found this scan (None: too few pairs or too large a residual).
    pub icp: Option<Rigid>,
    pub pairs: usize,
}

/// The map and the correction from the odometry frame to the map's.
#[derive(Clone, Debug, PartialEq)]
pub struct PillarMapper {
    pub params: Params,
    pub pillars: Vec<Pillar>,
    pub correction: Rigid,
}

impl PillarMapper {
    pub fn new(params: Params) -> PillarMapper {
        PillarMapper {
            params,
            pillars: Vec::new(),
            correction: Rigid::IDENTITY,
        }
    }

    /// Step 2: the pairs (measurement, map pillar) ICP works on.
    fn associate(&self, scan: &[[f64; 2]]) -> Vec<(usize, usize)> {
        let p = &self.params;
        let strong: Vec<usize> = (0..self.pillars.len())
            .filter(|&k| self.pillars[k].intensity >= p.eps_m)
            .collect();
        let cost: Vec<Vec<f64>> = scan
            .iter()
            .map(|q| {
                strong
                    .iter()
                    .map(|&k| dist(*q, self.pillars[k].centre))
                    .collect()
            })
            .collect();
        assign(&cost, p.gate_m)
            .into_iter()
            .map(|(i, j)| (i, strong[j]))
            .collect()
    }

    /// Step 3: ICP of the paired measurements onto their map pillars.
    fn icp(&self, scan: &[[f64; 2]], pairs: &[(usize, usize)]) -> Option<Rigid> {
        let p = &self.params;
        if pairs.len() < p.min_pairs {
            return None;
        }
        let map: Vec<[f64; 2]> = pairs.iter().map(|&(_, k)| self.pillars[k].centre).collect();
        let mut moved: Vec<[f64; 2]> = pairs.iter().map(|&(i, _)| scan[i]).collect();
        let original = moved.clone();
        let mut total = Rigid::IDENTITY;
        let mut rms = f64::INFINITY;
        for _ in 0..p.icp_iterations {
            // Each map pillar takes its nearest (moved) measurement.
            let nearest: Vec<usize> = map
                .iter()
                .map(|m| {
                    (0..moved.len())
                        .min_by(|&a, &b| dist(*m, moved[a]).total_cmp(&dist(*m, moved[b])))
                        .expect("pairs are not empty")
                })
                .collect();
            let from: Vec<[f64; 2]> = nearest.iter().map(|&k| moved[k]).collect();
            let step = if pairs.len() < p.rotation_pairs {
                let n = from.len() as f64;
                let t = from.iter().zip(&map).fold([0.0, 0.0], |a, (f, m)| {
                    [a[0] + (m[0] - f[0]) / n, a[1] + (m[1] - f[1]) / n]
                });
                Rigid { theta: 0.0, t }
            } else {
                fit_rigid(&from, &map)
            };
            total = step.after(&total);
            moved = original.iter().map(|q| total.apply(*q)).collect();
            let shift = from
                .iter()
                .map(|q| dist(*q, step.apply(*q)))
                .fold(0.0, f64::max);
            rms = (nearest
                .iter()
                .zip(&map)
                .map(|(&k, m)| dist(moved[k], *m).powi(2))
                .sum::<f64>()
                / map.len() as f64)
                .sqrt();
            if shift < p.icp_tolerance_m {
                break;
            }
        }
        // How far the alignment moves the paired measurements (a rotation about the frame's
        // origin is a large translation, so it is judged on the points).
        let moved_m = original
            .iter()
            .map(|q| dist(*q, total.apply(*q)))
            .fold(0.0, f64::max);
        let ok = rms <= p.icp_max_rms_m
            && total.theta.abs() <= p.max_rotation_rad
            && moved_m <= p.max_translation_m;
        ok.then_some(total)
    }

    /// Step 4 with the measurements already in the map frame.
    fn update(&mut self, scan: &[[f64; 2]]) {
        let p = self.params;
        let cost: Vec<Vec<f64>> = scan
            .iter()
            .map(|q| self.pillars.iter().map(|m| dist(*q, m.centre)).collect())
            .collect();
        let pairs = assign(&cost, p.assoc_m);
        let mut paired_map = vec![false; self.pillars.len()];
        let mut paired_scan = vec![false; scan.len()];
        for &(i, k) in &pairs {
            paired_map[k] = true;
            paired_scan[i] = true;
            let m = &mut self.pillars[k];
            m.intensity = (m.intensity + p.increase).min(1.0);
            m.fixed |= m.intensity > p.eps_high;
            m.add_hits([scan[i]]);
            m.recentre();
        }
        for (k, m) in self.pillars.iter_mut().enumerate() {
            let near = scan.iter().any(|q| dist(*q, m.centre) < p.unassoc_m);
            if !paired_map[k] && !m.fixed && near {
                m.intensity -= p.decrease;
            }
        }
        self.pillars.retain(|m| m.fixed || m.intensity >= p.eps_low);
        for (i, q) in scan.iter().enumerate() {
            if !paired_scan[i] {
                self.pillars.push(Pillar {
                    centre: *q,
                    intensity: p.initial,
                    fixed: false,
                    hits: vec![*q],
                });
            }
        }
        self.merge();
    }

    /// Pillars closer than `merge_m` become one: the hits joined, the centre their mean, the
    /// higher intensity, fixed if either was. (The paper is silent; without it a pillar first
    /// seen from two places can stay two hypotheses that share its measurements.)
    fn merge(&mut self) {
        let d = self.params.merge_m;
        let mut k = 0;
        while k < self.pillars.len() {
            let near = (k + 1..self.pillars.len())
                .find(|&j| dist(self.pillars[k].centre, self.pillars[j].centre) < d);
            let Some(j) = near else {
                k += 1;
                continue;
            };
            let other = self.pillars.swap_remove(j);
            let m = &mut self.pillars[k];
            m.add_hits(other.hits);
            m.intensity = m.intensity.max(other.intensity);
            m.fixed |= other.fixed;
            m.recentre();
        }
    }

    /// One scan's pillar measurements in the odometry frame (see [`Mode`]); `gain` is the share
    /// of an alignment the pose takes (the Kalman gain of the sonar's measurement against the
    /// filter's uncertainty, eqs. 28-29; 1 takes it whole). A scan that had pairs enough but
    /// failed to align does not update the map (Section IV-C updates it "given a successful
    /// ICP alignment"); one with too few pairs to try (a new stretch of pier) does. Returns
    /// what ICP found and the transform that gives the scan's pose in the map frame.
    pub fn step(&mut self, odometry: &[[f64; 2]], mode: Mode, gain: f64) -> (Step, Rigid) {
        let base = match mode {
            Mode::Compose => self.correction,
            Mode::Absolute | Mode::Corrected => Rigid::IDENTITY,
        };
        let guess: Vec<[f64; 2]> = odometry.iter().map(|q| base.apply(*q)).collect();
        let pairs = self.associate(&guess);
        let icp = self.icp(&guess, &pairs);
        let share = icp.map_or(Rigid::IDENTITY, |t| Rigid {
            theta: gain * t.theta,
            t: [gain * t.t[0], gain * t.t[1]],
        });
        let fused = share.after(&base);
        if mode == Mode::Compose {
            self.correction = fused;
        }
        if icp.is_some() || pairs.len() < self.params.min_pairs {
            let placed = match mode {
                Mode::Compose => fused,
                Mode::Absolute => Rigid::IDENTITY,
                Mode::Corrected => icp.unwrap_or(Rigid::IDENTITY),
            };
            let aligned: Vec<[f64; 2]> = odometry.iter().map(|q| placed.apply(*q)).collect();
            self.update(&aligned);
        }
        let step = Step {
            icp,
            pairs: pairs.len(),
        };
        (step, fused)
    }
}

/// Which frame the scans come in and the map is kept in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Relative odometry (dead reckoning, which drifts): the correction so far moves each scan,
    /// ICP's share is added to it, and the map takes the scan where the corrected estimate
    /// puts it (the paper's bias, kept here).
    Compose,
    /// Absolute odometry (USBL, whose errors do not grow): the map is kept in the filter's
    /// frame and takes every scan where the filter puts it, so its pillars average the
    /// filter's errors away; ICP's share corrects each scan's pose and nothing accumulates
    /// (a correction kept from scan to scan would let the map and the correction drift
    /// together, a direction no measurement sees).
    Absolute,
    /// The scans come already corrected (the filter takes the corrections by feedback, the
    /// paper's loop): ICP's alignment places the scan in the map, as Section IV-C does.
    Corrected,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hungarian_method_finds_the_least_total_and_respects_the_cap() {
        // Greedy takes (0,0) = 1 and then (1,1) = 10: total 11; the best is 2 + 3 = 5.
        let cost = vec![vec![1.0, 2.0], vec![3.0, 10.0]];
        let mut a = assign(&cost, 100.0);
        a.sort_unstable();
        assert_eq!(a, [(0, 1), (1, 0)]);
        // Rectangular, and a row whose every cost is over the cap stays unpaired.
        let cost = vec![
            vec![0.5, 9.0, 9.0],
            vec![9.0, 9.0, 9.0],
            vec![9.0, 0.2, 9.0],
        ];
        let mut a = assign(&cost, 1.0);
        a.sort_unstable();
        assert_eq!(a, [(0, 0), (2, 1)]);
    }

    #[test]
    fn kabsch_recovers_a_rotation_and_translation() {
        let t = Rigid {
            theta: 0.1,
            t: [1.0, -0.5],
        };
        let from = [[0.0, 0.0], [4.0, 1.0], [-2.0, 3.0]];
        let to: Vec<[f64; 2]> = from.iter().map(|p| t.apply(*p)).collect();
        let f = fit_rigid(&from, &to);
        assert!(
            (f.theta - 0.1).abs() < 1e-12 && dist(f.t, t.t) < 1e-12,
            "{f:?}"
        );
    }

    #[test]
    fn icp_brings_a_shifted_scan_back_and_the_map_confirms_its_pillars() {
        let truth = [[0.0, 0.0], [0.0, 8.5], [1.6, 0.0], [1.6, 8.5], [-1.0, -1.5]];
        let mut m = PillarMapper::new(Params::default());
        for _ in 0..6 {
            m.step(&truth, Mode::Compose, 1.0);
        }
        assert_eq!(m.pillars.len(), 5);
        assert!(m.pillars.iter().all(|p| p.intensity >= 0.5));
        // Odometry drifted by 0.6 m and 2°: ICP moves the scan back onto the map.
        let drift = Rigid {
            theta: 2f64.to_radians(),
            t: [0.6, -0.3],
        };
        let seen: Vec<[f64; 2]> = truth.iter().map(|p| drift.apply(*p)).collect();
        let (s, _) = m.step(&seen, Mode::Compose, 1.0);
        assert_eq!(s.pairs, 5);
        let back: Vec<[f64; 2]> = seen.iter().map(|p| m.correction.apply(*p)).collect();
        for (b, t) in back.iter().zip(&truth) {
            assert!(dist(*b, *t) < 1e-6, "{b:?} {t:?}");
        }
        assert_eq!(m.pillars.len(), 5);
    }

    #[test]
    fn two_hypotheses_of_one_pillar_are_merged_and_a_pair_is_not() {
        let mut m = PillarMapper::new(Params::default());
        let at = |c: [f64; 2], hits: usize, intensity: f64| Pillar {
            centre: c,
            intensity,
            fixed: false,
            hits: vec![c; hits],
        };
        m.pillars = vec![
            at([0.0, 0.0], 3, 0.4),
            at([1.6, 0.0], 2, 0.6),
            at([0.0, 0.5], 1, 0.7),
        ];
        m.update(&[]);
        assert_eq!(m.pillars.len(), 2, "{:?}", m.pillars);
        let p = &m.pillars[0];
        assert_eq!(p.hits.len(), 4);
        assert!(
            (p.centre[1] - 0.125).abs() < 1e-12 && p.intensity == 0.7,
            "{p:?}"
        );
        assert_eq!(m.pillars[1].centre, [1.6, 0.0]);
    }

    #[test]
    fn a_pillar_seen_for_hours_keeps_a_bounded_number_of_hits() {
        let mut m = PillarMapper::new(Params::default());
        // 20 000 scans of one pillar, its early hits 0.1 m off: the centre follows the kept ones.
        for k in 0..20_000 {
            let q = if k < 1000 { [0.1, 0.0] } else { [0.0, 0.0] };
            m.update(&[q]);
        }
        assert_eq!(m.pillars.len(), 1);
        let p = &m.pillars[0];
        assert!(
            (MAX_HITS..2 * MAX_HITS).contains(&p.hits.len()),
            "{}",
            p.hits.len()
        );
        assert!(p.centre[0].abs() < 1e-12, "{:?}", p.centre);
    }

    #[test]
    fn a_spurious_hypothesis_next_to_a_pillar_fades_and_is_removed() {
        let mut m = PillarMapper::new(Params::default());
        m.step(&[[0.0, 0.0]], Mode::Compose, 1.0);
        m.step(&[[0.0, 0.0], [0.0, 1.0]], Mode::Compose, 1.0);
        assert_eq!(m.pillars.len(), 2);
        for _ in 0..3 {
            m.step(&[[0.0, 0.0]], Mode::Compose, 1.0);
        }
        assert_eq!(m.pillars.len(), 1, "{:?}", m.pillars);
        assert!(m.pillars[0].fixed || m.pillars[0].intensity > 0.5);
    }
}
