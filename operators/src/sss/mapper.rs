//! Computationally efficient probabilistic map generation (*Side-scan sonar based landmark
//! detection for underwater vehicles*, Section IV, eq. 2-8, Algorithm 1).
//!
//! Each swath has a deterministic slant range and a Gaussian azimuth, σ = α_h / 2 (eq. 2). A
//! cell's observation probability is the Gaussian mass between the smallest and largest azimuth
//! of its four corners (eq. 3); cells with P ≥ ε are observed by the swath (eq. 4). The cells of
//! a swath are found by a flood fill per side seeded at the first cell beyond the blind zone,
//! so per-swath work is proportional to the cells it touches. Corner geometry is computed once
//! per corner and shared between neighbouring cells. Ahead of the fill, for the thin strip
//! around the acoustic axis that holds every cell and corner the fill can reach (see
//! [`Strip`]), the corners, their intensities and the cells' probabilities are computed in
//! runs along grid lines, by loops vectorised for the widest instruction set the CPU has
//! ([`super::corners`], [`crate::simd`]), with the scalar code's bits; the fill then runs over
//! the strip span by span, and enters the cells it reached into the map. Should a fill ever
//! leave its strip, that side is redone by the general fill, cell by cell, with corners through
//! a small cache; both evaluate, accept and enter exactly the same cells (tested bit for bit).
//! Per-swath stamps mark the cells already queued, so nothing is reset between swaths. Φ and the
//! corner azimuth come from [`super::fastmath`] (exact to about 1e-11 where they matter). A
//! cell's value from one swath is the mean of its corners' intensities, each linearly
//! interpolated between bins at slant range √(ground² + altitude²)
//! (eq. 5); cells accumulate probability-weighted values (eq. 6, 7) and the map is their ratio
//! (eq. 8). Last, unobserved cells inside the swept area that some swath saw with 0 < P < ε
//! are filled with the mean of their k nearest observed cells within a distance (kNN gap fill).
//!
//! Bin `i` is taken to lie at slant range `(i + 0.5) δ_s` (its centre); eq. (5)'s floor/ceil
//! interpolation is applied to `r / δ_s − 0.5`.

mod finish;
mod strip;
mod sums;

use strip::Strip;
use sums::{accumulate, Observed, Sums, Touched};

use super::corners::{cell_probability, Bins, CornerMath, CornerRuns, Frame, Swept, PENDING};
use super::fastmath::NormalCdf;
use super::geometry::first_bottom_returns;
pub use super::grid::Grid;
pub use super::knn_map::map_knn;
use crate::msg::{SidescanPing, SonarMap, SwathPose};
use crate::simd::Isa;
use std::f64::consts::FRAC_PI_2;

/// Parameters of the mapper and of `sss.map` (Table I; Section V for the batches). The sonar's
/// geometry (α_h, β, α_v, lever arm) comes with the pings.
#[derive(Clone, Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct MapParams {
    /// Map resolution δ_m, metres, in (0, 10]. Table I: 0.1.
    pub resolution_m: f64,
    /// Observation probability threshold ε, in [0, 1). Table I: 0.1.
    pub probability_threshold: f64,
    /// Neighbours of the kNN gap fill (or, for `method = "knn"`, of the map itself), in
    /// [1, 64]. Default 2.
    pub knn_k: usize,
    /// Largest distance to those neighbours, metres. Default 0.2.
    pub knn_max_distance_m: f64,
    /// Swaths per map, in [2, 100000]. Section V: 100.
    pub batch_swaths: usize,
    /// Fraction of a batch shared with the next one, in [0, 1). Section V: 0.5.
    pub overlap: f64,
    /// "proposed" (the paper's, default), "original" (every cell against every swath, its
    /// reference [11]) or "knn" (k nearest bins, its reference [20]).
    pub method: Method,
    /// The largest map of one batch, cells, in [1, 10⁹]. Default 25 000 000 (500 m × 500 m at
    /// 0.1 m, about 1 GB of working arrays; a batch of 100 swaths of a 50 m range takes about
    /// 0.3 million). A batch whose swaths would need more (a position far off the others',
    /// as a bad fix in a log gives) is not mapped: counted, with a warning naming the swath.
    pub max_map_cells: u64,
}

impl Default for MapParams {
    fn default() -> Self {
        MapParams {
            resolution_m: 0.1,
            probability_threshold: 0.1,
            knn_k: 2,
            knn_max_distance_m: 0.2,
            batch_swaths: 100,
            overlap: 0.5,
            method: Method::Proposed,
            max_map_cells: 25_000_000,
        }
    }
}

/// Why a batch has no map.
#[derive(Debug, PartialEq)]
pub enum Unmapped {
    /// No ping has a finite position.
    NoPosition,
    /// Its grid would exceed `max_map_cells`.
    TooLarge(String),
}

/// The grid `map_batch_in` maps a batch on, unless it would exceed `params.max_map_cells`:
/// then what it would need, and the swath farthest from the batch's median position (the
/// likely bad fix), are named.
pub fn batch_grid(pings: &[&SidescanPing], params: &MapParams) -> Result<Grid, Unmapped> {
    let grid = Grid::around_swaths(pings, params.resolution_m, horizontal_opening_rad(pings))
        .ok_or(Unmapped::NoPosition)?;
    let cells = grid.rows as f64 * grid.cols as f64;
    if cells <= params.max_map_cells as f64 {
        return Ok(grid);
    }
    let median = |f: fn(&crate::msg::NavState) -> f64| {
        let mut v: Vec<f64> = pings.iter().filter_map(|p| p.nav.as_ref()).map(f).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let (mn, me) = (median(|n| n.north_m), median(|n| n.east_m));
    let far = pings
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.nav.as_ref().map(|n| (i, p, n)))
        .map(|(i, p, n)| (i, p, n, (n.north_m - mn).hypot(n.east_m - me)))
        .max_by(|a, b| a.3.total_cmp(&b.3));
    let swath = far.map_or(String::new(), |(i, p, n, d)| {
        format!(
            "; its swath {i} (time {:.3} s) lies {d:.0} m from the batch's median position, at north {:.1} m, east {:.1} m",
            p.time.0 as f64 * 1e-9,
            n.north_m,
            n.east_m
        )
    });
    Err(Unmapped::TooLarge(format!(
        "a batch of {} swaths would need a {} x {} cell map ({cells:.3e} cells, max_map_cells = {}){swath}",
        pings.len(),
        grid.rows,
        grid.cols,
        params.max_map_cells
    )))
}

/// α_h of a batch, radians: its first ping's (a batch comes from one sonar).
pub fn horizontal_opening_rad(pings: &[&SidescanPing]) -> f64 {
    let deg = pings.first().map_or(
        crate::msg::SidescanGeometry::default().horizontal_opening_deg,
        |p| p.sensor.horizontal_opening_deg,
    );
    deg.to_radians()
}

/// Counters of how often the equations were evaluated (the paper's Table III).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct EquationCounts {
    pub eq3: u64,
    pub eq5: u64,
    pub eq8: u64,
}

/// eq. (2)-(3): probability that a beam with Gaussian azimuth σ observes the azimuth interval.
pub fn observation_probability(theta_min: f64, theta_max: f64, sigma: f64) -> f64 {
    let phi = NormalCdf::get();
    phi.eval(theta_max / sigma) - phi.eval(theta_min / sigma) // eq. (3) with p(θ) of eq. (2)
}

/// A swath ready for mapping: pose and the two sides.
struct SwathGeom<'a> {
    n: f64,
    e: f64,
    heading: f64,
    cos_h: f64,
    sin_h: f64,
    /// Transducer altitude per side (port, starboard).
    alt: [f64; 2],
    /// Squared ground range of the first bottom return and of the maximum range, per side.
    g2_fbr: [f64; 2],
    g2_max: [f64; 2],
    /// Ground range of the first bottom return per side.
    g_fbr: [f64; 2],
    /// Slant range of the first bottom return per side.
    r_fbr: [f64; 2],
    bins: [&'a [f32]; 2],
    bin_m: f64,
    /// Per side, for the corner computation.
    frames: [Frame; 2],
}

/// Entries of the corner cache (then four scratch slots).
const CORNER_CACHE: usize = 1 << 14;

/// Whether a ping can be mapped: navigation with a finite position and altitude, a finite
/// heading, roll and pitch where given, and a finite range over bins of positive size.
pub fn mappable(ping: &SidescanPing) -> bool {
    let Some(nav) = ping.nav.as_ref() else {
        return false;
    };
    let finite = |x: Option<f64>| x.is_none_or(f64::is_finite);
    nav.altitude_m.is_some_and(f64::is_finite)
        && nav.north_m.is_finite()
        && nav.east_m.is_finite()
        && [nav.heading_deg, nav.roll_deg, nav.pitch_deg]
            .into_iter()
            .all(finite)
        && ping.range_m.is_finite()
        && ping.bin_size_m > 0.0
}

impl SwathGeom<'_> {
    /// One side's bins for eq. (5).
    fn bins(&self, side: usize) -> Bins<'_> {
        Bins {
            bins: self.bins[side],
            alt2: self.alt[side] * self.alt[side],
            r_fbr: self.r_fbr[side],
            bin_m: self.bin_m,
        }
    }

    fn swept(&self, side: usize) -> Swept {
        Swept {
            g2_fbr: self.g2_fbr[side],
            g2_max: self.g2_max[side],
        }
    }
}

/// The mapper's working arrays. A stream of batches hands them from one map to the next
/// ([`ProbabilisticMapper::with_workspace`], [`ProbabilisticMapper::finish_reusing`]), so
/// memory is allocated once rather than per map. Between maps `vp`, `observations` and
/// `faint` are all zero and every row's [`Touched`] is empty: the end of a map clears the
/// cells it touched (each row's touched columns, and `faint_cells`), and the stamps in
/// `visited` and `corner_key` only grow, so no array is reset as a whole.
#[derive(Default)]
pub struct Workspace {
    /// V(q) and P(q) of each cell, side by side (one cache line for both).
    vp: Vec<[f64; 2]>,
    /// Per grid row, the columns that hold its cells with P > 0.
    touched: Vec<Touched>,
    /// The cells each swath observed.
    observed: Observed,
    /// Per cell, how many swaths observed it.
    observations: Vec<u32>,
    /// Cells some swath saw with 0 < P < ε (kNN fill candidates), and a list of them.
    faint: Vec<bool>,
    faint_cells: Vec<u32>,
    /// Corners outside the strip: a direct-mapped cache of 16384 corners (the corner's index
    /// modulo 16384, 640 KB) whose key is the corner and the current swath and side (0:
    /// empty). A collision only recomputes a corner.
    corner_key: Vec<u64>,
    /// The cache's corners, then four scratch slots.
    corner_value: Vec<[f64; 4]>,
    strip: Strip,
    /// The strip's corners.
    strip_corners: CornerRuns,
    /// The strip fill's stack: line pair and position.
    spans: Vec<(usize, usize)>,
    /// The grid rows and columns (first, last) of the current swath's port strip when its
    /// fill stayed in it: every cell that side queued lies within them. None: not known.
    side0_box: Option<[(usize, usize); 2]>,
    /// The swath that last queued each cell.
    visited: Vec<u32>,
    /// The last swath's stamp; it carries on from map to map.
    stamp: u32,
    queue: Vec<(u32, u32)>,
    /// The instruction set of the vectorised loops, if not [`Isa::selected`].
    isa: Option<Isa>,
}

impl Workspace {
    /// A workspace whose maps run their vectorised loops with `isa` (at most the widest this
    /// CPU has), whatever `SONARFLOW_SIMD` says: to compare instruction sets in one run.
    pub fn with_isa(isa: Isa) -> Workspace {
        Workspace {
            isa: Some(isa.min(Isa::widest())),
            ..Workspace::default()
        }
    }
}

/// The largest stamp: a stamp and a side share the low 32 bits of a corner key.
const LAST_STAMP: u32 = u32::MAX >> 1;

/// `v` at length `n`, new elements `x`.
fn fit<T: Clone>(v: &mut Vec<T>, n: usize, x: T) {
    v.truncate(n);
    v.resize(n, x);
}

/// Accumulates swaths into V(q), P(q) and the observing swaths of each cell.
pub struct ProbabilisticMapper {
    pub grid: Grid,
    params: MapParams,
    math: CornerMath,
    ws: Workspace,
    pub counts: EquationCounts,
    swaths: Vec<SwathPose>,
    /// Fill through the strip where it can (false only to test it against the general fill).
    use_strip: bool,
    /// Swath sides filled through the strip.
    strip_fills: u64,
}

impl ProbabilisticMapper {
    /// A mapper for swaths of horizontal opening α_h (`horizontal_opening_rad`, eq. 2's σ = α_h /
    /// 2).
    pub fn new(grid: Grid, params: MapParams, horizontal_opening_rad: f64) -> Self {
        Self::with_workspace(grid, params, horizontal_opening_rad, Workspace::default())
    }

    /// A mapper working in the arrays of an earlier one.
    pub fn with_workspace(
        grid: Grid,
        params: MapParams,
        horizontal_opening_rad: f64,
        mut ws: Workspace,
    ) -> Self {
        let cells = grid.rows * grid.cols;
        // All zero between maps (see [`Workspace`]); only the length changes.
        fit(&mut ws.vp, cells, [0.0; 2]);
        fit(&mut ws.touched, grid.rows, Touched::NONE);
        fit(&mut ws.faint, cells, false);
        fit(&mut ws.observations, cells, 0);
        fit(&mut ws.visited, cells, 0);
        fit(&mut ws.corner_key, CORNER_CACHE, 0);
        fit(&mut ws.corner_value, CORNER_CACHE + 4, [0.0; 4]);
        ws.observed.clear();
        ws.queue.clear();
        let mut math = CornerMath::new(horizontal_opening_rad / 2.0, params.probability_threshold);
        math.isa = ws.isa.unwrap_or(math.isa);
        ProbabilisticMapper {
            grid,
            math,
            params,
            ws,
            counts: EquationCounts::default(),
            swaths: Vec::new(),
            use_strip: true,
            strip_fills: 0,
        }
    }

    fn geometry<'a>(&self, ping: &'a SidescanPing) -> Option<SwathGeom<'a>> {
        let nav = ping.nav.as_ref()?;
        if !mappable(ping) {
            return None;
        }
        let (r_fbr, alt) = first_bottom_returns(&ping.sensor, nav)?;
        let ground2 = |r: f64, h: f64| (r * r - h * h).max(0.0);
        let g2_fbr = [ground2(r_fbr[0], alt[0]), ground2(r_fbr[1], alt[1])];
        let heading = nav.heading_deg.unwrap_or(0.0).to_radians();
        let frame = |sign: f64| Frame {
            n: nav.north_m,
            e: nav.east_m,
            cos_h: heading.cos(),
            sin_h: heading.sin(),
            sign,
            origin_n: self.grid.origin_north_m,
            origin_e: self.grid.origin_east_m,
            res: self.grid.resolution_m,
        };
        Some(SwathGeom {
            frames: [frame(-1.0), frame(1.0)],
            n: nav.north_m,
            e: nav.east_m,
            heading,
            cos_h: heading.cos(),
            sin_h: heading.sin(),
            g_fbr: [g2_fbr[0].sqrt(), g2_fbr[1].sqrt()],
            g2_fbr,
            g2_max: [ground2(ping.range_m, alt[0]), ground2(ping.range_m, alt[1])],
            r_fbr,
            alt,
            bins: [&ping.port, &ping.starboard],
            bin_m: ping.bin_size_m,
        })
    }

    /// Corner (r, c) for `side` of swath `s`, cached per swath and side (corners are shared
    /// between neighbouring cells); returns its cache slot too.
    #[inline]
    fn corner_cached(&mut self, s: &SwathGeom<'_>, side: usize, r: usize, c: usize) -> usize {
        let corner = r * (self.grid.cols + 1) + c;
        let k = corner % CORNER_CACHE;
        let key = (corner as u64) << 32 | (self.ws.stamp << 1 | side as u32) as u64;
        if self.ws.corner_key[k] != key {
            self.ws.corner_value[k] = self.math.corner(&s.frames[side], r, c);
            self.ws.corner_key[k] = key;
        }
        k
    }

    /// One cell against one side of a swath: eq. (3), and if accepted eq. (5)-(7). Returns
    /// whether the cell is observed (P ≥ ε). `cached` shares corner geometry between cells.
    fn evaluate_cell(
        &mut self,
        s: &SwathGeom<'_>,
        side: usize,
        r: usize,
        c: usize,
        cached: bool,
    ) -> bool {
        let eps = self.params.probability_threshold;
        let cell = r * self.grid.cols + c;
        let at = [(r, c), (r, c + 1), (r + 1, c), (r + 1, c + 1)];
        let mut slots = [0usize; 4];
        for (j, &(rr, cc)) in at.iter().enumerate() {
            slots[j] = if cached {
                self.corner_cached(s, side, rr, cc)
            } else {
                // The exhaustive method shares nothing: four scratch slots.
                self.ws.corner_value[CORNER_CACHE + j] = self.math.corner(&s.frames[side], rr, cc);
                CORNER_CACHE + j
            };
        }
        let cv = &mut self.ws.corner_value;
        let prob = cell_probability(slots.map(|k| (cv[k][0], cv[k][1], cv[k][2])), s.swept(side));
        if prob >= 0.0 {
            self.counts.eq3 += 1;
        }
        if prob < eps || prob <= 0.0 {
            if prob > 0.0 && !self.ws.faint[cell] {
                self.ws.faint[cell] = true;
                self.ws.faint_cells.push(cell as u32);
            }
            return false;
        }
        // eq. (5) at each corner, once per swath and side.
        let bins = s.bins(side);
        let values = slots.map(|k| {
            if cv[k][3] == PENDING {
                cv[k][3] = bins.at(cv[k][0]);
            }
            cv[k][3]
        });
        self.counts.eq5 += 1;
        accumulate(&mut self.ws.sums(), (r, c, cell, 1), prob, values);
        true
    }

    /// Records the swath's pose; what it observes from now on is listed under it.
    fn push_pose(&mut self, ping: &SidescanPing) {
        let Some(nav) = ping.nav.as_ref() else {
            return;
        };
        self.ws.observed.next_swath();
        self.swaths.push(SwathPose {
            time: ping.time,
            ping_number: ping.ping_number,
            north_m: nav.north_m,
            east_m: nav.east_m,
            heading_deg: nav.heading_deg.unwrap_or(0.0),
            altitude_m: nav.altitude_m.unwrap_or(0.0),
            lat_deg: nav.lat_deg,
            lon_deg: nav.lon_deg,
        });
    }

    /// Adds one swath (Algorithm 1, lines 2-10). Returns false if it has no usable navigation.
    pub fn add_swath(&mut self, ping: &SidescanPing) -> bool {
        let Some(s) = self.geometry(ping) else {
            return false;
        };
        if self.ws.stamp == LAST_STAMP {
            // After two billion swaths in one workspace the stamps start again.
            self.ws.visited.fill(0);
            self.ws.corner_key.fill(0);
            self.ws.stamp = 0;
        }
        self.ws.stamp += 1;
        self.ws.side0_box = None;
        self.push_pose(ping);
        let res = self.grid.resolution_m;
        for side in 0..2 {
            self.build_strip(&s, side);
            // Seeds: the cells around the first cell beyond the blind zone on this side.
            let dir = s.heading + if side == 1 { FRAC_PI_2 } else { -FRAC_PI_2 };
            let g0 = s.g_fbr[side] + res;
            let Some((r0, c0)) = self
                .grid
                .cell_of(s.n + g0 * dir.cos(), s.e + g0 * dir.sin())
            else {
                continue;
            };
            if self.use_strip && self.fill_in_strip(side, (r0, c0)) {
                self.strip_fills += 1;
                continue;
            }
            // Each cell is queued at most once per swath: it is marked when queued.
            let (rows, cols) = (self.grid.rows, self.grid.cols);
            for dr in -1i64..=1 {
                for dc in -1i64..=1 {
                    let (r, c) = (r0 as i64 + dr, c0 as i64 + dc);
                    if r >= 0 && c >= 0 && (r as usize) < rows && (c as usize) < cols {
                        let cell = r as usize * cols + c as usize;
                        if self.ws.visited[cell] != self.ws.stamp {
                            self.ws.visited[cell] = self.ws.stamp;
                            self.ws.queue.push((r as u32, c as u32));
                        }
                    }
                }
            }
            // The order of evaluation within a swath does not change the map, so the queue
            // is a stack.
            while let Some((r, c)) = self.ws.queue.pop() {
                let (r, c) = (r as usize, c as usize);
                if !self.evaluate_cell(&s, side, r, c, true) {
                    continue;
                }
                let cell = r * cols + c;
                let visit = |m: &mut Self, ok: bool, ncell: usize, nr: usize, nc: usize| {
                    if ok && m.ws.visited[ncell] != m.ws.stamp {
                        m.ws.visited[ncell] = m.ws.stamp;
                        m.ws.queue.push((nr as u32, nc as u32));
                    }
                };
                visit(self, r > 0, cell.wrapping_sub(cols), r.wrapping_sub(1), c);
                visit(self, r + 1 < rows, cell + cols, r + 1, c);
                visit(self, c > 0, cell.wrapping_sub(1), r, c.wrapping_sub(1));
                visit(self, c + 1 < cols, cell + 1, r, c + 1);
            }
        }
        true
    }

    /// Adds one swath the way the original probabilistic method does (its reference [11]):
    /// every cell of the map is tested against the swath, each cell's corners computed afresh.
    /// The baseline of the paper's Tables II and III; same equations, no flood fill, no sharing.
    pub fn add_swath_exhaustive(&mut self, ping: &SidescanPing) -> bool {
        let Some(s) = self.geometry(ping) else {
            return false;
        };
        self.push_pose(ping);
        for side in 0..2 {
            for r in 0..self.grid.rows {
                for c in 0..self.grid.cols {
                    self.evaluate_cell(&s, side, r, c, false);
                }
            }
        }
        true
    }
}

/// Which map generator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The paper's: flood fill, shared corners (Algorithm 1).
    #[default]
    Proposed,
    /// Its reference [11]: every cell against every swath.
    Original,
    /// Its reference [20]: mean of the k nearest bins within a distance (see [`map_knn`]).
    Knn,
}

/// Maps a batch of pings on a grid around them.
pub fn map_batch(
    pings: &[&SidescanPing],
    params: &MapParams,
    batch: u64,
) -> Option<(SonarMap, EquationCounts)> {
    map_batch_with(pings, params, batch, Method::Proposed)
}

/// Maps a batch with the chosen method.
pub fn map_batch_with(
    pings: &[&SidescanPing],
    params: &MapParams,
    batch: u64,
    method: Method,
) -> Option<(SonarMap, EquationCounts)> {
    map_batch_in(pings, params, batch, method, &mut Workspace::default())
}

/// [`map_batch_with`] in the working arrays of earlier maps (the `sss.map` operator keeps one
/// workspace for its stream of batches), on a grid around the swaths' footprints ([`batch_grid`]:
/// None where it has no position or exceeds `max_map_cells`).
pub fn map_batch_in(
    pings: &[&SidescanPing],
    params: &MapParams,
    batch: u64,
    method: Method,
    ws: &mut Workspace,
) -> Option<(SonarMap, EquationCounts)> {
    let grid = batch_grid(pings, params).ok()?;
    map_batch_on(pings, grid, params, batch, method, ws)
}

/// A batch mapped on the given grid.
pub fn map_batch_on(
    pings: &[&SidescanPing],
    grid: Grid,
    params: &MapParams,
    batch: u64,
    method: Method,
    ws: &mut Workspace,
) -> Option<(SonarMap, EquationCounts)> {
    if method == Method::Knn {
        let mut map = map_knn(pings, grid, params.knn_k, params.knn_max_distance_m);
        map.batch = batch;
        return Some((map, EquationCounts::default()));
    }
    let mut m = ProbabilisticMapper::with_workspace(
        grid,
        params.clone(),
        horizontal_opening_rad(pings),
        std::mem::take(ws),
    );
    for p in pings {
        if method == Method::Original {
            m.add_swath_exhaustive(p);
        } else {
            m.add_swath(p);
        }
    }
    let (map, counts, back) = m.finish_reusing(batch);
    *ws = back;
    Some((map, counts))
}

#[cfg(test)]
mod tests;
