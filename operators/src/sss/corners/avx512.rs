//! The eight-wide AVX-512 code of [`super`]: the operations of the AVX2 code (and so of the
//! scalar code) in the same order, eight corners or cells at a time, with comparisons giving
//! mask registers instead of lane masks. Only AVX-512 Foundation instructions are used, and
//! AVX2 ones on 256-bit halves (the index vectors of the gathers).

use super::*;
use std::arch::x86_64::*;
use std::f64::consts::{FRAC_PI_2, PI};

/// c₀ + x (c₁ + x (c₂ + …)), innermost first, as the scalar code nests it.
#[target_feature(enable = "avx512f")]
fn horner(x: __m512d, c: &[f64]) -> __m512d {
    let (last, rest) = c.split_last().expect("coefficients");
    rest.iter().rev().fold(_mm512_set1_pd(*last), |acc, &ck| {
        _mm512_add_pd(_mm512_set1_pd(ck), _mm512_mul_pd(x, acc))
    })
}

/// −x, flipping the sign bit as the scalar negation does (so −0 stays −0).
#[target_feature(enable = "avx512f")]
fn negate(x: __m512d) -> __m512d {
    _mm512_castsi512_pd(_mm512_xor_si512(
        _mm512_castpd_si512(x),
        _mm512_set1_epi64(i64::MIN),
    ))
}

/// The whole groups of eight of [`CornerMath::run`]; returns how many corners it appended.
///
/// # Safety
/// The CPU must have AVX-512F and AVX2.
#[target_feature(enable = "avx512f,avx2")]
pub(super) unsafe fn run(
    m: &CornerMath,
    f: &Frame,
    rows: bool,
    line: usize,
    first: usize,
    len: usize,
    out: &mut CornerRuns,
) -> usize {
    let groups = len / 8 * 8;
    let at = out.len();
    for v in [&mut out.g2, &mut out.rel, &mut out.phi] {
        v.resize(at + groups, 0.0);
    }
    let table = m.phi.table();
    let last = (table.len() - 2) as f64;
    let base = table.as_ptr() as *const f64;
    let set = |x: f64| _mm512_set1_pd(x);
    let (res, cos_h, sin_h) = (set(f.res), set(f.cos_h), set(f.sin_h));
    let (neg_sign, sign) = (set(-f.sign), set(f.sign));
    let zero = _mm512_setzero_pd();
    let line_f = set(line as f64);
    let steps = _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let mut k = 0;
    while k < groups {
        // Small integers: p0 + j is exact, as in the scalar code.
        let pos = _mm512_add_pd(set((first + k) as f64), steps);
        let (r, c) = if rows { (line_f, pos) } else { (pos, line_f) };
        let cn = _mm512_sub_pd(set(f.origin_n), _mm512_mul_pd(r, res));
        let ce = _mm512_add_pd(set(f.origin_e), _mm512_mul_pd(c, res));
        let dn = _mm512_sub_pd(cn, set(f.n));
        let de = _mm512_sub_pd(ce, set(f.e));
        let along = _mm512_add_pd(_mm512_mul_pd(dn, cos_h), _mm512_mul_pd(de, sin_h));
        let across = _mm512_sub_pd(_mm512_mul_pd(de, cos_h), _mm512_mul_pd(dn, sin_h));
        let y = _mm512_mul_pd(neg_sign, along);
        let x = _mm512_mul_pd(sign, across);
        // Azimuth: the series near the axis, the coarse polynomial elsewhere.
        let (ax, ay) = (_mm512_abs_pd(x), _mm512_abs_pd(y));
        let near = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(x, zero)
            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(ay, _mm512_mul_pd(set(NEAR_AXIS), x));
        let t = _mm512_div_pd(y, x);
        let t2 = _mm512_mul_pd(t, t);
        let [c3, c5, c7, c9, c11] = ATAN_SERIES;
        let series = _mm512_mul_pd(t, horner(t2, &[1.0, c3, c5, c7, c9, c11]));
        let rel = if near == 0xFF {
            series
        } else {
            let steep = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(ax, ay);
            let lo = _mm512_mask_blend_pd(steep, ay, ax);
            let hi = _mm512_mask_blend_pd(steep, ax, ay);
            let a = _mm512_div_pd(lo, hi);
            let s = _mm512_mul_pd(a, a);
            let mut rr = _mm512_mul_pd(a, horner(s, &ATAN_COARSE));
            rr = _mm512_mask_blend_pd(steep, rr, _mm512_sub_pd(set(FRAC_PI_2), rr));
            let behind = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(x, zero);
            rr = _mm512_mask_blend_pd(behind, rr, _mm512_sub_pd(set(PI), rr));
            let below = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(y, zero);
            rr = _mm512_mask_blend_pd(below, rr, negate(rr));
            rr = _mm512_mask_blend_pd(_mm512_cmp_pd_mask::<_CMP_EQ_OQ>(hi, zero), rr, zero);
            _mm512_mask_blend_pd(near, rr, series)
        };
        // Φ(rel / σ) by the Hermite table, 0 and 1 beyond ±9.
        let xs = _mm512_mul_pd(rel, set(m.inv_sigma));
        let u = _mm512_mul_pd(_mm512_add_pd(xs, set(PHI_RANGE)), set(PHI_STEPS_PER_UNIT));
        let uc = _mm512_max_pd(_mm512_min_pd(u, set(last)), zero);
        let i = _mm512_cvttpd_epi32(uc);
        let t = _mm512_sub_pd(u, _mm512_cvtepi32_pd(i));
        let i2 = _mm256_add_epi32(i, i); // index of Φ in the flat table
        let p0 = _mm512_i32gather_pd::<8>(i2, base);
        let m0 = _mm512_i32gather_pd::<8>(i2, base.add(1));
        let p1 = _mm512_i32gather_pd::<8>(i2, base.add(2));
        let m1 = _mm512_i32gather_pd::<8>(i2, base.add(3));
        let t2 = _mm512_mul_pd(t, t);
        let t3 = _mm512_mul_pd(t2, t);
        let h00 = _mm512_add_pd(
            _mm512_sub_pd(_mm512_mul_pd(set(2.0), t3), _mm512_mul_pd(set(3.0), t2)),
            set(1.0),
        );
        let h10 = _mm512_add_pd(_mm512_sub_pd(t3, _mm512_mul_pd(set(2.0), t2)), t);
        let h01 = _mm512_add_pd(_mm512_mul_pd(set(-2.0), t3), _mm512_mul_pd(set(3.0), t2));
        let h11 = _mm512_sub_pd(t3, t2);
        let mut phi = _mm512_add_pd(_mm512_mul_pd(h00, p0), _mm512_mul_pd(h10, m0));
        phi = _mm512_add_pd(phi, _mm512_mul_pd(h01, p1));
        phi = _mm512_add_pd(phi, _mm512_mul_pd(h11, m1));
        let below = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(xs, set(-PHI_RANGE))
            | _mm512_cmp_pd_mask::<_CMP_UNORD_Q>(xs, xs);
        let above = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(xs, set(PHI_RANGE));
        phi = _mm512_mask_blend_pd(below, phi, zero);
        phi = _mm512_mask_blend_pd(above, phi, set(1.0));
        let g2 = _mm512_add_pd(_mm512_mul_pd(dn, dn), _mm512_mul_pd(de, de));
        let i = at + k;
        _mm512_storeu_pd(out.g2[i..i + 8].as_mut_ptr(), g2);
        _mm512_storeu_pd(out.rel[i..i + 8].as_mut_ptr(), rel);
        _mm512_storeu_pd(out.phi[i..i + 8].as_mut_ptr(), phi);
        k += 8;
    }
    groups
}

/// The whole groups of eight of [`interpolate_all`] from corner `from`; returns where it
/// stopped.
///
/// # Safety
/// The CPU must have AVX-512F and AVX2, and there must be at least two bins.
#[target_feature(enable = "avx512f,avx2")]
pub(super) unsafe fn interpolate(c: &mut CornerRuns, b: Bins<'_>, from: usize) -> usize {
    let n = c.g2.len();
    let end = from + (n - from) / 8 * 8;
    let len = b.bins.len() as f64;
    let set = |x: f64| _mm512_set1_pd(x);
    let zero = _mm512_setzero_pd();
    c.intensity.resize(end, 0.0);
    let mut k = from;
    while k < end {
        let g2 = _mm512_loadu_pd(c.g2[k..k + 8].as_ptr());
        let r_s = _mm512_sqrt_pd(_mm512_add_pd(g2, set(b.alt2)));
        let idx = _mm512_sub_pd(_mm512_mul_pd(r_s, set(1.0 / b.bin_m)), set(0.5));
        // Valid: r_s ≥ r_fbr, idx ≥ 0 (not NaN), and the bin after ⌊idx⌋ exists.
        let lo_f = _mm512_roundscale_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(idx);
        let ok = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(r_s, set(b.r_fbr))
            & _mm512_cmp_pd_mask::<_CMP_GE_OQ>(idx, zero)
            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(_mm512_add_pd(lo_f, set(1.0)), set(len));
        // Lanes that are not valid read bins 0 and 1 (there are two), and come out NaN below.
        let lo_c = _mm512_mask_blend_pd(ok, zero, lo_f);
        let lo = _mm512_cvttpd_epi32(lo_c);
        let base = b.bins.as_ptr();
        let b0 = _mm512_cvtps_pd(_mm256_i32gather_ps::<4>(base, lo));
        let b1 = _mm512_cvtps_pd(_mm256_i32gather_ps::<4>(base.add(1), lo));
        let w1 = _mm512_sub_pd(idx, lo_c);
        let v = _mm512_add_pd(
            _mm512_mul_pd(w1, b1),
            _mm512_mul_pd(_mm512_sub_pd(set(1.0), w1), b0),
        );
        let v = _mm512_mask_blend_pd(ok, set(f64::NAN), v);
        _mm512_storeu_pd(c.intensity[k..k + 8].as_mut_ptr(), v);
        k += 8;
    }
    end
}

/// The whole groups of eight of [`probabilities`]; returns how many cells it appended.
///
/// # Safety
/// The CPU must have AVX-512F.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn probabilities(
    c: &CornerRuns,
    [top, bottom]: [usize; 2],
    n: usize,
    swept: Swept,
    out: &mut Vec<f64>,
) -> usize {
    let groups = n / 8 * 8;
    let at = out.len();
    out.resize(at + groups, 0.0);
    let load = |v: &[f64], i: usize| _mm512_loadu_pd(v[i..i + 8].as_ptr());
    let max4 =
        |v: [__m512d; 4]| _mm512_max_pd(_mm512_max_pd(v[0], v[1]), _mm512_max_pd(v[2], v[3]));
    let min4 =
        |v: [__m512d; 4]| _mm512_min_pd(_mm512_min_pd(v[0], v[1]), _mm512_min_pd(v[2], v[3]));
    let mut k = 0;
    while k < groups {
        let idx = [top + k, top + k + 1, bottom + k, bottom + k + 1];
        let g = idx.map(|i| load(&c.g2, i));
        let r = idx.map(|i| load(&c.rel, i));
        let p = idx.map(|i| load(&c.phi, i));
        let g2_hi = max4(g);
        let spread = _mm512_sub_pd(max4(r), min4(r));
        let inside = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(g2_hi, _mm512_set1_pd(swept.g2_fbr))
            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(g2_hi, _mm512_set1_pd(swept.g2_max))
            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(spread, _mm512_set1_pd(PI));
        let prob = _mm512_mask_blend_pd(
            inside,
            _mm512_set1_pd(-1.0),
            _mm512_sub_pd(max4(p), min4(p)),
        );
        _mm512_storeu_pd(out[at + k..at + k + 8].as_mut_ptr(), prob);
        k += 8;
    }
    groups
}
