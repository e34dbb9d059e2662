//! The grey scale of sonar images: values optionally log-compressed, stretched between two
//! percentiles of the image's own values, then gamma-corrected. NaN (no data) is drawn black.

/// How values become greys.
#[derive(Clone, Copy, Debug)]
pub struct Stretch {
    pub low_percentile: f64,
    pub high_percentile: f64,
    pub log: bool,
    pub gamma: f64,
}

impl Stretch {
    /// A stretch from a sink's parameters, checked: percentiles in 0-100, low under high,
    /// gamma positive; errors name the parameter.
    pub fn checked(
        low_percentile: f64,
        high_percentile: f64,
        log: bool,
        gamma: f64,
    ) -> Result<Stretch, sonarflow_runtime::ConfigError> {
        use sonarflow_runtime::{check, ConfigError};
        check::in_range("low_percentile", low_percentile, 0.0, 100.0)?;
        check::in_range("high_percentile", high_percentile, 0.0, 100.0)?;
        if low_percentile >= high_percentile {
            let why =
                format!("must exceed `low_percentile` ({low_percentile}), got {high_percentile}");
            return Err(ConfigError::key("high_percentile", why));
        }
        check::positive("gamma", gamma)?;
        Ok(Stretch {
            low_percentile,
            high_percentile,
            log,
            gamma,
        })
    }

    /// The value drawn for sample `v` (NaN stays NaN).
    pub fn value(&self, v: f32) -> f32 {
        if !v.is_finite() {
            f32::NAN
        } else if self.log {
            (1.0 + v.max(0.0)).ln()
        } else {
            v
        }
    }

    /// The stretch's bounds over `values` (already through [`Stretch::value`]): the values at
    /// the two percentiles' ranks, by selection (linear time; the same values a full sort
    /// would give at those ranks). Never empty.
    pub fn bounds(&self, values: impl Iterator<Item = f32>) -> (f32, f32) {
        let mut values: Vec<f32> = values.filter(|v| v.is_finite()).collect();
        if values.is_empty() {
            return (0.0, 1.0);
        }
        let n = values.len();
        let mut at = |p: f64| {
            let i = (((p / 100.0) * (n - 1) as f64).round() as usize).min(n - 1);
            *values.select_nth_unstable_by(i, |a, b| a.total_cmp(b)).1
        };
        let (lo, hi) = (at(self.low_percentile), at(self.high_percentile));
        (lo, if hi > lo { hi } else { lo + 1.0 })
    }

    /// The grey of value `v` (through [`Stretch::value`]) between `bounds`.
    pub fn grey(&self, v: f32, (lo, hi): (f32, f32)) -> u8 {
        if v.is_finite() {
            let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0) as f64;
            // t¹ is t exactly: no power for the usual gamma (a power per pixel was most of a
            // waterfall row's cost).
            let t = if self.gamma == 1.0 {
                t
            } else {
                t.powf(self.gamma)
            };
            (t * 255.0).round() as u8
        } else {
            0
        }
    }
}
