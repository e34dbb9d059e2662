//! `sss.normalize`: intensity normalisation by a smoothing cubic spline fit of each side's
//! luminance (*Side-scan sonar based landmark detection for underwater vehicles*, Section III),
//! refitted without shadows and echoes by default ([`super::luminance`]).

pub use super::luminance::{normalize_side, RobustFit};
use crate::msg::SidescanPing;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `sss.normalize`.
#[derive(Clone, Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Normalize {
    /// Smoothing parameter p (csaps convention, x in bins), in (0, 1]. Table I: 6e-6.
    pub p: f64,
    /// The robust refit (ours): `robust.enabled = false` is the paper's single fit.
    pub robust: RobustFit,
}

impl Default for Normalize {
    fn default() -> Self {
        let robust = RobustFit::default();
        Normalize { p: 6.0e-6, robust }
    }
}

impl Map for Normalize {
    const NAME: &'static str = "sss.normalize";
    const SUMMARY: &'static str = "Divides each side by a spline fit of its luminance";
    type Config = Self;
    type In = SidescanPing;
    type Out = SidescanPing;
    const INPUT: In<SidescanPing> = In::new("pings", "side-scan pings (blind zone NaN)");
    const OUTPUT: Out<SidescanPing> = Out::new("pings", "normalised pings (reflectance around 1)");

    fn new(c: Self, _: &BuildContext) -> Result<Self, ConfigError> {
        check::in_left_open_range("p", c.p, 0.0, 1.0)?;
        c.robust.check()?;
        Ok(c)
    }

    fn map(&mut self, ping: &SidescanPing) -> Result<Option<SidescanPing>, OpError> {
        let mut ping = ping.clone();
        normalize_side(&mut ping.port, self.p, &self.robust);
        normalize_side(&mut ping.starboard, self.p, &self.robust);
        Ok(Some(ping))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_outside_their_range_are_refused_by_key() {
        let ctx = BuildContext::new("test", ".");
        let robust = |f: fn(&mut RobustFit)| {
            let mut r = RobustFit::default();
            f(&mut r);
            Normalize {
                robust: r,
                ..Normalize::default()
            }
        };
        let bad = [
            (
                "p",
                Normalize {
                    p: 0.0,
                    ..Normalize::default()
                },
            ),
            ("robust.dark_ratio", robust(|r| r.dark_ratio = 1.0)),
            ("robust.bright_ratio", robust(|r| r.bright_ratio = 0.9)),
            ("robust.window_bins", robust(|r| r.window_bins = 0)),
            ("robust.iterations", robust(|r| r.iterations = 1000)),
        ];
        for (key, c) in bad {
            let e = Normalize::new(c, &ctx).unwrap_err();
            assert_eq!(e.key.as_deref(), Some(key));
        }
        assert!(Normalize::new(Normalize::default(), &ctx).is_ok());
    }
}
