//! The two transcendental functions of the map's inner loop, eq. (3)'s normal CDF Φ and the
//! corner azimuth's arctangent, computed the way that loop needs them.
//!
//! - Φ is a cubic Hermite interpolation of a table of Φ and its derivative φ on [−9, 9] at
//!   steps of 1/128; outside, Φ is 0 or 1 (Φ(−9) ≈ 1.1e-19). The interpolation error is at
//!   most h⁴/384 · max|Φ⁗| ≈ 5e-12 (tested against `erfc` below).
//! - The azimuth is exact (a series, to ≈1e-12 rad) within ±atan(0.1) ≈ ±5.7° of the acoustic
//!   axis, where Φ(azimuth/σ) is not yet saturated for beams up to α_h ≈ 1.2°; elsewhere a
//!   polynomial good to 1e-5 rad serves, because there only the order of the corner azimuths
//!   and whether they span more than π matter. Wider beams get the exact `atan2` everywhere
//!   ([`Azimuth::new`] decides from σ).

use std::f64::consts::{FRAC_PI_2, PI, SQRT_2};
use std::sync::OnceLock;

/// Where the table ends: Φ(±9) is 1 or 0 to within 1.2e-19.
pub(crate) const PHI_RANGE: f64 = 9.0;
const PHI_STEPS_PER_UNIT: f64 = 128.0;

/// Entries of the table: −9, −9 + h, …, 9.
const TABLE_LEN: usize = (2.0 * PHI_RANGE * PHI_STEPS_PER_UNIT) as usize + 1;

/// The last entry an interpolation starts from.
const LAST: usize = TABLE_LEN - 2;

/// The (Φ, h·φ) pairs at −9, −9 + h, …, 9; of fixed length, so that the clamped indices of
/// [`NormalCdf::eval_lane`] need no check.
pub(crate) type PhiTable = [[f64; 2]; TABLE_LEN];

/// Φ by cubic Hermite interpolation of a table of (Φ, h·φ) pairs.
pub struct NormalCdf {
    table: Box<PhiTable>,
}

impl NormalCdf {
    /// The shared table (2305 pairs, 37 KB), built once.
    pub fn get() -> &'static NormalCdf {
        static TABLE: OnceLock<NormalCdf> = OnceLock::new();
        TABLE.get_or_init(|| {
            let h = 1.0 / PHI_STEPS_PER_UNIT;
            let mut table = Box::new([[0.0; 2]; TABLE_LEN]);
            for (i, entry) in table.iter_mut().enumerate() {
                let x = -PHI_RANGE + i as f64 * h;
                let density = (-0.5 * x * x).exp() / (2.0 * PI).sqrt();
                *entry = [exact_phi(x), h * density];
            }
            NormalCdf { table }
        })
    }

    /// Φ(x).
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        if x.is_nan() || x <= -PHI_RANGE {
            // A corner without azimuth counts as not observed.
            return 0.0;
        }
        if x >= PHI_RANGE {
            return 1.0;
        }
        let u = (x + PHI_RANGE) * PHI_STEPS_PER_UNIT;
        hermite(&self.table, u, (u as usize).min(LAST))
    }

    pub(crate) fn table(&self) -> &PhiTable {
        &self.table
    }

    /// [`Self::eval`] without branches, for vectorised loops, on [`Self::table`]: the same
    /// bits.
    #[inline(always)]
    pub(crate) fn eval_lane(table: &PhiTable, x: f64) -> f64 {
        let u = (x + PHI_RANGE) * PHI_STEPS_PER_UNIT;
        // `eval`'s index wherever `eval` interpolates (−9 < x < 9, so 0 < u < LAST + 2); the
        // lanes outside get a valid index and are replaced below. NaN becomes 0.
        let i = (u.max(0.0).min(LAST as f64) as i32 as usize).min(LAST);
        let v = hermite(table, u, i);
        let v = if x >= PHI_RANGE { 1.0 } else { v };
        if x.is_nan() | (x <= -PHI_RANGE) {
            0.0
        } else {
            v
        }
    }
}

/// The interpolation at u = (x + 9) / h from entry i ≤ LAST.
#[inline(always)]
fn hermite(table: &PhiTable, u: f64, i: usize) -> f64 {
    let t = u - i as f64;
    let ([p0, m0], [p1, m1]) = (table[i], table[i + 1]);
    // Cubic Hermite basis on [0, 1] with the tangents already scaled by h.
    let t2 = t * t;
    let t3 = t2 * t;
    (2.0 * t3 - 3.0 * t2 + 1.0) * p0
        + (t3 - 2.0 * t2 + t) * m0
        + (-2.0 * t3 + 3.0 * t2) * p1
        + (t3 - t2) * m1
}

/// Φ(x) = erfc(−x/√2) / 2, the reference the table is built from.
pub fn exact_phi(x: f64) -> f64 {
    0.5 * libm::erfc(-x / SQRT_2)
}

/// The series' coefficients of t³, t⁵, …, t¹¹.
const ATAN_SERIES: [f64; 5] = [-1.0 / 3.0, 1.0 / 5.0, -1.0 / 7.0, 1.0 / 9.0, -1.0 / 11.0];

/// atan(t) for |t| ≤ 0.1 by its series to t¹¹ (truncation below 1e-13).
#[inline(always)]
fn atan_small(t: f64) -> f64 {
    let [c3, c5, c7, c9, c11] = ATAN_SERIES;
    let t2 = t * t;
    t * (1.0 + t2 * (c3 + t2 * (c5 + t2 * (c7 + t2 * (c9 + t2 * c11)))))
}

/// The minimax polynomial's coefficients of a, a³, …, a⁹.
const ATAN_COARSE: [f64; 5] = [
    0.999_866_0,
    -0.330_299_5,
    0.180_141_0,
    -0.085_133_0,
    0.020_835_1,
];

/// atan2(y, x) to within 1e-5 rad (a minimax polynomial on [0, 1] and the octant symmetries).
#[inline]
fn atan2_coarse(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ax < ay { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let a = lo / hi;
    let s = a * a;
    let [c1, c3, c5, c7, c9] = ATAN_COARSE;
    let mut r = a * (c1 + s * (c3 + s * (c5 + s * (c7 + s * c9))));
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// The azimuth atan2(y, x) of a corner, relative to the acoustic axis (+x), exact where eq. (3)
/// needs it.
#[derive(Clone, Copy, Debug)]
pub struct Azimuth {
    coarse_outside: bool,
}

/// |y / x| up to which the azimuth is computed by the series.
const NEAR_AXIS: f64 = 0.1;

impl Azimuth {
    /// For a beam of azimuth standard deviation `sigma` (radians): the coarse polynomial is used
    /// off the axis only if Φ is saturated there (|azimuth| ≥ atan(0.1) ≥ 9σ).
    pub fn new(sigma: f64) -> Azimuth {
        Azimuth {
            coarse_outside: PHI_RANGE * sigma <= NEAR_AXIS.atan(),
        }
    }

    /// [`Self::eval`] near the axis (its bits), without branches; NaN elsewhere.
    #[inline(always)]
    pub(crate) fn near_axis_lane(y: f64, x: f64) -> f64 {
        let near = (x > 0.0) & (y.abs() < NEAR_AXIS * x);
        let series = atan_small(y / x);
        if near {
            series
        } else {
            f64::NAN
        }
    }

    #[inline]
    pub fn eval(&self, y: f64, x: f64) -> f64 {
        if x > 0.0 && y.abs() < NEAR_AXIS * x {
            atan_small(y / x)
        } else if self.coarse_outside {
            atan2_coarse(y, x)
        } else {
            y.atan2(x)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_matches_erfc() {
        let phi = NormalCdf::get();
        let mut worst: f64 = 0.0;
        for k in -200_000..=200_000 {
            let x = k as f64 * 5e-5; // [−10, 10], off the table's knots
            worst = worst.max((phi.eval(x) - exact_phi(x)).abs());
        }
        assert!(worst < 1e-11, "worst error {worst:e}");
        assert_eq!(phi.eval(f64::NAN), 0.0);
        assert_eq!(phi.eval(-20.0), 0.0);
        assert_eq!(phi.eval(20.0), 1.0);
    }

    #[test]
    fn the_azimuth_is_exact_near_the_axis_and_close_elsewhere() {
        let az = Azimuth::new(0.5f64.to_radians());
        let (mut near, mut far): (f64, f64) = (0.0, 0.0);
        for i in 0..720 {
            for r in [0.05, 1.0, 30.0] {
                let a = (i as f64 + 0.37) * PI / 360.0 - PI;
                let (y, x) = (r * a.sin(), r * a.cos());
                let err = (az.eval(y, x) - y.atan2(x)).abs();
                if a.abs() < 0.09 {
                    near = near.max(err);
                } else {
                    far = far.max(err);
                }
            }
        }
        for t in [-0.0999, -0.05, -1e-6, 0.0, 1e-6, 0.05, 0.0999] {
            near = near.max((az.eval(t, 1.0) - t.atan()).abs());
        }
        assert!(near < 1e-12, "near the axis {near:e}");
        assert!(far < 2e-5, "off the axis {far:e}");
        assert_eq!(az.eval(0.0, 0.0), 0.0);
        // A wide beam needs the exact arctangent everywhere.
        let wide = Azimuth::new(5f64.to_radians());
        assert_eq!(wide.eval(0.7, -0.2), 0.7f64.atan2(-0.2));
    }
}
