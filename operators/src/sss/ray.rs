//! Sampling a map along a swath's acoustic ray (the across-track line from the swath's
//! position through a candidate): its ground ranges and values, for the class vote, and the
//! ripple-texture test of the shadow detector ([`super::detector`]).

use crate::msg::SonarMap;

/// The nearest and farthest ground range of `cells` from swath `swath`, and the bearing from
/// the swath to their centroid (radians clockwise from north); None without cells.
pub fn seen_from(map: &SonarMap, cells: &[usize], swath: usize) -> Option<(f64, f64, f64)> {
    if cells.is_empty() {
        return None;
    }
    let s = &map.swaths[swath];
    let (sn, se) = (s.north_m, s.east_m);
    let (mut g1, mut g2, mut cn, mut ce) = (f64::INFINITY, 0.0f64, 0.0, 0.0);
    for &k in cells {
        let (n, e) = map.cell_centre(k / map.cols, k % map.cols);
        let g = ((n - sn).powi(2) + (e - se).powi(2)).sqrt();
        g1 = g1.min(g);
        g2 = g2.max(g);
        cn += n;
        ce += e;
    }
    let len = cells.len() as f64;
    Some((g1, g2, (ce / len - se).atan2(cn / len - sn)))
}

/// The map's intensity `g` metres from `from` (north, east) along bearing `dir` (radians
/// clockwise from north); NaN outside the map or in an unobserved cell.
pub fn on_ray(map: &SonarMap, from: (f64, f64), dir: f64, g: f64) -> f64 {
    let (n, e) = (from.0 + g * dir.cos(), from.1 + g * dir.sin());
    let r = ((map.origin_north_m - n) / map.resolution_m).floor();
    let c = ((e - map.origin_east_m) / map.resolution_m).floor();
    if r >= 0.0 && c >= 0.0 && (r as usize) < map.rows && (c as usize) < map.cols {
        map.intensity[r as usize * map.cols + c as usize] as f64
    } else {
        f64::NAN
    }
}

/// The ripple-texture test's parameters (`sss.landmarks`' `texture_*` and `profile_step_m`).
pub struct Texture {
    pub window_m: f64,
    pub run_ratio: f64,
    pub runs: usize,
    /// Spacing of the ray's samples, metres.
    pub step_m: f64,
}

impl Texture {
    /// Whether the candidate is one dark run among `runs` or more alike (each at least
    /// `run_ratio` times its own) along the middle swath's ray. The lee sides of sand ripples
    /// steep enough to lie nearly unlit (a 1 m ripple of 5 cm amplitude slopes at 17°) are dark
    /// runs as long as a small object's shadow, repeated every wavelength; an object's shadow
    /// is the one long run on its ray. The ray through the candidate's centroid is sampled
    /// every `step_m` from `window_m` before its nearest cell to as far beyond its farthest; a
    /// run is a stretch of samples darker than halfway between the seabed (1) and the
    /// candidate's median (unobserved samples end a run). The candidate's run is the longest
    /// one within its ground ranges.
    pub fn applies(&self, map: &SonarMap, cells: &[usize], swath: usize) -> bool {
        if self.window_m <= 0.0 || self.runs == 0 || cells.is_empty() {
            return false;
        }
        let Some((g1, g2, dir)) = seen_from(map, cells, swath) else {
            return false;
        };
        let s = &map.swaths[swath];
        let (sn, se) = (s.north_m, s.east_m);
        // Dark: below halfway between the seabed (1) and the candidate's median.
        let mut own_levels: Vec<f32> = cells.iter().map(|&k| map.intensity[k]).collect();
        let mid = own_levels.len() / 2;
        let (_, median, _) = own_levels.select_nth_unstable_by(mid, f32::total_cmp);
        let level = 0.5 * (1.0 + *median as f64);
        let step = self.step_m;
        let from = (g1 - self.window_m).max(0.0);
        let samples = ((g2 + self.window_m - from) / step).ceil() as usize + 1;
        // Runs as (first, last) ground range.
        let mut runs: Vec<(f64, f64)> = Vec::new();
        let mut open: Option<f64> = None;
        for i in 0..samples {
            let g = from + i as f64 * step;
            let dark = on_ray(map, (sn, se), dir, g) < level; // false for NaN
            match (dark, open) {
                (true, None) => open = Some(g),
                (false, Some(a)) => {
                    runs.push((a, g - step));
                    open = None;
                }
                _ => {}
            }
        }
        if let Some(a) = open {
            runs.push((a, from + (samples - 1) as f64 * step));
        }
        let length = |r: &(f64, f64)| r.1 - r.0 + step;
        let within = |r: &(f64, f64)| r.1 >= g1 && r.0 <= g2;
        let own = runs
            .iter()
            .filter(|r| within(r))
            .map(length)
            .fold(0.0, f64::max);
        if own <= 0.0 {
            return false;
        }
        let alike = runs
            .iter()
            .filter(|r| !within(r) && length(r) >= self.run_ratio * own)
            .count();
        alike >= self.runs
    }
}
