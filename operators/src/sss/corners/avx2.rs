//! The four-wide AVX2 code of [`super`]: the same floating-point operations in the same order as
//! the scalar code, four corners or cells at a time.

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
    [top, bottom]: [usize; 2],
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
        let max4 =
            |v: [__m256d; 4]| _mm256_max_pd(_mm256_max_pd(v[0], v[1]), _mm256_max_pd(v[2], v[3]));
        let min4 =
            |v: [__m256d; 4]| _mm256_min_pd(_mm256_min_pd(v[0], v[1]), _mm256_min_pd(v[2], v[3]));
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
