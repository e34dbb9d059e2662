//! The strip of one side of one swath: the cells and corners its flood fill can reach,
//! computed ahead of the fill, and the fill over them (see [`Strip`]).

use super::{ProbabilisticMapper, Sums, SwathGeom};
use crate::simd::vectorized;
use crate::sss::corners::{interpolate_all, probabilities};

// The fill's flags, one byte per strip cell.
/// P ≥ ε (eq. 4).
const ACCEPTED: u8 = 1;
/// Accepted and reached: its neighbours are evaluated.
const EXPANDED: u8 = 2;
/// Evaluated.
const REACHED: u8 = 4;
/// Queued by the swath's other side.
const BLOCKED: u8 = 8;

/// The cells and corners one side of one swath can reach, computed ahead of its flood fill:
/// for each corner line (a row of corners, or a column) that crosses the strip around the
/// acoustic axis, the run of consecutive corners in it, and between consecutive lines the
/// cells whose four corners are there. Lines run along the axis as far as the grid allows
/// (rows when the axis points more east-west than north-south), so runs are long. Every
/// corner's intensity (eq. 5) and every cell's probability (eq. 3) are computed here, in
/// fours; the equation counts still count what the fill evaluates and accepts.
///
/// The strip holds every cell and corner the flood fill can reach. An accepted cell (P ≥ ε) has an
/// azimuth interval reaching within zσ of the axis, Φ(z) = 1 − ε, since otherwise the Gaussian
/// mass over it is below ε (eq. 3); and all of it lies within the maximum ground range, and
/// part of it within √2 δ_m of the first bottom return. So it meets the trapezoid
/// [`ProbabilisticMapper::build_strip`] spans around the axis, and the corners of it and of its four neighbours
/// (the cells the flood fill evaluates next) lie within 2 δ_m, along each grid axis, of that
/// trapezoid. Should the fill reach beyond the strip all the same, the general fill takes
/// that side over.
#[derive(Default)]
pub(super) struct Strip {
    active: bool,
    /// Lines are corner rows (positions are columns), or corner columns.
    rows: bool,
    first_line: usize,
    /// Per line from `first_line`: first position, number of corners, and the index of the
    /// first in the workspace's `strip_corners`.
    runs: Vec<(usize, usize, usize)>,
    /// Per pair of consecutive lines from `first_line`: the first position and number of
    /// the cells between them whose four corners the strip holds, and the first's index in
    /// `prob`.
    cells: Vec<(usize, usize, usize)>,
    /// Per strip cell: P (eq. 3), or −1 outside the swath.
    prob: Vec<f64>,
    /// Per strip cell: the fill's flags.
    state: Vec<u8>,
}

impl ProbabilisticMapper {
    /// Builds the [`Strip`] for `side` of swath `s`: its runs of corners with their geometry,
    /// Φ and intensities, and its cells with their probabilities. Beams so wide that the
    /// trapezoid stops being thin (a half-angle of 0.5 rad or more) get no strip; their sides
    /// take the general fill.
    pub(super) fn build_strip(&mut self, s: &SwathGeom<'_>, side: usize) {
        let strip = &mut self.ws.strip;
        strip.active = false;
        strip.runs.clear();
        strip.cells.clear();
        strip.prob.clear();
        let corners = &mut self.ws.strip_corners;
        corners.clear();
        let half = self.math.wedge;
        if half.is_nan() || half >= 0.5 {
            return;
        }
        let g = &self.grid;
        let res = g.resolution_m;
        let sign = if side == 1 { 1.0 } else { -1.0 };
        // The side's axis and the along-track direction, as (north, east).
        let (un, ue) = (-sign * s.sin_h, sign * s.cos_h);
        let (wn, we) = (s.cos_h, s.sin_h);
        let near = (s.g_fbr[side] - 1.5 * res).max(0.0) * half.cos();
        let far = s.g2_max[side].sqrt();
        let spread = half.tan();
        let quad = [(near, -near), (near, near), (far, far), (far, -far)].map(|(x, y)| {
            (
                s.n + x * un + y * spread * wn,
                s.e + x * ue + y * spread * we,
            )
        });
        // Lines run along the grid axis closer to the acoustic axis: (line, position)
        // coordinates of each vertex, in metres.
        strip.rows = ue.abs() >= un.abs();
        let quad = quad.map(|(n, e)| if strip.rows { (n, e) } else { (e, n) });
        // Index of the first and last line or position in [lo, hi] metres, within `count`.
        let (on, oe) = (g.origin_north_m, g.origin_east_m);
        let span = |lo: f64, hi: f64, north: bool, count: usize| -> Option<(usize, usize)> {
            let (a, b) = if north {
                ((on - hi) / res, (on - lo) / res)
            } else {
                ((lo - oe) / res, (hi - oe) / res)
            };
            let (a, b) = (a.ceil().max(0.0), b.floor().min(count as f64));
            (a <= b).then_some((a as usize, b as usize))
        };
        let (line_count, pos_count) = if strip.rows {
            (g.rows, g.cols)
        } else {
            (g.cols, g.rows)
        };
        let rho = 2.05 * res;
        let l_lo = quad.iter().map(|v| v.0).fold(f64::INFINITY, f64::min) - rho;
        let l_hi = quad.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max) + rho;
        let Some((first, last)) = span(l_lo, l_hi, strip.rows, line_count) else {
            return;
        };
        strip.first_line = first;
        let mut slot = 0;
        for line in first..=last {
            let l = if strip.rows {
                on - line as f64 * res
            } else {
                oe + line as f64 * res
            };
            // The trapezoid's extent along the line within ±ρ of it.
            let (band_lo, band_hi) = (l - rho, l + rho);
            let (mut p_lo, mut p_hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..4 {
                let ((la, pa), (lb, pb)) = (quad[k], quad[(k + 1) % 4]);
                let (t0, t1) = if la == lb {
                    if la < band_lo || la > band_hi {
                        continue;
                    }
                    (0.0, 1.0)
                } else {
                    let (ta, tb) = ((band_lo - la) / (lb - la), (band_hi - la) / (lb - la));
                    (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
                };
                if t0 > t1 {
                    continue;
                }
                for t in [t0, t1] {
                    let p = pa + t * (pb - pa);
                    p_lo = p_lo.min(p);
                    p_hi = p_hi.max(p);
                }
            }
            let run = if p_lo <= p_hi {
                span(p_lo - rho, p_hi + rho, !strip.rows, pos_count)
            } else {
                None
            };
            let (a, len) = run.map_or((0, 0), |(a, b)| (a, b - a + 1));
            strip.runs.push((a, len, slot));
            slot += len;
        }
        strip.active = true;
        let frame = &s.frames[side];
        for (i, &(a, len, _)) in strip.runs.iter().enumerate() {
            self.math.run(frame, strip.rows, first + i, a, len, corners);
        }
        // eq. (5) at every corner of the strip.
        interpolate_all(corners, s.bins(side), self.math.isa);
        // The cells between consecutive lines with all four corners in the strip, and their
        // eq. (3).
        let mut at = 0;
        for pair in strip.runs.windows(2) {
            let ((a0, n0, s0), (a1, n1, s1)) = (pair[0], pair[1]);
            let (lo, hi) = (a0.max(a1), (a0 + n0).min(a1 + n1));
            let count = hi.saturating_sub(lo + 1);
            strip.cells.push((lo, count, at));
            if count > 0 {
                let (top, bottom) = (s0 + lo - a0, s1 + lo - a1);
                let (swept, isa) = (s.swept(side), self.math.isa);
                probabilities(corners, [top, bottom], count, swept, isa, &mut strip.prob);
            }
            at += count;
        }
    }

    /// One side of a swath through the strip (see [`Strip`]): a scanline flood fill over the
    /// strip's own cells, whose probabilities [`Self::build_strip`] computed together, and then
    /// the cells it reached are entered into the map. It evaluates, accepts and skips exactly
    /// the cells the general fill would. Returns false, having changed nothing, if the fill
    /// would leave the strip; the caller then runs the general fill.
    pub(super) fn fill_in_strip(&mut self, side: usize, seed: (usize, usize)) -> bool {
        if !self.ws.strip.active {
            return false;
        }
        let bounds = self.strip_flags(side);
        if !self.flood_strip(seed) {
            return false;
        }
        self.enter_strip(side);
        if side == 0 {
            self.ws.side0_box = Some(bounds);
        }
        true
    }

    /// The strip's cells flagged accepted (P ≥ ε) or, on the starboard side, blocked where
    /// port queued them; returns the grid rows and columns the cells span.
    fn strip_flags(&mut self, side: usize) -> [(usize, usize); 2] {
        let eps = self.params.probability_threshold;
        let cols = self.grid.cols;
        let strip = &mut self.ws.strip;
        let state = &mut strip.state;
        state.clear();
        state.extend(
            strip
                .prob
                .iter()
                .map(|&p| if p >= eps && p > 0.0 { ACCEPTED } else { 0 }),
        );
        let (visited, stamp) = (&self.ws.visited, self.ws.stamp);
        // The grid rows and columns the strip's cells span.
        let lines = (
            strip.first_line,
            strip.first_line + strip.cells.len().max(1) - 1,
        );
        let positions = strip
            .cells
            .iter()
            .filter(|c| c.1 > 0)
            .fold((usize::MAX, 0), |(lo, hi), c| {
                (lo.min(c.0), hi.max(c.0 + c.1 - 1))
            });
        let bounds = if strip.rows {
            [lines, positions]
        } else {
            [positions, lines]
        };
        // Whether the port side may have queued cells in this strip.
        let meets_port = match self.ws.side0_box {
            Some([(r0, r1), (c0, c1)]) => {
                let [(r2, r3), (c2, c3)] = bounds;
                r0 <= r3 && r2 <= r1 && c0 <= c3 && c2 <= c1
            }
            None => true,
        };
        if side == 1 && meets_port {
            // The two sides share the swath's marks of queued cells: the second side skips
            // the cells the first one queued, as the general fill does.
            for (i, &(first, count, at)) in strip.cells.iter().enumerate() {
                let line = strip.first_line + i;
                for pos in first..first + count {
                    let (r, c) = if strip.rows { (line, pos) } else { (pos, line) };
                    if visited[r * cols + c] == stamp {
                        state[at + pos - first] = BLOCKED;
                    }
                }
            }
        }
        bounds
    }

    /// The accepted cells 4-connected to an accepted seed, span by span, flagged reached
    /// (with their evaluated neighbours). False if the fill would leave the strip.
    fn flood_strip(&mut self, seed: (usize, usize)) -> bool {
        let (rows, cols) = (self.grid.rows, self.grid.cols);
        let strip = &mut self.ws.strip;
        let state = &mut strip.state;
        let lines = StripLines {
            cells: &strip.cells,
            first_line: strip.first_line,
            line_count: if strip.rows { rows } else { cols },
            pos_count: if strip.rows { cols } else { rows },
        };
        let (cells, first_line) = (&strip.cells, strip.first_line);
        let stack = &mut self.ws.spans;
        stack.clear();
        let (r0, c0) = seed;
        for r in r0.saturating_sub(1)..(r0 + 2).min(rows) {
            for c in c0.saturating_sub(1)..(c0 + 2).min(cols) {
                let (line, pos) = if strip.rows { (r, c) } else { (c, r) };
                let i = line as isize - first_line as isize;
                if !lines.reach(state, i, pos as isize) {
                    return false;
                }
                stack.push((i as usize, pos));
            }
        }
        let open = |x: u8| x & (ACCEPTED | EXPANDED | BLOCKED | REACHED) == ACCEPTED | REACHED;
        let fresh = |x: u8| x & (ACCEPTED | EXPANDED | BLOCKED) == ACCEPTED;
        while let Some((i, pos)) = stack.pop() {
            let (first, count, at) = cells[i];
            if !open(state[at + pos - first]) {
                continue;
            }
            let (mut lo, mut hi) = (pos, pos);
            while lo > first && fresh(state[at + lo - 1 - first]) {
                lo -= 1;
            }
            while hi + 1 < first + count && fresh(state[at + hi + 1 - first]) {
                hi += 1;
            }
            for x in &mut state[at + lo - first..=at + hi - first] {
                *x |= EXPANDED | REACHED;
            }
            // Its neighbours are evaluated: the ends of the span, and the cells beside it on
            // the two neighbouring lines, where accepted ones start new spans.
            let il = i as isize;
            let (lo_i, hi_i) = (lo as isize, hi as isize);
            if !lines.reach(state, il, lo_i - 1) || !lines.reach(state, il, hi_i + 1) {
                return false;
            }
            for j in [il - 1, il + 1] {
                if !lines.reach_span(state, j, lo, hi) {
                    return false;
                }
                let Some(&(jf, jn, ja)) = cells.get(j as usize).filter(|_| j >= 0) else {
                    continue;
                };
                let mut prev = false;
                for p in lo.max(jf)..(hi + 1).min(jf + jn) {
                    let now = fresh(state[ja + p - jf]);
                    if now && !prev {
                        stack.push((j as usize, p));
                    }
                    prev = now;
                }
            }
        }
        true
    }

    /// Enters the reached cells into the map, as the general fill would have done cell by cell
    /// (`evaluate_cell` and `accumulate`, with the same operations in the same order), line
    /// pair by line pair with the line's arrays at hand.
    fn enter_strip(&mut self, side: usize) {
        let cols = self.grid.cols;
        let stamp = self.ws.stamp;
        let state = std::mem::take(&mut self.ws.strip.state);
        let super::Workspace {
            strip,
            strip_corners,
            vp,
            touched,
            observed,
            observations,
            faint,
            faint_cells,
            visited,
            ..
        } = &mut self.ws;
        let first_line = strip.first_line;
        let mut sums = Sums {
            vp,
            touched,
            observed,
            observations,
            faint,
            faint_cells,
        };
        let intensity = &strip_corners.intensity[..];
        let isa = self.math.isa;
        // A cell's index moves by `step_pos` along a line, by `step_line` across lines.
        let (step_line, step_pos) = if strip.rows { (cols, 1) } else { (1, cols) };
        let (mut eq3, mut eq5) = (0u64, 0u64);
        for (i, &(first, count, at)) in strip.cells.iter().enumerate() {
            if count == 0 {
                continue;
            }
            let ((a0, _, s0), (a1, _, s1)) = (strip.runs[i], strip.runs[i + 1]);
            // The corners of the line pair's cells: on line i from k0, on line i + 1 from k1.
            let (k0, k1) = (s0 + first - a0, s1 + first - a1);
            let (top, bottom) = (&intensity[k0..=k0 + count], &intensity[k1..=k1 + count]);
            let cell0 = (first_line + i) * step_line + first * step_pos;
            let flags = &state[at..at + count];
            let probs = &strip.prob[at..at + count];
            let mut q = 0;
            while q < count {
                // Eight flags at a time: most cells of a strip are not reached, and those
                // reached along a grid row are mostly accepted in runs.
                if let Some(word) = flags.get(q..q + 8) {
                    let word = u64::from_le_bytes(word.try_into().expect("eight flags"));
                    if word & u64::from_le_bytes([REACHED; 8]) == 0 {
                        q += 8;
                        continue;
                    }
                    let all = u64::from_le_bytes([REACHED | ACCEPTED; 8]);
                    if step_pos == 1 && word & all == all {
                        let row = Eight {
                            row: first_line + i,
                            col: first + q,
                            cell: cell0 + q,
                            probs: probs[q..q + 8].try_into().expect("eight cells"),
                            top: top[q..q + 9].try_into().expect("nine corners"),
                            bottom: bottom[q..q + 9].try_into().expect("nine corners"),
                        };
                        let visited = (side == 0).then_some((&mut visited[..], stamp));
                        if enter_eight(isa, &row, &mut sums, visited) {
                            eq3 += row.probs.iter().map(|&p| u64::from(p >= 0.0)).sum::<u64>();
                            eq5 += 8;
                            q += 8;
                            continue;
                        }
                    }
                }
                q += 1;
                let q = q - 1;
                if flags[q] & REACHED == 0 {
                    continue;
                }
                let cell = cell0 + q * step_pos;
                if side == 0 {
                    // For the starboard side, which skips what port queued.
                    visited[cell] = stamp;
                }
                let prob = probs[q];
                eq3 += u64::from(prob >= 0.0);
                if flags[q] & ACCEPTED == 0 {
                    if prob > 0.0 && !sums.faint[cell] {
                        sums.faint[cell] = true;
                        sums.faint_cells.push(cell as u32);
                    }
                    continue;
                }
                // In the order (r, c), (r, c + 1), (r + 1, c), (r + 1, c + 1).
                let values = if step_pos == 1 {
                    [top[q], top[q + 1], bottom[q], bottom[q + 1]]
                } else {
                    [top[q], bottom[q], top[q + 1], bottom[q + 1]]
                };
                eq5 += 1;
                let (line, pos) = (first_line + i, first + q);
                let at = if strip.rows {
                    (line, pos, cell, step_pos)
                } else {
                    (pos, line, cell, step_pos)
                };
                super::accumulate(&mut sums, at, prob, values);
            }
        }
        self.counts.eq3 += eq3;
        self.counts.eq5 += eq5;
        self.ws.strip.state = state;
    }
}

/// Eight consecutive cells of a grid row, all reached and accepted: the first is grid cell
/// `cell` in column `col`; cell j has probability `probs[j]` and corners `top[j]`,
/// `top[j + 1]`, `bottom[j]`, `bottom[j + 1]`.
struct Eight {
    row: usize,
    col: usize,
    cell: usize,
    probs: [f64; 8],
    top: [f64; 9],
    bottom: [f64; 9],
}

/// Finite corners of a cell to the divisor of their mean: `accumulate` multiplies by 1/4
/// and 1/2, which dividing by 4 and 2 does exactly.
const DIVISOR: [f64; 5] = [1.0, 1.0, 2.0, 3.0, 4.0];

vectorized! {
    /// [`Eight::enter`], built for `isa`.
    fn enter_eight(
        eight: &Eight,
        sums: &mut Sums<'_>,
        visited: Option<(&mut [u32], u32)>,
    ) -> bool {
        eight.enter(sums, visited)
    }
}

impl Eight {
    /// [`super::accumulate`] of the eight cells in turn, the same bits, in straight-line
    /// loops over the eight (the compiler vectorises them); with `visited`, each cell is
    /// stamped there. False, having changed nothing, if a cell has no finite corner: the
    /// caller then enters them one by one.
    #[inline(always)]
    fn enter(&self, sums: &mut Sums<'_>, visited: Option<(&mut [u32], u32)>) -> bool {
        let (mut means, mut none) = ([0.0; 8], false);
        for (j, mean) in means.iter_mut().enumerate() {
            let values = [
                self.top[j],
                self.top[j + 1],
                self.bottom[j],
                self.bottom[j + 1],
            ];
            let (sum, valid) = super::sums::finite_sum(values);
            none |= valid == 0;
            *mean = sum / DIVISOR[valid];
        }
        if none {
            return false;
        }
        if let Some((stamps, stamp)) = visited {
            stamps[self.cell..self.cell + 8].fill(stamp);
        }
        let vp: &mut [[f64; 2]; 8] = (&mut sums.vp[self.cell..self.cell + 8])
            .try_into()
            .expect("eight cells");
        let (mut lo, mut hi) = (usize::MAX, 0);
        for j in 0..8 {
            let first = vp[j][1] == 0.0;
            lo = if first { lo.min(self.col + j) } else { lo };
            hi = if first { hi.max(self.col + j + 1) } else { hi };
            vp[j][0] += self.probs[j] * means[j]; // eq. (6)
            vp[j][1] += self.probs[j]; // eq. (7)
        }
        if lo < hi {
            sums.touched[self.row].widen(lo, hi);
        }
        sums.observed.push(self.cell, 8, 1);
        for n in &mut sums.observations[self.cell..self.cell + 8] {
            *n += 1;
        }
        true
    }
}

/// The strip's cells line by line, for the flood fill's bounds checks.
struct StripLines<'a> {
    cells: &'a [(usize, usize, usize)],
    first_line: usize,
    line_count: usize,
    pos_count: usize,
}

impl StripLines<'_> {
    /// Marks (i, pos) reached; false if it is in the grid but not in the strip.
    #[inline]
    fn reach(&self, state: &mut [u8], i: isize, pos: isize) -> bool {
        let line = self.first_line as isize + i;
        if line < 0 || line >= self.line_count as isize || pos < 0 || pos >= self.pos_count as isize
        {
            return true; // beyond the grid: nothing to evaluate
        }
        let Some(&(first, count, at)) = self.cells.get(i as usize).filter(|_| i >= 0) else {
            return false;
        };
        let k = (pos as usize).wrapping_sub(first);
        if k >= count {
            return false;
        }
        if state[at + k] & BLOCKED == 0 {
            state[at + k] |= REACHED;
        }
        true
    }

    /// Marks positions lo..=hi (inside the grid) of line pair i reached; false if it is in
    /// the grid but not all in the strip.
    #[inline]
    fn reach_span(&self, state: &mut [u8], i: isize, lo: usize, hi: usize) -> bool {
        let line = self.first_line as isize + i;
        if line < 0 || line >= self.line_count as isize {
            return true;
        }
        let Some(&(first, count, at)) = self.cells.get(i as usize).filter(|_| i >= 0) else {
            return false;
        };
        if lo < first || hi >= first + count {
            return false;
        }
        for x in &mut state[at + lo - first..=at + hi - first] {
            *x |= REACHED * u8::from(*x & BLOCKED == 0);
        }
        true
    }
}
