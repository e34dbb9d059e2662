//! The map's grid corners seen from one side of one swath (000_d5d68a332894a7fd.txt, eq. 2-3):
//! squared ground range, azimuth relative to the side's acoustic axis, and Φ(azimuth / σ).
//!
//! [`CornerMath::corner`] computes one corner; [`CornerMath::run`] computes a run of
//! consecutive corners along a grid row or column, four at a time with AVX2 where the CPU has
//! it (checked at run time). Both perform the same floating-point operations in the same
//! order (no fused multiply-add), so they give the same bits; a test holds them to it.

use super::fastmath::{
    exact_phi, Azimuth, NormalCdf, ATAN_COARSE, ATAN_SERIES, NEAR_AXIS, PHI_RANGE,
    PHI_STEPS_PER_UNIT,
};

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

/// Fills in the intensities (eq. 5) of the corners of `c` that have none yet.
pub(crate) fn interpolate_all(c: &mut CornerRuns, bins: Bins<'_>) {
    let mut k = c.intensity.len();
    #[cfg(target_arch = "x86_64")]
    if avx2_available() && bins.bins.len() >= 2 {
        // SAFETY: AVX2 is present (checked at run time).
        k = unsafe { avx2::interpolate(c, bins, k) };
    }
    for i in k..c.g2.len() {
        c.intensity.push(bins.at(c.g2[i]));
    }
}

/// Appends to `out` eq. (3) for `n` consecutive cells of a pair of corner lines, as
/// [`cell_probability`]: the cells' corners on the first line start at `top`, on the second
/// at `bottom`, in `c`.
pub(crate) fn probabilities(
    c: &CornerRuns,
    top: usize,
    bottom: usize,
    n: usize,
    swept: Swept,
    out: &mut Vec<f64>,
) {
    let mut k = 0;
    #[cfg(target_arch = "x86_64")]
    if avx2_available() {
        // SAFETY: AVX2 is present (checked at run time).
        k = unsafe { avx2::probabilities(c, top, bottom, n, swept, out) };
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
    avx2: bool,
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
            avx2: avx2_available(),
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
        if self.avx2 && self.azimuth.coarse_outside() {
            // SAFETY: AVX2 is present (checked at run time in `avx2_available`).
            done = unsafe { avx2::run(self, f, rows, line, first, len, out) };
        }
        for pos in first + done..first + len {
            let (r, c) = if rows { (line, pos) } else { (pos, line) };
            out.push(self.corner(f, r, c));
        }
    }
}

#[inline]
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use std::arch::x86_64::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// c₀ + x (c₁ + x (c₂ + …)), innermost first, as the scalar code nests it.
    #[target_feature(enable = "avx2")]
    fn horner(x: __m256d, c: &[f64]) -> __m256d {
        let (last, rest) = c.split_last().expect("coefficients");
        rest.iter().rev().fold(_mm256_set1_pd(*last), |acc, &ck| {
            _mm256_add_pd(_mm256_set1_pd(ck), _mm256_mul_pd(x, acc))
        })
    }

    /// The whole groups of four of [`CornerMath::run`]; returns how many corners it appended.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn run(
        m: &CornerMath,
        f: &Frame,
        rows: bool,
        line: usize,
        first: usize,
        len: usize,
        out: &mut CornerRuns,
    ) -> usize {
        let groups = len / 4 * 4;
        let at = out.len();
        for v in [&mut out.g2, &mut out.rel, &mut out.phi] {
            v.resize(at + groups, 0.0);
        }
        let table = m.phi.table();
        let last = (table.len() - 2) as f64;
        let base = table.as_ptr() as *const f64;
        let set = |x: f64| _mm256_set1_pd(x);
        let (res, cos_h, sin_h) = (set(f.res), set(f.cos_h), set(f.sin_h));
        let (neg_sign, sign) = (set(-f.sign), set(f.sign));
        let abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
        let zero = _mm256_setzero_pd();
        let line_f = set(line as f64);
        let mut k = 0;
        while k + 4 <= len {
            let p0 = (first + k) as f64;
            let pos = _mm256_set_pd(p0 + 3.0, p0 + 2.0, p0 + 1.0, p0);
            let (r, c) = if rows { (line_f, pos) } else { (pos, line_f) };
            let cn = _mm256_sub_pd(set(f.origin_n), _mm256_mul_pd(r, res));
            let ce = _mm256_add_pd(set(f.origin_e), _mm256_mul_pd(c, res));
            let dn = _mm256_sub_pd(cn, set(f.n));
            let de = _mm256_sub_pd(ce, set(f.e));
            let along = _mm256_add_pd(_mm256_mul_pd(dn, cos_h), _mm256_mul_pd(de, sin_h));
            let across = _mm256_sub_pd(_mm256_mul_pd(de, cos_h), _mm256_mul_pd(dn, sin_h));
            let y = _mm256_mul_pd(neg_sign, along);
            let x = _mm256_mul_pd(sign, across);
            // Azimuth: the series near the axis, the coarse polynomial elsewhere.
            let (ax, ay) = (_mm256_and_pd(x, abs_mask), _mm256_and_pd(y, abs_mask));
            let near = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GT_OQ>(x, zero),
                _mm256_cmp_pd::<_CMP_LT_OQ>(ay, _mm256_mul_pd(set(NEAR_AXIS), x)),
            );
            let t = _mm256_div_pd(y, x);
            let t2 = _mm256_mul_pd(t, t);
            let [c3, c5, c7, c9, c11] = ATAN_SERIES;
            let series = _mm256_mul_pd(t, horner(t2, &[1.0, c3, c5, c7, c9, c11]));
            let rel = if _mm256_movemask_pd(near) == 0xF {
                series
            } else {
                let steep = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, ay);
                let lo = _mm256_blendv_pd(ay, ax, steep);
                let hi = _mm256_blendv_pd(ax, ay, steep);
                let a = _mm256_div_pd(lo, hi);
                let s = _mm256_mul_pd(a, a);
                let mut rr = _mm256_mul_pd(a, horner(s, &ATAN_COARSE));
                rr = _mm256_blendv_pd(rr, _mm256_sub_pd(set(FRAC_PI_2), rr), steep);
                let behind = _mm256_cmp_pd::<_CMP_LT_OQ>(x, zero);
                rr = _mm256_blendv_pd(rr, _mm256_sub_pd(set(PI), rr), behind);
                let below = _mm256_cmp_pd::<_CMP_LT_OQ>(y, zero);
                rr = _mm256_blendv_pd(rr, _mm256_xor_pd(rr, set(-0.0)), below);
                rr = _mm256_blendv_pd(rr, zero, _mm256_cmp_pd::<_CMP_EQ_OQ>(hi, zero));
                _mm256_blendv_pd(rr, series, near)
            };
            // Φ(rel / σ) by the Hermite table, 0 and 1 beyond ±9.
            let xs = _mm256_mul_pd(rel, set(m.inv_sigma));
            let u = _mm256_mul_pd(_mm256_add_pd(xs, set(PHI_RANGE)), set(PHI_STEPS_PER_UNIT));
            let uc = _mm256_max_pd(_mm256_min_pd(u, set(last)), zero);
            let i = _mm256_cvttpd_epi32(uc);
            let t = _mm256_sub_pd(u, _mm256_cvtepi32_pd(i));
            let i2 = _mm_add_epi32(i, i); // index of Φ in the flat table
            let p0 = _mm256_i32gather_pd::<8>(base, i2);
            let m0 = _mm256_i32gather_pd::<8>(base.add(1), i2);
            let p1 = _mm256_i32gather_pd::<8>(base.add(2), i2);
            let m1 = _mm256_i32gather_pd::<8>(base.add(3), i2);
            let t2 = _mm256_mul_pd(t, t);
            let t3 = _mm256_mul_pd(t2, t);
            let h00 = _mm256_add_pd(
                _mm256_sub_pd(_mm256_mul_pd(set(2.0), t3), _mm256_mul_pd(set(3.0), t2)),
                set(1.0),
            );
            let h10 = _mm256_add_pd(_mm256_sub_pd(t3, _mm256_mul_pd(set(2.0), t2)), t);
            let h01 = _mm256_add_pd(_mm256_mul_pd(set(-2.0), t3), _mm256_mul_pd(set(3.0), t2));
            let h11 = _mm256_sub_pd(t3, t2);
            let mut phi = _mm256_add_pd(_mm256_mul_pd(h00, p0), _mm256_mul_pd(h10, m0));
            phi = _mm256_add_pd(phi, _mm256_mul_pd(h01, p1));
            phi = _mm256_add_pd(phi, _mm256_mul_pd(h11, m1));
            let below = _mm256_or_pd(
                _mm256_cmp_pd::<_CMP_LE_OQ>(xs, set(-PHI_RANGE)),
                _mm256_cmp_pd::<_CMP_UNORD_Q>(xs, xs),
            );
            let above = _mm256_cmp_pd::<_CMP_GE_OQ>(xs, set(PHI_RANGE));
            phi = _mm256_blendv_pd(phi, zero, below);
            phi = _mm256_blendv_pd(phi, set(1.0), above);
            let g2 = _mm256_add_pd(_mm256_mul_pd(dn, dn), _mm256_mul_pd(de, de));
            let i = at + k;
            _mm256_storeu_pd(out.g2[i..i + 4].as_mut_ptr(), g2);
            _mm256_storeu_pd(out.rel[i..i + 4].as_mut_ptr(), rel);
            _mm256_storeu_pd(out.phi[i..i + 4].as_mut_ptr(), phi);
            k += 4;
        }
        k
    }

    /// The whole groups of four of [`interpolate_all`] from corner `from`; returns where it
    /// stopped.
    ///
    /// # Safety
    /// The CPU must have AVX2, and there must be at least two bins.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn interpolate(c: &mut CornerRuns, b: Bins<'_>, from: usize) -> usize {
        let n = c.g2.len();
        let mut k = from;
        let len = b.bins.len() as f64;
        let set = |x: f64| _mm256_set1_pd(x);
        let zero = _mm256_setzero_pd();
        c.intensity.resize(from + (n - from) / 4 * 4, 0.0);
        while k + 4 <= n {
            let g2 = _mm256_loadu_pd(c.g2[k..k + 4].as_ptr());
            let r_s = _mm256_sqrt_pd(_mm256_add_pd(g2, set(b.alt2)));
            let idx = _mm256_sub_pd(_mm256_mul_pd(r_s, set(1.0 / b.bin_m)), set(0.5));
            // Valid: r_s ≥ r_fbr, idx ≥ 0 (not NaN), and the bin after ⌊idx⌋ exists.
            let lo_f = _mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(idx);
            let ok = _mm256_and_pd(
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(r_s, set(b.r_fbr)),
                    _mm256_cmp_pd::<_CMP_GE_OQ>(idx, zero),
                ),
                _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_add_pd(lo_f, set(1.0)), set(len)),
            );
            let lo_c = _mm256_blendv_pd(zero, lo_f, ok);
            let lo = _mm256_cvttpd_epi32(lo_c);
            let base = b.bins.as_ptr();
            let b0 = _mm256_cvtps_pd(_mm_mask_i32gather_ps::<4>(
                _mm_setzero_ps(),
                base,
                lo,
                _mm256_cvtpd_ps(ok),
            ));
            let b1 = _mm256_cvtps_pd(_mm_mask_i32gather_ps::<4>(
                _mm_setzero_ps(),
                base.add(1),
                lo,
                _mm256_cvtpd_ps(ok),
            ));
            let w1 = _mm256_sub_pd(idx, lo_c);
            let v = _mm256_add_pd(
                _mm256_mul_pd(w1, b1),
                _mm256_mul_pd(_mm256_sub_pd(set(1.0), w1), b0),
            );
            let v = _mm256_blendv_pd(set(f64::NAN), v, ok);
            _mm256_storeu_pd(c.intensity[k..k + 4].as_mut_ptr(), v);
            k += 4;
        }
        k
    }

    /// The whole groups of four of [`probabilities`]; returns how many cells it appended.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn probabilities(
        c: &CornerRuns,
        top: usize,
        bottom: usize,
        n: usize,
        swept: Swept,
        out: &mut Vec<f64>,
    ) -> usize {
        let load = |v: &[f64], i: usize| _mm256_loadu_pd(v[i..i + 4].as_ptr());
        let mut k = 0;
        while k + 4 <= n {
            let idx = [top + k, top + k + 1, bottom + k, bottom + k + 1];
            let g = idx.map(|i| load(&c.g2, i));
            let r = idx.map(|i| load(&c.rel, i));
            let p = idx.map(|i| load(&c.phi, i));
            let max4 = |v: [__m256d; 4]| {
                _mm256_max_pd(_mm256_max_pd(v[0], v[1]), _mm256_max_pd(v[2], v[3]))
            };
            let min4 = |v: [__m256d; 4]| {
                _mm256_min_pd(_mm256_min_pd(v[0], v[1]), _mm256_min_pd(v[2], v[3]))
            };
            let g2_hi = max4(g);
            let spread = _mm256_sub_pd(max4(r), min4(r));
            let inside = _mm256_and_pd(
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GT_OQ>(g2_hi, _mm256_set1_pd(swept.g2_fbr)),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(g2_hi, _mm256_set1_pd(swept.g2_max)),
                ),
                _mm256_cmp_pd::<_CMP_LT_OQ>(spread, _mm256_set1_pd(PI)),
            );
            let prob = _mm256_blendv_pd(
                _mm256_set1_pd(-1.0),
                _mm256_sub_pd(max4(p), min4(p)),
                inside,
            );
            let mut lanes = [0.0; 4];
            _mm256_storeu_pd(lanes.as_mut_ptr(), prob);
            out.extend_from_slice(&lanes);
            k += 4;
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every corner of runs in both directions, for headings all round and both sides, near
    /// and far from the transducer: the run gives exactly the single corners' bits.
    #[test]
    fn runs_match_single_corners_bit_for_bit() {
        let math = CornerMath::new(0.5f64.to_radians(), 0.1);
        let mut out = CornerRuns::default();
        let mut checked = 0;
        for h in 0..73 {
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
                        math.run(&f, rows, line, 3, 797, &mut out);
                        assert_eq!(out.len(), 797);
                        for k in 0..out.len() {
                            let (r, c) = if rows { (line, 3 + k) } else { (3 + k, line) };
                            let want = math.corner(&f, r, c);
                            let got = [out.g2[k], out.rel[k], out.phi[k], PENDING];
                            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{r} {c}");
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 1_000_000);
        assert!(math.avx2 || !avx2_available());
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
    fn interpolation_in_fours_matches_single_corners_bit_for_bit() {
        let mut data: Vec<f32> = (0..1000).map(|i| 1.0 + (i as f32 * 0.37).sin()).collect();
        data[500] = f32::NAN;
        for (bins, alt) in [(&data[..], 10.0), (&data[..1], 1.0), (&data[..0], 1.0)] {
            let b = Bins {
                bins,
                alt2: alt * alt,
                r_fbr: alt + 0.5,
                bin_m: 0.03,
            };
            let mut c = some_corners();
            c.intensity.push(b.at(c.g2[0])); // the first one already done
            interpolate_all(&mut c, b);
            assert_eq!(c.intensity.len(), c.g2.len());
            let (mut valid, mut nan) = (0, 0);
            for (k, &g2) in c.g2.iter().enumerate() {
                let want = b.at(g2);
                assert_eq!(c.intensity[k].to_bits(), want.to_bits(), "corner {k}");
                if want.is_nan() {
                    nan += 1;
                } else {
                    valid += 1;
                }
            }
            assert!(nan > 0);
            assert!(bins.len() < 2 || valid > 1000);
        }
    }

    #[test]
    fn probabilities_in_fours_match_single_cells_bit_for_bit() {
        let c = some_corners();
        let swept = Swept {
            g2_fbr: 4.0,
            g2_max: 30.0,
        };
        let mut out = Vec::new();
        probabilities(&c, 3, 5, 1998, swept, &mut out);
        assert_eq!(out.len(), 1998);
        let at = |i: usize| (c.g2[i], c.rel[i], c.phi[i]);
        let mut inside = 0;
        for (j, p) in out.iter().enumerate() {
            let (t, b) = (3 + j, 5 + j);
            let want = cell_probability([at(t), at(t + 1), at(b), at(b + 1)], swept);
            assert_eq!(p.to_bits(), want.to_bits(), "cell {j}");
            inside += usize::from(want >= 0.0);
        }
        assert!(inside > 100 && inside < 1998, "{inside}");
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
