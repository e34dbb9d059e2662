//! Summaries over runs: a cell's statistics (mean, sd, min, max, median, 95 % interval of the
//! mean), the runs that make a cell, and numbers written for people.

use super::exec::RunResult;
use super::file::Stat;
use super::plan::Run;

/// Summary statistics of one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for one value.
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    pub median: f64,
    /// Half-width of the 95 % confidence interval of the mean (Student's t, n − 1 degrees of
    /// freedom); 0 for one value.
    pub ci95: f64,
}

impl Stats {
    pub fn of(x: &[f64]) -> Option<Stats> {
        if x.is_empty() {
            return None;
        }
        let n = x.len();
        let mean = x.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let mut sorted = x.to_vec();
        sorted.sort_by(f64::total_cmp);
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
        };
        let ci95 = if n > 1 {
            t975(n - 1) * sd / (n as f64).sqrt()
        } else {
            0.0
        };
        Some(Stats {
            n,
            mean,
            sd,
            min: sorted[0],
            max: sorted[n - 1],
            median,
            ci95,
        })
    }

    pub fn show(&self, stat: Stat) -> String {
        match stat {
            Stat::Mean => num(self.mean),
            Stat::MeanSd => format!("{} ± {}", num(self.mean), num(self.sd)),
            Stat::Median => num(self.median),
            Stat::Min => num(self.min),
            Stat::Max => num(self.max),
            Stat::Sd => num(self.sd),
            Stat::N => self.n.to_string(),
            Stat::Ci95 => format!(
                "{} [{}, {}]",
                num(self.mean),
                num(self.mean - self.ci95),
                num(self.mean + self.ci95)
            ),
        }
    }
}

/// The 97.5 % quantile of Student's t with `df` degrees of freedom (tabulated to 30, then
/// interpolated in 1/df towards the normal's 1.960).
pub fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => T[df - 1],
        // Between df = 30 (2.042) and ∞ (1.960), linear in 1/df: within 0.002 of the exact.
        _ => 1.960 + (2.042 - 1.960) * 30.0 / df as f64,
    }
}

/// A number for people: integers as integers, the rest to four significant figures (below
/// 10⁻⁴ in scientific notation).
pub fn num(x: f64) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    if x == x.round() && x.abs() < 1e12 {
        return format!("{x:.0}");
    }
    if x.abs() < 1e-4 {
        // Rounding residue (a spread of 7e-15) or a small quantity: not zeros.
        return format!("{x:.3e}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (3 - magnitude).clamp(0, 8) as usize;
    format!("{x:.decimals$}")
}

/// The distinct values of a setting over the runs, in the plan's order.
pub fn levels(key: &str, results: &[(Run, Option<RunResult>)]) -> Vec<toml::Value> {
    let mut out: Vec<toml::Value> = Vec::new();
    for (r, _) in results {
        if let Some((_, v)) = r.settings.iter().find(|s| s.0 == key) {
            if !out.contains(v) {
                out.push(v.clone());
            }
        }
    }
    out
}

/// The values of `name` over the successful runs whose settings match every (key, value).
pub fn cell(
    results: &[(Run, Option<RunResult>)],
    at: &[(&str, &toml::Value)],
    name: &str,
) -> Vec<f64> {
    results
        .iter()
        .filter(|(r, _)| {
            at.iter()
                .all(|(k, v)| r.settings.iter().any(|s| s.0 == *k && &s.1 == *v))
        })
        .filter_map(|(_, res)| res.as_ref().filter(|x| x.ok()))
        .filter_map(|x| x.values.get(name).and_then(|v| v.as_f64()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_a_cell() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(
            (s.n, s.mean, s.min, s.max, s.median),
            (4, 2.5, 1.0, 4.0, 2.5)
        );
        assert!((s.sd - 1.290_994).abs() < 1e-6);
        // t(0.975, 3) = 3.182: 3.182 · 1.291 / 2.
        assert!((s.ci95 - 2.054).abs() < 1e-3);
        let one = Stats::of(&[5.0]).unwrap();
        assert_eq!((one.sd, one.ci95, one.median), (0.0, 0.0, 5.0));
        assert!(Stats::of(&[]).is_none());
        assert!((t975(1000) - 1.962).abs() < 1e-3);
    }

    #[test]
    fn numbers_for_people() {
        assert_eq!(num(3.0), "3");
        assert_eq!(num(0.888_888), "0.8889");
        assert_eq!(num(6.703), "6.703");
        assert_eq!(num(123.456), "123.5");
        assert_eq!(num(-0.0123456), "-0.01235");
        assert_eq!(num(7.105e-15), "7.105e-15");
    }
}
