//! The end of a map (Algorithm 1, lines 12-15): eq. (8), the kNN gap fill and the
//! compressed rows of each cell's observing swaths, leaving the working arrays ready for the
//! next map.

use super::{EquationCounts, ProbabilisticMapper, Touched, Workspace};
use crate::msg::SonarMap;

impl ProbabilisticMapper {
    /// Finishes the map (Algorithm 1, lines 12-15): eq. (8) and the kNN gap fill.
    #[allow(clippy::needless_range_loop)] // cells are addressed by index in several arrays
    pub fn finish(self, batch: u64) -> SonarMap {
        self.finish_reusing(batch).0
    }

    /// [`Self::finish`], handing back the equation counts (eq. 8 included) and the working
    /// arrays for the next map.
    pub fn finish_reusing(mut self, batch: u64) -> (SonarMap, EquationCounts, Workspace) {
        let (rows, cols) = (self.grid.rows, self.grid.cols);
        let cells = rows * cols;
        // eq. (8) over the observed cells, leaving V, P and the observation counts zero for the
        // next map; with it the running sum of the counts, each cell's end in the compressed
        // rows of observing swaths (see below). Row by row in grid order, over the columns
        // that hold the row's cells with P > 0, so each array is written once, in order. A
        // cell with P > 0 gets a finite value (|V| ≤ P · the largest corner value), so NaN
        // marks the unobserved cells from here on; it has been observed at least once.
        let mut intensity = Vec::with_capacity(cells);
        let mut weight = Vec::with_capacity(cells);
        let mut offsets = Vec::with_capacity(cells + 1);
        let (mut observed, mut total) = (0, 0u32);
        for (r, touched) in self.ws.touched.iter_mut().enumerate() {
            let Touched { lo, hi } = std::mem::replace(touched, Touched::NONE);
            if lo >= hi {
                continue;
            }
            let (lo, hi) = (r * cols + lo as usize, r * cols + hi as usize);
            intensity.resize(lo, f32::NAN);
            weight.resize(lo, 0.0);
            offsets.resize(lo, total);
            // In passes the compiler can vectorise (cells with P = 0 have V = 0).
            let vp = &mut self.ws.vp[lo..hi];
            intensity.extend(vp.iter().map(|&[v, p]| {
                if p > 0.0 {
                    (v / p) as f32 // eq. (8)
                } else {
                    f32::NAN
                }
            }));
            weight.extend(vp.iter().map(|&[_, p]| p as f32));
            vp.fill([0.0; 2]);
            let seen = &mut self.ws.observations[lo..hi];
            offsets.extend(seen.iter().map(|&n| {
                total += n;
                observed += u64::from(n > 0);
                total
            }));
            seen.fill(0);
        }
        intensity.resize(cells, f32::NAN);
        weight.resize(cells, 0.0);
        offsets.resize(cells + 1, total);
        self.counts.eq8 += observed;
        // kNN gap fill over the faint cells, from observed cells within the distance: the
        // neighbourhood's offsets in order of distance (then scan order), so the first k
        // observed ones are the k nearest.
        let reach = (self.params.knn_max_distance_m / self.grid.resolution_m).ceil() as i64;
        let (rows, cols) = (rows as i64, cols as i64);
        let mut around: Vec<(i64, i64, i64)> = (-reach..=reach)
            .flat_map(|dr| (-reach..=reach).map(move |dc| (dr * dr + dc * dc, dr, dc)))
            .filter(|&(d2, _, _)| d2 <= reach * reach)
            .collect();
        around.sort_by_key(|x| x.0);
        let k_max = self.params.knn_k.max(1);
        let mut fills = Vec::new();
        for &k in &self.ws.faint_cells {
            let k = k as usize;
            self.ws.faint[k] = false;
            if !intensity[k].is_nan() {
                continue;
            }
            let (r, c) = ((k / self.grid.cols) as i64, (k % self.grid.cols) as i64);
            let (mut sum, mut n) = (0f32, 0);
            for &(_, dr, dc) in &around {
                let (nr, nc) = (r + dr, c + dc);
                if nr < 0 || nc < 0 || nr >= rows || nc >= cols {
                    continue;
                }
                let v = intensity[(nr * cols + nc) as usize];
                if v.is_finite() {
                    sum += v;
                    n += 1;
                    if n == k_max {
                        break;
                    }
                }
            }
            if n > 0 {
                fills.push((k, sum / n as f32));
            }
        }
        for (k, v) in fills {
            intensity[k] = v;
        }
        // The observing swaths of each cell as compressed rows, by a counting sort of what
        // each swath observed: `offsets[k]` marks the end of cell k's row (the counts summed
        // above), and filling the rows from the last observation backwards moves it to the
        // row's start, with each cell's swaths in increasing order.
        let mut obs = vec![0u32; self.ws.observed.cells];
        for (id, runs) in self.ws.observed.swaths().enumerate().rev() {
            for run in runs.iter().rev() {
                for j in (0..run.len as usize).rev() {
                    let at = &mut offsets[run.start as usize + j * run.step as usize];
                    *at -= 1;
                    obs[*at as usize] = id as u32;
                }
            }
        }
        self.ws.faint_cells.clear();
        let map = SonarMap {
            time: self.swaths.last().map(|s| s.time).unwrap_or_default(),
            batch,
            origin_north_m: self.grid.origin_north_m,
            origin_east_m: self.grid.origin_east_m,
            resolution_m: self.grid.resolution_m,
            rows: self.grid.rows,
            cols: self.grid.cols,
            intensity,
            weight,
            observer_offsets: offsets,
            observers: obs,
            swaths: self.swaths,
        };
        (map, self.counts, self.ws)
    }
}
