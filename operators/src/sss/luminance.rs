//! The luminance fit behind `sss.normalize` (*Side-scan sonar based landmark detection for
//! underwater vehicles*, Section III): each side is `I(r_s) = L(r_s) R(r_s)`, the luminance `L̂`
//! a smoothing spline through the side's valid bins (csaps convention, x the bin index,
//! [`super::spline`]), and the output `I / L̂`, centred on 1.
//!
//! **Robust fit (ours, on by default).** With the paper's p = 6·10⁻⁶ the spline follows
//! anything longer than about 20 bins (0.6 m at 3 cm bins). A shadow of a few metres (low
//! altitude, far range) then pulls the fit down inside it: the seabed just after the shadow is
//! divided by too small a luminance and comes out as a false echo (measured: 1.5-1.7 times the
//! seabed over the first 20 bins after a 40-70 bin shadow), which turns elevated objects into
//! lowered ones in the class vote; and where the fit reaches zero the bins become NaN, which
//! the detector reads as unobserved. The robust fit refits the spline without the bins whose
//! ratio to the fit, averaged over `window_bins`, lies outside [`dark_ratio`, `bright_ratio`]
//! (shadows and strong echoes: not luminance), up to `iterations` times, and evaluates it at
//! every bin. `enabled = false` is the paper's single fit.

use super::spline::fit;
use sonarflow_runtime::{check, ConfigError};

/// The robust luminance fit's parameters (`sss.normalize`'s `robust` table).
#[derive(Clone, Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RobustFit {
    /// Refit the luminance without shadows and strong echoes. Default true; false is the
    /// paper's single fit.
    pub enabled: bool,
    /// Bins whose local mean ratio to the fit is below this are left out. Default 0.5.
    pub dark_ratio: f64,
    /// Bins whose local mean ratio to the fit is above this are left out. Default 2.0.
    pub bright_ratio: f64,
    /// The ratio is averaged over this many bins (centred) before it is judged, so single
    /// dark speckle bins stay in. Default 5.
    pub window_bins: usize,
    /// Refits at most. Default 3.
    pub iterations: usize,
}

impl Default for RobustFit {
    fn default() -> Self {
        RobustFit {
            enabled: true,
            dark_ratio: 0.5,
            bright_ratio: 2.0,
            window_bins: 5,
            iterations: 3,
        }
    }
}

impl RobustFit {
    /// The paper's single fit.
    pub fn off() -> Self {
        RobustFit {
            enabled: false,
            ..RobustFit::default()
        }
    }

    /// Each parameter in its range, by its key under `robust`.
    pub fn check(&self) -> Result<(), ConfigError> {
        check::in_open_range("robust.dark_ratio", self.dark_ratio, 0.0, 1.0)?;
        check::finite("robust.bright_ratio", self.bright_ratio)?;
        check::at_least("robust.bright_ratio", self.bright_ratio, 1.0)?;
        check::count_in("robust.window_bins", self.window_bins, 1, 1001)?;
        check::count_in("robust.iterations", self.iterations, 0, 20)
    }
}

/// Divides the valid bins of one side by the luminance fitted with smoothing `p` (robust or
/// the paper's single fit, as `c` says); a bin whose fit is not positive becomes NaN (it cannot
/// be normalised).
pub fn normalize_side(samples: &mut [f32], p: f64, c: &RobustFit) {
    let valid = samples.iter().enumerate().filter(|(_, v)| v.is_finite());
    let (x, y): (Vec<f64>, Vec<f64>) = valid.map(|(i, v)| (i as f64, *v as f64)).unzip();
    if x.len() < 3 {
        return;
    }
    let mut lum = fit(&x, &y, p).values().to_vec();
    if c.enabled {
        let mut keep = vec![true; x.len()];
        for _ in 0..c.iterations {
            let next = luminance_bins(&y, &lum, c);
            let kept = next.iter().filter(|k| **k).count();
            // Too little seabed left to say what the luminance is: keep the last fit.
            if next == keep || kept < 3 || kept * 4 < x.len() {
                break;
            }
            keep = next;
            let (xk, yk): (Vec<f64>, Vec<f64>) = x
                .iter()
                .zip(&y)
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|((a, b), _)| (*a, *b))
                .unzip();
            let s = fit(&xk, &yk, p);
            let mut hint = 0;
            lum = x.iter().map(|&xi| s.eval(xi, &mut hint)).collect();
        }
    }
    for (&xi, f) in x.iter().zip(lum) {
        let v = &mut samples[xi as usize];
        *v = if f > 1e-9 {
            (*v as f64 / f) as f32
        } else {
            f32::NAN
        };
    }
}

/// Which valid bins look like luminance: a positive fit and a ratio to it, averaged over the
/// centred `window_bins` (a running sum, O(n)), within [dark_ratio, bright_ratio]. A bin whose
/// fit is not positive counts as ratio 0.
fn luminance_bins(y: &[f64], lum: &[f64], c: &RobustFit) -> Vec<bool> {
    let n = y.len();
    let q: Vec<f64> = y
        .iter()
        .zip(lum)
        .map(|(v, f)| if *f > 1e-9 { v / f } else { 0.0 })
        .collect();
    let half = c.window_bins / 2;
    let mut prefix = vec![0.0; n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + q[i];
    }
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            let m = (prefix[b] - prefix[a]) / (b - a) as f64;
            lum[i] > 1e-9 && m >= c.dark_ratio && m <= c.bright_ratio
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: f64 = 6.0e-6;

    fn paper() -> RobustFit {
        RobustFit::off()
    }

    #[test]
    fn a_side_of_constant_reflectance_under_a_smooth_luminance_becomes_one() {
        // Luminance falling linearly with range, reflectance 1: a spline reproduces a line
        // exactly, so every bin comes out at 1, robust or not.
        for c in [paper(), RobustFit::default()] {
            let mut side: Vec<f32> = (0..200).map(|i| 2.0 - i as f32 * 0.005).collect();
            side[..20].fill(f32::NAN); // the blind zone stays NaN and is not fitted
            normalize_side(&mut side, P, &c);
            assert!(side[..20].iter().all(|v| v.is_nan()));
            assert!(
                side[20..].iter().all(|v| (v - 1.0).abs() < 1e-4),
                "{side:?}"
            );
        }
    }

    #[test]
    fn a_bright_echo_stands_out_of_the_fit() {
        for c in [paper(), RobustFit::default()] {
            let mut side = vec![1.0f32; 300];
            side[150] = 3.0;
            normalize_side(&mut side, P, &c);
            assert!(side[150] > 2.0 && (side[10] - 1.0).abs() < 0.05);
        }
    }

    /// A speckled side with a decaying luminance, an echo of 12 bins at three times the seabed
    /// and a shadow of `len` bins after it (2 % of the seabed plus a floor).
    fn side_with_shadow(len: usize, seed: u64) -> (Vec<f32>, usize) {
        let mut r = crate::rng::Rng::new(seed);
        let mut side: Vec<f32> = (0..1000)
            .map(|i| {
                if i < 200 {
                    return f32::NAN;
                }
                let l = 3000.0 * (-(i as f64 - 200.0) / 600.0).exp();
                let speckle: f64 = (0..16).map(|_| -r.uniform().ln()).sum::<f64>() / 16.0;
                (l * speckle) as f32
            })
            .collect();
        for v in &mut side[500..512] {
            *v *= 3.0;
        }
        let end = 512 + len;
        for v in &mut side[512..end] {
            *v = *v * 0.02 + 10.0;
        }
        (side, end)
    }

    fn mean(v: &[f32]) -> f64 {
        v.iter().map(|x| *x as f64).sum::<f64>() / v.len() as f64
    }

    #[test]
    fn the_paper_fit_makes_a_false_echo_after_a_long_shadow_and_the_robust_fit_does_not() {
        for len in [40, 70, 120] {
            let (raw, end) = side_with_shadow(len, 3);
            let mut plain = raw.clone();
            normalize_side(&mut plain, P, &paper());
            let mut robust = raw;
            normalize_side(&mut robust, P, &RobustFit::default());
            let after_plain = mean(&plain[end..end + 20]);
            let after_robust = mean(&robust[end..end + 20]);
            // The seabed after the shadow: the paper's fit lifts it well above 1 (a false
            // echo), the robust fit keeps it at the seabed's level.
            assert!(after_plain > 1.3, "len {len}: {after_plain}");
            assert!(
                (after_robust - 1.0).abs() < 0.1,
                "len {len}: {after_robust}"
            );
            // The shadow stays a shadow, with no NaN (unobserved) bins inside it.
            assert!(robust[512..end].iter().all(|v| v.is_finite() && *v < 0.2));
            // The echo keeps its contrast: three times the seabed, within the speckle.
            assert!((mean(&robust[500..512]) - 3.0).abs() < 0.4);
        }
        // The paper's fit reaches zero inside a 120-bin shadow: NaN bins, read as unobserved.
        let (mut raw, end) = side_with_shadow(120, 3);
        normalize_side(&mut raw, P, &paper());
        assert!(raw[512..end].iter().any(|v| v.is_nan()));
    }

    #[test]
    fn single_look_speckle_alone_is_not_cut_out() {
        // Rayleigh amplitudes (one look) on a constant luminance: the robust fit leaves the
        // level where the paper's fit puts it.
        let mut r = crate::rng::Rng::new(5);
        let raw: Vec<f32> = (0..800).map(|_| 100.0 * r.rayleigh() as f32).collect();
        let (mut a, mut b) = (raw.clone(), raw);
        normalize_side(&mut a, P, &paper());
        normalize_side(&mut b, P, &RobustFit::default());
        assert!(
            (mean(&a) - mean(&b)).abs() < 0.03,
            "{} {}",
            mean(&a),
            mean(&b)
        );
    }
}
