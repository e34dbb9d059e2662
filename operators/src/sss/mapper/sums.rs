//! Where the cells a swath observes go (eq. 5-7): V(q) and P(q), each grid row's touched
//! columns, the runs of cells each swath observed and each cell's count of observations.

use super::Workspace;

/// The cells each swath observed, swath by swath, as runs of cells `start`, `start + step`,
/// …: a strip's line pair gives one run or a few (step 1 along a grid row, the grid's width
/// down a column), where a list of cells would take 4 bytes for each.
#[derive(Default)]
pub(crate) struct Observed {
    runs: Vec<Run>,
    /// Per swath, the index of its first run.
    from: Vec<usize>,
    /// How many cells the runs hold.
    pub(super) cells: usize,
}

/// Cells `start`, `start + step`, … (`len` of them).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Run {
    pub start: u32,
    pub len: u32,
    pub step: u32,
}

impl Observed {
    pub(super) fn clear(&mut self) {
        self.runs.clear();
        self.from.clear();
        self.cells = 0;
    }

    /// What is observed from now on belongs to the next swath.
    pub(super) fn next_swath(&mut self) {
        self.from.push(self.runs.len());
    }

    /// `len` cells from `start`, `step` apart, observed by the current swath.
    #[inline(always)]
    pub(super) fn push(&mut self, start: usize, len: usize, step: usize) {
        self.cells += len;
        let current = self.from.last().copied().unwrap_or(0);
        if self.runs.len() > current {
            let last = self.runs.last_mut().expect("a run of this swath");
            let (a, n) = (last.start as usize, last.len as usize);
            // A single cell takes the step of the cells that follow it.
            let next = if n == 1 {
                a + step
            } else {
                a + n * last.step as usize
            };
            if next == start && (n == 1 || last.step as usize == step) {
                last.step = step as u32;
                last.len += len as u32;
                return;
            }
        }
        self.runs.push(Run {
            start: start as u32,
            len: len as u32,
            step: step as u32,
        });
    }

    /// Each swath's runs, first swath first.
    pub(super) fn swaths(&self) -> impl DoubleEndedIterator<Item = &[Run]> + ExactSizeIterator {
        (0..self.from.len()).map(|i| {
            let end = self.from.get(i + 1).copied().unwrap_or(self.runs.len());
            &self.runs[self.from[i]..end]
        })
    }
}

/// The columns `lo..hi` of one grid row that hold all its cells with P > 0 (none if
/// `lo ≥ hi`). The end of a map computes eq. (8) over them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Touched {
    pub(super) lo: u32,
    pub(super) hi: u32,
}

impl Touched {
    pub(super) const NONE: Touched = Touched {
        lo: u32::MAX,
        hi: 0,
    };

    /// Takes in columns `lo..hi`.
    #[inline(always)]
    pub(super) fn widen(&mut self, lo: usize, hi: usize) {
        self.lo = self.lo.min(lo as u32);
        self.hi = self.hi.max(hi as u32);
    }
}

/// Where observed cells go: V(q) and P(q), each row's touched columns, the list of observed
/// cells and each cell's count of observations, and the kNN fill candidates (see
/// [`Workspace`]).
pub(crate) struct Sums<'a> {
    pub vp: &'a mut [[f64; 2]],
    pub touched: &'a mut [Touched],
    pub observed: &'a mut Observed,
    pub observations: &'a mut [u32],
    pub faint: &'a mut [bool],
    pub faint_cells: &'a mut Vec<u32>,
}

impl Workspace {
    pub(super) fn sums(&mut self) -> Sums<'_> {
        Sums {
            vp: &mut self.vp,
            touched: &mut self.touched,
            observed: &mut self.observed,
            observations: &mut self.observations,
            faint: &mut self.faint,
            faint_cells: &mut self.faint_cells,
        }
    }
}

/// eq. (5)-(7) for the cell `cell`, at `(r, c)`, observed with probability `prob` (≥ ε) whose
/// corners have the intensities `values`, in the order (r, c), (r, c + 1), (r + 1, c),
/// (r + 1, c + 1): their mean, without the NaN ones, weighted into V(q) and P(q); a cell's
/// first observation widens its row's [`Touched`], and every one is listed and counted (as
/// part of a run of cells `step` apart, see [`Observed`]).
#[inline(always)]
pub(super) fn accumulate(
    sums: &mut Sums<'_>,
    (r, c, cell, step): (usize, usize, usize, usize),
    prob: f64,
    values: [f64; 4],
) {
    let (sum, valid) = finite_sum(values);
    if valid > 0 {
        let vm = match valid {
            4 => sum * 0.25, // exact: the same as sum / 4.0, without the division
            2 => sum * 0.5,
            1 => sum,
            _ => sum / 3.0,
        };
        let v = &mut sums.vp[cell];
        if v[1] == 0.0 {
            sums.touched[r].widen(c, c + 1);
        }
        v[0] += prob * vm; // eq. (6)
        v[1] += prob; // eq. (7)
        sums.observed.push(cell, 1, step);
        sums.observations[cell] += 1;
    }
}

/// The sum of a cell's finite corner intensities (eq. 5), in corner order, and how many there
/// are: NaN corners count as 0 (the same sum as leaving them out: it starts at +0).
#[inline(always)]
pub(super) fn finite_sum(values: [f64; 4]) -> (f64, usize) {
    let (mut sum, mut valid) = (0.0, 0);
    for value in values {
        let finite = value.is_finite();
        sum += if finite { value } else { 0.0 };
        valid += usize::from(finite);
    }
    (sum, valid)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs hold exactly the cells pushed, swath by swath, whatever their steps.
    #[test]
    fn observed_runs_hold_the_cells_pushed() {
        let mut o = Observed::default();
        let swaths: [&[(usize, usize, usize)]; 3] = [
            &[
                (5, 1, 1),
                (6, 3, 1),
                (9, 1, 7),
                (16, 2, 7),
                (30, 1, 1),
                (30, 1, 1),
            ],
            &[(31, 1, 1), (40, 4, 1)],
            &[],
        ];
        for pushes in swaths {
            o.next_swath();
            for &(start, len, step) in pushes {
                o.push(start, len, step);
            }
        }
        let cells = |runs: &[Run]| -> Vec<usize> {
            runs.iter()
                .flat_map(|r| (0..r.len as usize).map(|j| (r.start + j as u32 * r.step) as usize))
                .collect()
        };
        let got: Vec<Vec<usize>> = o.swaths().map(cells).collect();
        let want: Vec<Vec<usize>> = swaths
            .iter()
            .map(|p| {
                p.iter()
                    .flat_map(|&(a, n, s)| (0..n).map(move |j| a + j * s))
                    .collect()
            })
            .collect();
        assert_eq!(got, want);
        assert_eq!(o.cells, want.iter().map(Vec::len).sum::<usize>());
        // 5..=8 and 9, 16, 23 merge; 30 twice does not; swaths never share a run.
        assert_eq!(o.swaths().map(<[Run]>::len).collect::<Vec<_>>(), [4, 2, 0]);
    }
}
