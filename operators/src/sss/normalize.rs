//! `sss.normalize`: intensity normalisation by a smoothing cubic spline (*Side-scan sonar based
//! landmark detection for underwater vehicles*, Section III). Each side is `I(r_s) = L(r_s)
//! R(r_s)`; the luminance `L̂` is a smoothing spline through the side's valid bins (csaps
//! convention, x the bin index, [`super::spline`]) and the output is `I / L̂`, centred on 1.

pub use super::spline::normalize_side;
use crate::msg::SidescanPing;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `sss.normalize`.
#[derive(Clone, Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Normalize {
    /// Smoothing parameter p (csaps convention, x in bins), in (0, 1]. Table I: 6e-6.
    pub p: f64,
}

impl Default for Normalize {
    fn default() -> Self {
        Normalize { p: 6.0e-6 }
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
        Ok(c)
    }

    fn map(&mut self, ping: &SidescanPing) -> Result<Option<SidescanPing>, OpError> {
        let mut ping = ping.clone();
        normalize_side(&mut ping.port, self.p);
        normalize_side(&mut ping.starboard, self.p);
        Ok(Some(ping))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_side_of_constant_reflectance_under_a_smooth_luminance_becomes_one() {
        // Luminance falling linearly with range, reflectance 1: a spline reproduces a line
        // exactly, so every bin comes out at 1.
        let mut side: Vec<f32> = (0..200).map(|i| 2.0 - i as f32 * 0.005).collect();
        side[..20].fill(f32::NAN); // the blind zone stays NaN and is not fitted
        normalize_side(&mut side, 6e-6);
        assert!(side[..20].iter().all(|v| v.is_nan()));
        assert!(
            side[20..].iter().all(|v| (v - 1.0).abs() < 1e-4),
            "{side:?}"
        );
    }

    #[test]
    fn a_bright_echo_stands_out_of_the_fit() {
        let mut side = vec![1.0f32; 300];
        side[150] = 3.0;
        normalize_side(&mut side, 6e-6);
        assert!(side[150] > 2.0 && (side[10] - 1.0).abs() < 0.05);
    }

    #[test]
    fn p_outside_its_range_is_refused_by_key() {
        let ctx = BuildContext::new("test", ".");
        let e = Normalize::new(Normalize { p: 0.0 }, &ctx).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("p"));
        assert!(Normalize::new(Normalize::default(), &ctx).is_ok());
    }
}
