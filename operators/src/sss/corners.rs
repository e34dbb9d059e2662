//! The map's grid corners seen from one side of one swath (*Side-scan sonar based landmark
//! detection for underwater vehicles*, eq. 2-3): squared ground range, azimuth relative to the
//! side's acoustic axis, and Φ(azimuth / σ).
//!
//! [`CornerMath::corner`] computes one corner; [`CornerMath::run`] computes a run of
//! consecutive corners along a grid row or column, eight at a time with AVX-512 or four with
//! AVX2, as the CPU allows (checked at run time, see [`Lanes`]). All of them perform the same
//! floating-point operations in the same order (no fused multiply-add), so they give the same
//! bits; tests hold each width to it.

use super::fastmath::{
    exact_phi, Azimuth, NormalCdf, ATAN_COARSE, ATAN_SERIES, NEAR_AXIS, PHI_RANGE,
    PHI_STEPS_PER_UNIT,
};

/// How many corners or cells the vector code takes at a time: the widest the CPU runs
/// ([`Lanes::widest`]), or a narrower width to test one against another. A run takes what it
/// can at its width and hands the rest down, so every width gives the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Lanes {
    /// Scalar code only.
    One,
    /// AVX2.
    Four,
    /// AVX-512 (Foundation and Vector Length instructions, with BMI2), then AVX2 for what
    /// is left.
    Eight,
}

impl Lanes {
    /// The widest this CPU runs.
    pub fn widest() -> Lanes {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("bmi2")
            {
                return Lanes::Eight;
            }
            return Lanes::Four;
        }
        Lanes::One
    }

    /// Every width this CPU runs, narrowest first.
    #[cfg(test)]
    pub fn all() -> Vec<Lanes> {
        [Lanes::One, Lanes::Four, Lanes::Eight]
            .into_iter()
            .filter(|&l| l <= Lanes::widest())
            .collect()
    }
}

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
        let lo = idx as usize; // idx ≥ 0: truncation is floor
        if lo + 1 >= self.bins.len() {
            return f64::NAN;
        }
        let w1 = idx - lo as f64;
        w1 * self.bins[lo + 1] as f64 + (1.0 - w1) * self.bins[lo] as f64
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

/// Fills in the intensities (eq. 5) of the corners of `c` that have none yet, `lanes` at a
/// time.
pub(crate) fn interpolate_all(c: &mut CornerRuns, bins: Bins<'_>, lanes: Lanes) {
    let mut k = c.intensity.len();
    #[cfg(target_arch = "x86_64")]
    if bins.bins.len() >= 2 {
        // SAFETY: `lanes` is at most `Lanes::widest()`, so the CPU has the instructions.
        if lanes >= Lanes::Eight {
            k = unsafe { avx512::interpolate(c, bins, k) };
        }
        if lanes >= Lanes::Four {
            k = unsafe { avx2::interpolate(c, bins, k) };
        }
    }
    for i in k..c.g2.len() {
        c.intensity.push(bins.at(c.g2[i]));
    }
}

/// Appends to `out` eq. (3) for `n` consecutive cells of a pair of corner lines, as
/// [`cell_probability`], `lanes` at a time: the cells' corners on the first line start at
/// `top`, on the second at `bottom`, in `c`.
pub(crate) fn probabilities(
    c: &CornerRuns,
    [top, bottom]: [usize; 2],
    n: usize,
    swept: Swept,
    lanes: Lanes,
    out: &mut Vec<f64>,
) {
    let mut k = 0;
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `lanes` is at most `Lanes::widest()`, so the CPU has the instructions.
        if lanes >= Lanes::Eight {
            k = unsafe { avx512::probabilities(c, [top, bottom], n, swept, out) };
        }
        if lanes >= Lanes::Four {
            k += unsafe { avx2::probabilities(c, [top + k, bottom + k], n - k, swept, out) };
        }
    }
    let at = |i: usize| (c.g2[i], c.rel[i], c.phi[i]);
    for j in k..n {
        let (t, b) = (top + j, bottom + j);
        out.push(cell_probability(
            [at(t), at(t + 1), at(b), at(b + 1)],
            swept,
        ));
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
    /// The vector width of [`Self::run`] and of the mapper's runs of intensities and cells.
    pub lanes: Lanes,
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
            lanes: Lanes::widest(),
        }
    }

    /// Corner (r, c): [g², azimuth, Φ(azimuth/σ), intensity pending]. In the swath frame
    /// (ahead along the heading, across to starboard) the starboard axis is +across and the
    /// port axis −across, so the azimuth relative to the side's axis is atan2(∓along, ±across):
    /// no angle wrapping.
    #[inline]
    pub fn corner(&self, f: &Frame, r: usize, c: usize) -> [f64; 4] {
        let cn = f.origin_n - r as f64 * f.res;
        let ce = f.origin_e + c as f64 * f.res;
        let (dn, de) = (cn - f.n, ce - f.e);
        let along = dn * f.cos_h + de * f.sin_h;
        let across = de * f.cos_h - dn * f.sin_h;
        let rel = self.azimuth.eval(-f.sign * along, f.sign * across);
        [
            dn * dn + de * de,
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
        #[cfg(target_arch = "x86_64")]
        if self.azimuth.coarse_outside() {
            // SAFETY: `lanes` is at most `Lanes::widest()`, so the CPU has the instructions.
            if self.lanes >= Lanes::Eight {
                done = unsafe { avx512::run(self, f, rows, line, first, len, out) };
            }
            if self.lanes >= Lanes::Four {
                done += unsafe { avx2::run(self, f, rows, line, first + done, len - done, out) };
            }
        }
        for pos in first + done..first + len {
            let (r, c) = if rows { (line, pos) } else { (pos, line) };
            out.push(self.corner(f, r, c));
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

#[cfg(test)]
mod tests {
    use super::*;

    /// Every corner of runs in both directions, for headings all round and both sides, near
    /// and far from the transducer, at every vector width the CPU has and at lengths that
    /// leave each width a remainder: the run gives exactly the single corners' bits.
    #[test]
    fn runs_match_single_corners_bit_for_bit() {
        let mut math = CornerMath::new(0.5f64.to_radians(), 0.1);
        assert_eq!(math.lanes, Lanes::widest());
        let mut out = CornerRuns::default();
        let mut checked = 0;
        for (h, lanes) in (0..73).zip(Lanes::all().into_iter().cycle()) {
            math.lanes = lanes;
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
                            assert_eq!(got, want, "{r} {c} {lanes:?}");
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
        for ((bins, alt), lanes) in sides
            .into_iter()
            .flat_map(|s| Lanes::all().into_iter().map(move |l| (s, l)))
        {
            let b = Bins {
                bins,
                alt2: alt * alt,
                r_fbr: alt + 0.5,
                bin_m: 0.03,
            };
            let mut c = some_corners();
            c.intensity.push(b.at(c.g2[0])); // the first one already done
            interpolate_all(&mut c, b, lanes);
            assert_eq!(c.intensity.len(), c.g2.len());
            let (mut valid, mut nan) = (0, 0);
            for (k, &g2) in c.g2.iter().enumerate() {
                let want = b.at(g2);
                assert_eq!(
                    c.intensity[k].to_bits(),
                    want.to_bits(),
                    "corner {k} {lanes:?}"
                );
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
        for lanes in Lanes::all() {
            for n in [1998, 15, 4, 1] {
                // Cells after one already there.
                let mut out = vec![0.5];
                probabilities(&c, [3, 5], n, swept, lanes, &mut out);
                assert_eq!(out.len(), n + 1);
                let mut inside = 0;
                for (j, p) in out[1..].iter().enumerate() {
                    let (t, b) = (3 + j, 5 + j);
                    let want = cell_probability([at(t), at(t + 1), at(b), at(b + 1)], swept);
                    assert_eq!(p.to_bits(), want.to_bits(), "cell {j} of {n}, {lanes:?}");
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
