//! The map's grid corners seen from one side of one swath (*Side-scan sonar based landmark
//! detection for underwater vehicles*, eq. 2-3): squared ground range, azimuth relative to the
//! side's acoustic axis, and Φ(azimuth / σ).
//!
//! [`CornerMath::corner`] computes one corner; [`CornerMath::run`] computes a run of
//! consecutive corners along a grid row or column. The runs, eq. (5)'s interpolation and
//! eq. (3)'s cells each have a scalar loop (the reference) and a branch-free one that
//! [`crate::simd`] compiles for the widest instruction set the CPU has. Both perform the same
//! floating-point operations in the same order, so they give the same bits; tests hold every
//! instruction set to it.

use super::fastmath::{exact_phi, Azimuth, NormalCdf, PhiTable, PHI_RANGE};
use crate::simd::{vectorized, Isa};

/// Not yet interpolated (a real intensity is finite or NaN).
pub(crate) const PENDING: f64 = f64::INFINITY;

/// Corners in columns: squared ground range, azimuth, Φ and intensity, one entry per corner.
#[derive(Default)]
pub(crate) struct CornerRuns {
    pub g2: Vec<f64>,
    pub rel: Vec<f64>,
    pub phi: Vec<f64>,
    pub intensity: Vec<f64>,
}

impl CornerRuns {
    pub fn clear(&mut self) {
        self.g2.clear();
        self.rel.clear();
        self.phi.clear();
        self.intensity.clear();
    }

    pub fn len(&self) -> usize {
        self.g2.len()
    }

    fn push(&mut self, [g2, rel, phi, _]: [f64; 4]) {
        self.g2.push(g2);
        self.rel.push(rel);
        self.phi.push(phi);
    }
}

/// One side's bins as eq. (5) reads them.
#[derive(Clone, Copy)]
pub(crate) struct Bins<'a> {
    pub bins: &'a [f32],
    /// The transducer's altitude, squared.
    pub alt2: f64,
    /// Slant range of the first bottom return.
    pub r_fbr: f64,
    pub bin_m: f64,
}

impl Bins<'_> {
    /// eq. (5): the intensity at slant range √(g² + h²), linearly between bins; NaN before
    /// the first bottom return or beyond the bins.
    #[inline]
    pub fn at(&self, g2: f64) -> f64 {
        let r_s = (g2 + self.alt2).sqrt();
        // r / δ_s as r · (1 / δ_s): within an ulp, and a multiplication where the four-wide
        // code would otherwise divide (the same in both).
        let idx = r_s * (1.0 / self.bin_m) - 0.5;
        if r_s < self.r_fbr || idx.is_nan() || idx < 0.0 {
            return f64::NAN;
        }
        let lo = idx as usize; // idx ≥ 0: truncation is floor (saturating)
        if lo.saturating_add(1) >= self.bins.len() {
            return f64::NAN;
        }
        let w1 = idx - lo as f64;
        w1 * self.bins[lo + 1] as f64 + (1.0 - w1) * self.bins[lo] as f64
    }

    /// [`Self::at`] without branches, for vectorised loops: the same bits. There must be at
    /// least two bins and fewer than 2³¹.
    #[inline(always)]
    fn at_lane(&self, g2: f64) -> f64 {
        let r_s = (g2 + self.alt2).sqrt();
        let idx = r_s * (1.0 / self.bin_m) - 0.5;
        let n = self.bins.len();
        let lo = idx.trunc(); // `at`'s ⌊idx⌋ where it interpolates
        let ok = (r_s >= self.r_fbr) & (idx >= 0.0) & (lo + 1.0 < n as f64);
        let lo = if ok { lo } else { 0.0 };
        // SAFETY: 0 ≤ lo ≤ n − 2 < 2³¹ (ok: lo + 1 < n; else lo = 0), an integer.
        let i = unsafe { lo.to_int_unchecked::<i32>() } as usize;
        // SAFETY: i ≤ n − 2 and n ≥ 2, so both bins exist.
        let (b0, b1) = unsafe { (*self.bins.get_unchecked(i), *self.bins.get_unchecked(i + 1)) };
        let w1 = idx - lo;
        let v = w1 * b1 as f64 + (1.0 - w1) * b0 as f64;
        if ok {
            v
        } else {
            f64::NAN
        }
    }
}

/// The bounds of a side's swath on the ground: squared ground ranges of the first bottom
/// return and of the maximum range.
#[derive(Clone, Copy)]
pub(crate) struct Swept {
    pub g2_fbr: f64,
    pub g2_max: f64,
}

/// eq. (3) for one cell from its four corners' (g², azimuth, Φ), or −1 if the cell is not
/// inside the side's swath (beyond its range, before its first bottom return, or straddling
/// the transducer), where eq. (3) is not evaluated.
#[inline]
pub(crate) fn cell_probability(corners: [(f64, f64, f64); 4], swept: Swept) -> f64 {
    let mut g2_hi: f64 = 0.0;
    let (mut t_lo, mut t_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut phi_lo, mut phi_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (g2, rel, phi) in corners {
        g2_hi = g2_hi.max(g2);
        t_lo = t_lo.min(rel);
        t_hi = t_hi.max(rel);
        phi_lo = phi_lo.min(phi);
        phi_hi = phi_hi.max(phi);
    }
    if g2_hi > swept.g2_fbr && g2_hi < swept.g2_max && t_hi - t_lo < std::f64::consts::PI {
        // eq. (3): Φ is monotone, so Φ(θ_max/σ) − Φ(θ_min/σ) is the largest corner's Φ
        // less the smallest's.
        phi_hi - phi_lo
    } else {
        -1.0
    }
}

/// Fills in the intensities (eq. 5) of the corners of `c` that have none yet, with `isa`.
pub(crate) fn interpolate_all(c: &mut CornerRuns, bins: Bins<'_>, isa: Isa) {
    let from = c.intensity.len();
    let n = c.g2.len();
    let mut k = from;
    if isa > Isa::Scalar && (2..=i32::MAX as usize).contains(&bins.bins.len()) {
        c.intensity.resize(n, 0.0);
        let (g2, out) = (&c.g2[from..], &mut c.intensity[from..]);
        interpolate_lanes(isa, g2, out, bins);
        k = n;
    }
    for i in k..n {
        c.intensity.push(bins.at(c.g2[i]));
    }
}

/// Appends to `out` eq. (3) for `n` consecutive cells of a pair of corner lines, as
/// [`cell_probability`], with `isa`: the cells' corners on the first line start at `top`,
/// on the second at `bottom`, in `c`.
pub(crate) fn probabilities(
    c: &CornerRuns,
    [top, bottom]: [usize; 2],
    n: usize,
    swept: Swept,
    isa: Isa,
    out: &mut Vec<f64>,
) {
    let at = |i: usize| (c.g2[i], c.rel[i], c.phi[i]);
    let mut k = 0;
    if isa > Isa::Scalar {
        let first = out.len();
        out.resize(first + n, 0.0);
        let cells = &mut out[first..];
        probability_lanes(isa, c, [top, bottom], swept, cells);
        k = n;
    }
    for j in k..n {
        let (t, b) = (top + j, bottom + j);
        out.push(cell_probability(
            [at(t), at(t + 1), at(b), at(b + 1)],
            swept,
        ));
    }
}

vectorized! {
    /// [`Bins::at`] of each of `g2` into `out`.
    fn interpolate_lanes(g2: &[f64], out: &mut [f64], bins: Bins<'_>) {
        for (out, &g2) in out.iter_mut().zip(g2) {
            *out = bins.at_lane(g2);
        }
    }
}

vectorized! {
    /// [`cell_probability`] of `cells.len()` consecutive cells from corners `ends` (on the
    /// cells' top and bottom lines).
    fn probability_lanes(c: &CornerRuns, ends: [usize; 2], swept: Swept, cells: &mut [f64]) {
        probabilities_of(c, ends, swept, cells)
    }
}

vectorized! {
    /// [`CornerMath::corner`] of corners `first..` of corner row or column `line`, into
    /// `out`'s g², azimuths and Φ, where the azimuth's coarse polynomial serves. Three
    /// passes: g² and the azimuth's series near the axis (most corners of a strip); the
    /// others' azimuths one by one, as `corner` computes them; Φ. Everything the loops read
    /// is a local (the frame by value, the tables by reference), so that no store can be
    /// taken to change it.
    fn corner_lanes(
        m: &CornerMath,
        phi: &PhiTable,
        f: Frame,
        at: [i32; 3],
        out: [&mut [f64]; 3],
    ) {
        let [rows, line, first] = at;
        let [g2, rel, azimuth_phi] = out;
        let n = g2.len();
        let (rel, azimuth_phi) = (&mut rel[..n], &mut azimuth_phi[..n]);
        // Small integers: exact, as `corner`'s conversions are.
        let at = |k: usize| {
            let pos = (first + k as i32) as f64;
            let (r, c) = if rows != 0 {
                (line as f64, pos)
            } else {
                (pos, line as f64)
            };
            offsets(&f, r, c)
        };
        for k in 0..n {
            let (g, y, x) = at(k);
            g2[k] = g;
            rel[k] = Azimuth::near_axis_lane(y, x); // NaN off the axis
        }
        for (k, rel) in rel.iter_mut().enumerate() {
            if rel.is_nan() {
                let (_, y, x) = at(k);
                *rel = m.azimuth.eval(y, x);
            }
        }
        let inv_sigma = m.inv_sigma;
        for k in 0..n {
            azimuth_phi[k] = NormalCdf::eval_lane(phi, rel[k] * inv_sigma);
        }
    }
}

#[inline(always)]
fn probabilities_of(c: &CornerRuns, [top, bottom]: [usize; 2], swept: Swept, cells: &mut [f64]) {
    let n = cells.len();
    // Each of length n, so that the loop's indexing needs no checks.
    fn line(v: &[f64], from: usize, n: usize) -> [&[f64]; 2] {
        [&v[from..from + n], &v[from + 1..from + 1 + n]]
    }
    let ([g0, g1], [g2, g3]) = (line(&c.g2, top, n), line(&c.g2, bottom, n));
    let ([r0, r1], [r2, r3]) = (line(&c.rel, top, n), line(&c.rel, bottom, n));
    let ([p0, p1], [p2, p3]) = (line(&c.phi, top, n), line(&c.phi, bottom, n));
    for j in 0..n {
        cells[j] = cell_probability(
            [
                (g0[j], r0[j], p0[j]),
                (g1[j], r1[j], p1[j]),
                (g2[j], r2[j], p2[j]),
                (g3[j], r3[j], p3[j]),
            ],
            swept,
        );
    }
}

/// One side of one swath over one grid.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    /// The transducer's north and east, metres.
    pub n: f64,
    pub e: f64,
    pub cos_h: f64,
    pub sin_h: f64,
    /// +1 for starboard, −1 for port.
    pub sign: f64,
    /// The grid's corner (0, 0) and its cell size.
    pub origin_n: f64,
    pub origin_e: f64,
    pub res: f64,
}

/// The corner computation's constants (one beam width and threshold per map).
pub(crate) struct CornerMath {
    pub inv_sigma: f64,
    phi: &'static NormalCdf,
    azimuth: Azimuth,
    /// Half the angle of the wedge around the axis that accepted cells reach into, with a
    /// margin: (z + 0.05) σ for Φ(z) = 1 − ε (see the mapper's strip).
    pub wedge: f64,
    /// The instruction set of [`Self::run`] and of the mapper's runs of intensities and cells.
    pub isa: Isa,
}

impl CornerMath {
    pub fn new(sigma: f64, eps: f64) -> CornerMath {
        // z by bisection on Φ, within the table's range.
        // With ε = 0 every cell with P > 0 counts: the whole table's range.
        let (mut lo, mut hi) = (0.0f64, PHI_RANGE);
        if exact_phi(0.0) >= 1.0 - eps {
            hi = 0.0;
        }
        for _ in 0..if eps > 0.0 { 60 } else { 0 } {
            let mid = 0.5 * (lo + hi);
            if exact_phi(mid) < 1.0 - eps {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        CornerMath {
            inv_sigma: 1.0 / sigma,
            phi: NormalCdf::get(),
            azimuth: Azimuth::new(sigma),
            wedge: (hi + 0.05) * sigma,
            isa: Isa::selected(),
        }
    }

    /// Corner (r, c): [g², azimuth, Φ(azimuth/σ), intensity pending].
    #[inline]
    pub fn corner(&self, f: &Frame, r: usize, c: usize) -> [f64; 4] {
        let (g2, y, x) = offsets(f, r as f64, c as f64);
        let rel = self.azimuth.eval(y, x);
        [
            g2,
            rel,
            self.phi.eval(rel * self.inv_sigma), // eq. (3)'s Φ, p(θ) of eq. (2)
            PENDING,
        ]
    }

    /// Appends the corners `first..first + len` of corner row `line` (`rows`) or corner
    /// column `line` to `out`, as [`Self::corner`] would compute them.
    pub fn run(
        &self,
        f: &Frame,
        rows: bool,
        line: usize,
        first: usize,
        len: usize,
        out: &mut CornerRuns,
    ) {
        let mut done = 0;
        // Positions as i32 convert to f64 in vector instructions everywhere.
        let small = first + len <= i32::MAX as usize && line <= i32::MAX as usize;
        if self.isa > Isa::Scalar && small {
            let at = out.len();
            for v in [&mut out.g2, &mut out.rel, &mut out.phi] {
                v.resize(at + len, 0.0);
            }
            let out = [&mut out.g2[at..], &mut out.rel[at..], &mut out.phi[at..]];
            let at = [i32::from(rows), line as i32, first as i32];
            corner_lanes(self.isa, self, self.phi.table(), *f, at, out);
            done = len;
        }
        for pos in first + done..first + len {
            let (r, c) = if rows { (line, pos) } else { (pos, line) };
            out.push(self.corner(f, r, c));
        }
    }
}

/// Corner (r, c) relative to the transducer: squared ground range, and the (y, x) whose
/// arctangent is its azimuth relative to the side's acoustic axis. In the swath frame (ahead
/// along the heading, across to starboard) the starboard axis is +across and the port axis
/// −across, so the azimuth is atan2(∓along, ±across): no angle wrapping.
#[inline(always)]
fn offsets(f: &Frame, r: f64, c: f64) -> (f64, f64, f64) {
    let cn = f.origin_n - r * f.res;
    let ce = f.origin_e + c * f.res;
    let (dn, de) = (cn - f.n, ce - f.e);
    let along = dn * f.cos_h + de * f.sin_h;
    let across = de * f.cos_h - dn * f.sin_h;
    (dn * dn + de * de, -f.sign * along, f.sign * across)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every corner of runs in both directions, for headings all round and both sides, near
    /// and far from the transducer, at every vector width the CPU has and at lengths that
    /// leave each width a remainder: the run gives exactly the single corners' bits.
    #[test]
    fn runs_match_single_corners_bit_for_bit() {
        // A narrow beam (the coarse arctangent off the axis) and a wide one (the exact one).
        let narrow = CornerMath::new(0.5f64.to_radians(), 0.1);
        let wide = CornerMath::new(5f64.to_radians(), 0.1);
        assert_eq!(narrow.isa, Isa::selected());
        let mut out = CornerRuns::default();
        let mut checked = 0;
        let mut math = narrow;
        for (h, isa) in (0..73).zip(Isa::available().into_iter().cycle()) {
            if h == 60 {
                math = CornerMath { ..wide };
            }
            math.isa = isa;
            let len = [797, 13, 3, 8][h % 4];
            let heading = (h as f64 * 5.0 + 0.3).to_radians();
            for sign in [-1.0, 1.0] {
                let f = Frame {
                    n: 12.34,
                    e: -5.67,
                    cos_h: heading.cos(),
                    sin_h: heading.sin(),
                    sign,
                    origin_n: 40.0,
                    origin_e: -40.0,
                    res: 0.1,
                };
                for rows in [true, false] {
                    for line in [0usize, 277, 400, 523, 800] {
                        out.clear();
                        math.run(&f, rows, line, 3, len, &mut out);
                        assert_eq!(out.len(), len);
                        for k in 0..out.len() {
                            let (r, c) = if rows { (line, 3 + k) } else { (3 + k, line) };
                            let want = math.corner(&f, r, c);
                            let got = [out.g2[k], out.rel[k], out.phi[k], PENDING];
                            let (got, want) = (got.map(f64::to_bits), want.map(f64::to_bits));
                            assert_eq!(got, want, "{r} {c} {isa}");
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 300_000, "{checked}");
    }

    /// Corners at ground ranges across and beyond a side's bins, some bins NaN.
    fn some_corners() -> CornerRuns {
        let mut c = CornerRuns::default();
        for k in 0..4003 {
            let g = k as f64 * 0.0173 - 3.0;
            c.g2.push(g * g.abs());
            c.rel.push(((k * 7919) % 1000) as f64 * 1e-5 - 5e-3);
            c.phi.push(((k * 104_729) % 1000) as f64 * 1e-3);
        }
        c
    }

    #[test]
    fn interpolation_at_every_width_matches_single_corners_bit_for_bit() {
        let mut data: Vec<f32> = (0..1000).map(|i| 1.0 + (i as f32 * 0.37).sin()).collect();
        data[500] = f32::NAN;
        let sides = [
            (&data[..], 10.0),
            (&data[..2], 0.0),
            (&data[..1], 1.0),
            (&data[..0], 1.0),
        ];
        for ((bins, alt), isa) in sides
            .into_iter()
            .flat_map(|s| Isa::available().into_iter().map(move |l| (s, l)))
        {
            let b = Bins {
                bins,
                alt2: alt * alt,
                r_fbr: alt + 0.5,
                bin_m: 0.03,
            };
            let mut c = some_corners();
            c.intensity.push(b.at(c.g2[0])); // the first one already done
            interpolate_all(&mut c, b, isa);
            assert_eq!(c.intensity.len(), c.g2.len());
            let (mut valid, mut nan) = (0, 0);
            for (k, &g2) in c.g2.iter().enumerate() {
                let want = b.at(g2);
                assert_eq!(c.intensity[k].to_bits(), want.to_bits(), "corner {k} {isa}");
                if want.is_nan() {
                    nan += 1;
                } else {
                    valid += 1;
                }
            }
            assert!(nan > 0);
            assert!(bins.len() < 1000 || valid > 1000);
        }
    }

    #[test]
    fn probabilities_at_every_width_match_single_cells_bit_for_bit() {
        let c = some_corners();
        let swept = Swept {
            g2_fbr: 4.0,
            g2_max: 30.0,
        };
        let at = |i: usize| (c.g2[i], c.rel[i], c.phi[i]);
        for isa in Isa::available() {
            for n in [1998, 15, 4, 1] {
                // Cells after one already there.
                let mut out = vec![0.5];
                probabilities(&c, [3, 5], n, swept, isa, &mut out);
                assert_eq!(out.len(), n + 1);
                let mut inside = 0;
                for (j, p) in out[1..].iter().enumerate() {
                    let (t, b) = (3 + j, 5 + j);
                    let want = cell_probability([at(t), at(t + 1), at(b), at(b + 1)], swept);
                    assert_eq!(p.to_bits(), want.to_bits(), "cell {j} of {n}, {isa}");
                    inside += usize::from(want >= 0.0);
                }
                assert!(n < 1998 || (inside > 100 && inside < 1998), "{inside}");
            }
        }
    }

    #[test]
    fn the_wedge_is_the_acceptance_quantile() {
        let sigma = 0.01;
        // Φ(1.2816) = 0.9: ε = 0.1.
        assert!((CornerMath::new(sigma, 0.1).wedge / sigma - 1.2816 - 0.05).abs() < 1e-3);
        assert!((CornerMath::new(sigma, 0.5).wedge / sigma - 0.05).abs() < 1e-9);
        assert!((CornerMath::new(sigma, 0.0).wedge / sigma - 9.05).abs() < 1e-9);
    }
}
