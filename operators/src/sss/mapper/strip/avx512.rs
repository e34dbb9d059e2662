//! A line pair's cells into the map eight at a time with AVX-512, where the line pair runs
//! along a grid row (its cells, and their V(q) and P(q), are consecutive in memory). It does
//! what the scalar loop of [`super::ProbabilisticMapper::fill_in_strip`] does cell by cell,
//! with the same floating-point operations in the same order, and lists cells in the same
//! order; the strip fill's tests hold it to the general fill's bits.

use super::{RowCells, Sums, ACCEPTED, REACHED};
use std::arch::x86_64::*;

/// Each byte's bit `flag` of eight flag bytes, as a mask (byte j to bit j).
#[target_feature(enable = "bmi2")]
fn bits(flags: u64, flag: u8) -> u8 {
    _pext_u64(flags, u64::from_le_bytes([flag; 8])) as u8
}

/// The whole groups of eight of `row`'s cells: eq. (3)'s count, the kNN fill candidates, and
/// for accepted cells eq. (5)-(7) as [`super::super::accumulate`] computes them; with
/// `visited`, each reached cell is stamped there. Returns how many cells it took and how
/// often eq. (3) and eq. (5) were evaluated.
///
/// # Safety
/// The CPU must have AVX-512F, AVX-512VL and BMI2.
#[target_feature(enable = "avx512f,avx512vl,bmi2")]
pub(super) unsafe fn enter(
    row: &RowCells<'_>,
    sums: &mut Sums<'_>,
    mut visited: Option<(&mut [u32], u32)>,
) -> (usize, u64, u64) {
    let groups = row.flags.len() / 8 * 8;
    let (mut eq3, mut eq5) = (0u64, 0u64);
    let zero = _mm512_setzero_pd();
    let (one, inf) = (_mm512_set1_pd(1.0), _mm512_set1_pd(f64::INFINITY));
    // V and P of eight cells lie interleaved in two vectors: the lanes that pick each out,
    // and the lanes that put them back.
    let pick_v = _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14);
    let pick_p = _mm512_setr_epi64(1, 3, 5, 7, 9, 11, 13, 15);
    let put_lo = _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11);
    let put_hi = _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15);
    let load = |v: &[f64], q: usize| _mm512_loadu_pd(v[q..q + 8].as_ptr());
    for q in (0..groups).step_by(8) {
        let flags = u64::from_le_bytes(row.flags[q..q + 8].try_into().expect("eight flags"));
        let reached = bits(flags, REACHED);
        if reached == 0 {
            continue;
        }
        let accepted = reached & bits(flags, ACCEPTED);
        let cell = row.cell0 + q;
        if let Some((stamps, stamp)) = visited.as_mut() {
            let at = stamps[cell..cell + 8].as_mut_ptr() as *mut i32;
            _mm256_mask_storeu_epi32(at, reached, _mm256_set1_epi32(*stamp as i32));
        }
        let prob = load(row.probs, q);
        eq3 += (reached & _mm512_cmp_pd_mask::<_CMP_GE_OQ>(prob, zero)).count_ones() as u64;
        // Reached, not accepted, P > 0: a kNN fill candidate.
        let mut faint = reached & !accepted & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(prob, zero);
        while faint != 0 {
            let k = cell + faint.trailing_zeros() as usize;
            faint &= faint - 1;
            if !sums.faint[k] {
                sums.faint[k] = true;
                sums.faint_cells.push(k as u32);
            }
        }
        if accepted == 0 {
            continue;
        }
        eq5 += accepted.count_ones() as u64;
        // eq. (5)-(7): the corners' mean without the NaN ones, summed from +0 in the order
        // (r, c), (r, c + 1), (r + 1, c), (r + 1, c + 1). Dividing by the count of finite
        // corners gives the scalar code's bits: it multiplies by 1/4 and 1/2, exactly.
        let (mut sum, mut valid) = (zero, zero);
        for value in [
            load(row.top, q),
            load(row.top, q + 1),
            load(row.bottom, q),
            load(row.bottom, q + 1),
        ] {
            let finite = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(_mm512_abs_pd(value), inf);
            sum = _mm512_add_pd(sum, _mm512_maskz_mov_pd(finite, value));
            valid = _mm512_mask_add_pd(valid, finite, valid, one);
        }
        let ok = accepted & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(valid, zero);
        if ok == 0 {
            continue;
        }
        let mean = _mm512_div_pd(sum, valid);
        let at = sums.vp[cell..cell + 8].as_mut_ptr() as *mut f64;
        let (lo, hi) = (_mm512_loadu_pd(at), _mm512_loadu_pd(at.add(8)));
        let (v, p) = (
            _mm512_permutex2var_pd(lo, pick_v, hi),
            _mm512_permutex2var_pd(lo, pick_p, hi),
        );
        // First observations widen the row's touched columns.
        let first = ok & _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(p, zero);
        if first != 0 {
            let col = row.col0 + q;
            let (lo, hi) = (first.trailing_zeros(), 8 - first.leading_zeros());
            sums.touched[row.row].widen(col + lo as usize, col + hi as usize);
        }
        let v = _mm512_mask_add_pd(v, ok, v, _mm512_mul_pd(prob, mean)); // eq. (6)
        let p = _mm512_mask_add_pd(p, ok, p, prob); // eq. (7)
        _mm512_storeu_pd(at, _mm512_permutex2var_pd(v, put_lo, p));
        _mm512_storeu_pd(at.add(8), _mm512_permutex2var_pd(v, put_hi, p));
        // Observed: the runs of consecutive lanes (one, as a rule).
        let mut rest = ok;
        while rest != 0 {
            let first = rest.trailing_zeros();
            let len = (!(rest >> first)).trailing_zeros();
            sums.observed.push(cell + first as usize, len as usize, 1);
            rest &= !(((1u16 << len) - 1) << first) as u8;
        }
        let at = sums.observations[cell..cell + 8].as_mut_ptr() as *mut i32;
        let seen = _mm256_loadu_si256(at as *const __m256i);
        let seen = _mm256_mask_add_epi32(seen, ok, seen, _mm256_set1_epi32(1));
        _mm256_storeu_si256(at as *mut __m256i, seen);
    }
    (groups, eq3, eq5)
}
