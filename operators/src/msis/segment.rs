//! `msis.segment`: the beam segmentation of *Underwater feature extraction and pillar mapping*,
//! Section III-A. Per beam: bins outside [`min_range_m`, `max_range_m`] or below
//! `min_intensity` are dropped; the local maxima of what remains are taken strongest first,
//! each at least `min_separation_m` (the paper's d_m) from those taken; a Gaussian is fitted
//! around each, and a maximum whose variance falls outside [σ_l², σ_h²] is dropped as spurious.
//!
//! The Gaussian fit (the paper does not say how): least squares of ln v = a + b·r + c·r² over
//! the bins within `fit_half_width_m` of the maximum that pass the intensity threshold,
//! weighted by v² (Guo's weighting of Caruana's fit, robust to the noisy tails); σ² = −1/(2c).
//! A fit with c ≥ 0 (no peak) or fewer than three bins is dropped.

use crate::msg::{BeamHit, BeamHits, SonarBeam, NOTHING};
use nalgebra::{Matrix3, Vector3};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `msis.segment`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Intensity threshold, in the beam's units (SNR after `msis.snr`). Default 4.
    #[serde(default = "min_intensity")]
    pub min_intensity: f64,
    /// Nearest range kept, metres (the head's ringing). Default 1.
    #[serde(default = "min_range")]
    pub min_range_m: f64,
    /// Farthest range kept, metres. Default 18.
    #[serde(default = "max_range")]
    pub max_range_m: f64,
    /// d_m: least distance between two maxima of a beam, metres. Default 0.8.
    #[serde(default = "separation")]
    pub min_separation_m: f64,
    /// Half width of the window the Gaussian is fitted on, metres. Default 0.4.
    #[serde(default = "half_width")]
    pub fit_half_width_m: f64,
    /// σ_l: the narrowest Gaussian kept (1σ), metres. Default 0.04.
    #[serde(default = "sigma_low")]
    pub sigma_low_m: f64,
    /// σ_h: the widest Gaussian kept (1σ), metres. Default 0.5.
    #[serde(default = "sigma_high")]
    pub sigma_high_m: f64,
    /// Most hits kept per beam. Default 4.
    #[serde(default = "max_hits")]
    pub max_hits: usize,
    /// A simulator's hit is labelled with the target it lies within this range of, metres.
    /// Default 0.5.
    #[serde(default = "tolerance")]
    pub truth_tolerance_m: f64,
}

fn min_intensity() -> f64 {
    4.0
}
fn min_range() -> f64 {
    1.0
}
fn max_range() -> f64 {
    18.0
}
fn separation() -> f64 {
    0.8
}
fn half_width() -> f64 {
    0.4
}
fn sigma_low() -> f64 {
    0.04
}
fn sigma_high() -> f64 {
    0.5
}
fn max_hits() -> usize {
    4
}
fn tolerance() -> f64 {
    0.5
}

impl Default for Config {
    fn default() -> Self {
        serde_json::from_str("{}").expect("every parameter has a default")
    }
}

/// The weighted log-parabola fit around bin `peak`: (centre m, σ m), or None.
fn fit(bins: &[f32], bin_m: f64, peak: usize, c: &Config) -> Option<(f64, f64)> {
    let half = (c.fit_half_width_m / bin_m).round().max(1.0) as usize;
    let lo = peak.saturating_sub(half);
    let hi = (peak + half).min(bins.len() - 1);
    let mut a = Matrix3::<f64>::zeros();
    let mut b = Vector3::<f64>::zeros();
    let mut n = 0;
    let r0 = (peak as f64 + 0.5) * bin_m;
    for (i, &v) in bins.iter().enumerate().take(hi + 1).skip(lo) {
        let v = v as f64;
        if !(v >= c.min_intensity && v > 0.0) {
            continue;
        }
        let x = (i as f64 + 0.5) * bin_m - r0;
        let w = v * v;
        let row = Vector3::new(1.0, x, x * x);
        a += row * row.transpose() * w;
        b += row * (w * v.ln());
        n += 1;
    }
    if n < 3 {
        return None;
    }
    let s = a.try_inverse()? * b;
    if s[2] >= 0.0 {
        return None;
    }
    let sigma2 = -1.0 / (2.0 * s[2]);
    let centre = r0 - s[1] / (2.0 * s[2]);
    (sigma2.is_finite() && (centre - r0).abs() <= c.fit_half_width_m)
        .then_some((centre, sigma2.sqrt()))
}

/// The hits of one beam (ranges in metres), strongest first.
pub fn segment(bins: &[f32], bin_m: f64, c: &Config) -> Vec<(f64, f64, f64)> {
    let keep = |i: usize| {
        let r = (i as f64 + 0.5) * bin_m;
        let v = bins[i] as f64;
        v >= c.min_intensity && r >= c.min_range_m && r <= c.max_range_m
    };
    let mut maxima: Vec<usize> = (0..bins.len())
        .filter(|&i| keep(i))
        .filter(|&i| {
            let v = bins[i];
            (i == 0 || bins[i - 1] <= v) && (i + 1 == bins.len() || bins[i + 1] < v)
        })
        .collect();
    maxima.sort_by(|&a, &b| bins[b].total_cmp(&bins[a]).then(a.cmp(&b)));
    let sep = (c.min_separation_m / bin_m).max(0.0);
    let mut taken: Vec<usize> = Vec::new();
    let mut hits = Vec::new();
    for i in maxima {
        if taken.iter().any(|&j| ((i as f64) - (j as f64)).abs() < sep) {
            continue;
        }
        taken.push(i);
        let Some((centre, sigma)) = fit(bins, bin_m, i, c) else {
            continue;
        };
        if sigma >= c.sigma_low_m && sigma <= c.sigma_high_m {
            hits.push((centre, bins[i] as f64, sigma));
            if hits.len() >= c.max_hits {
                break;
            }
        }
    }
    hits
}

pub struct Segment {
    c: Config,
    malformed: u64,
}

impl Map for Segment {
    const NAME: &'static str = "msis.segment";
    const SUMMARY: &'static str =
        "Hits of a scanning-sonar beam: thresholds, separated maxima, Gaussian width test";
    type Config = Config;
    type In = SonarBeam;
    type Out = BeamHits;
    const INPUT: In<SonarBeam> = In::new("beams", "scanning-sonar beams");
    const OUTPUT: Out<BeamHits> = Out::new("hits", "each beam's hits (possibly none)");

    fn new(c: Config, _: &BuildContext) -> Result<Self, ConfigError> {
        check::finite("min_intensity", c.min_intensity)?;
        check::non_negative("min_range_m", c.min_range_m)?;
        check::positive("max_range_m", c.max_range_m)?;
        check::positive("min_separation_m", c.min_separation_m)?;
        check::positive("fit_half_width_m", c.fit_half_width_m)?;
        check::positive("sigma_low_m", c.sigma_low_m)?;
        check::positive("sigma_high_m", c.sigma_high_m)?;
        check::positive("truth_tolerance_m", c.truth_tolerance_m)?;
        check::count_in("max_hits", c.max_hits, 1, 1000)?;
        if c.sigma_high_m < c.sigma_low_m {
            return Err(ConfigError::key(
                "sigma_high_m",
                format!(
                    "σ_h ({}) must not be below σ_l ({})",
                    c.sigma_high_m, c.sigma_low_m
                ),
            ));
        }
        Ok(Segment { c, malformed: 0 })
    }

    /// A beam with no bins or no finite positive bin size is skipped and counted.
    fn map(&mut self, b: &SonarBeam) -> Result<Option<BeamHits>, OpError> {
        if b.bins.is_empty() || !(b.bin_size_m > 0.0 && b.bin_size_m.is_finite()) {
            self.malformed += 1;
            return Ok(None);
        }
        let hits = segment(&b.bins, b.bin_size_m, &self.c)
            .into_iter()
            .map(|(range_m, intensity, sigma_m)| {
                let (truth, truth_pillar) = match &b.truth {
                    None => (None, None),
                    Some(t) => t
                        .targets
                        .iter()
                        .map(|g| ((g.range_m - range_m).abs(), g))
                        .filter(|(d, _)| *d <= self.c.truth_tolerance_m)
                        .min_by(|a, b| a.0.total_cmp(&b.0))
                        .map_or((Some(NOTHING), None), |(_, g)| (Some(g.label), g.pillar)),
                };
                BeamHit {
                    range_m,
                    intensity,
                    sigma_m,
                    truth,
                    truth_pillar,
                }
            })
            .collect();
        Ok(Some(BeamHits {
            time: b.time,
            bearing_rad: b.bearing_rad,
            hits,
        }))
    }

    fn finish(&mut self) -> Result<(), OpError> {
        if self.malformed > 0 {
            tracing::warn!(
                "msis.segment: {} malformed beam(s) skipped (no bins or no bin size)",
                self.malformed
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_separated_gaussians_are_found_and_a_spike_is_not() {
        let bin = 0.1;
        let mut bins = vec![1.0f32; 200];
        for (i, v) in bins.iter_mut().enumerate() {
            let r = (i as f64 + 0.5) * bin;
            *v += (20.0 * (-0.5 * ((r - 5.0) / 0.15f64).powi(2)).exp()) as f32;
            *v += (12.0 * (-0.5 * ((r - 9.03) / 0.2f64).powi(2)).exp()) as f32;
        }
        bins[150] = 30.0; // one bin: far narrower than σ_l
        let hits = segment(&bins, bin, &Config::default());
        assert_eq!(hits.len(), 2, "{hits:?}");
        assert!((hits[0].0 - 5.0).abs() < 0.03 && (hits[0].2 - 0.15).abs() < 0.05);
        assert!((hits[1].0 - 9.03).abs() < 0.03, "{hits:?}");
    }

    #[test]
    fn maxima_closer_than_d_m_keep_the_stronger() {
        let bin = 0.1;
        let bins: Vec<f32> = (0..100)
            .map(|i| {
                let r = (i as f64 + 0.5) * bin;
                let g = |c: f64, a: f64| a * (-0.5 * ((r - c) / 0.12f64).powi(2)).exp();
                (1.0 + g(4.0, 10.0) + g(4.5, 20.0)) as f32
            })
            .collect();
        let hits = segment(&bins, bin, &Config::default());
        assert_eq!(hits.len(), 1);
        assert!((hits[0].0 - 4.5).abs() < 0.1, "{hits:?}");
    }
}
