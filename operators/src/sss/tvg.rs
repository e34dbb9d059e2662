//! `sss.tvg`: time-varying gain. Each bin's echo amplitude is multiplied by the loss of its
//! slant range r: `G(r) = k·log10(r / 1 m) + 2·α·r` dB (spreading and two-way absorption), as
//! 10^(G/20). Use it on logs recorded without the sonar's own TVG.

use crate::msg::SidescanPing;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `sss.tvg`.
#[derive(Clone, Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Tvg {
    /// Spreading term k, dB per decade of range, in [0, 60]. Default 30 (the seabed as an
    /// area target: 40 log r two-way spreading less 10 log r of growing footprint).
    pub spreading_db: f64,
    /// Absorption α, dB per metre one way, in [0, 1]. Default 0; about 0.1 at 450 kHz.
    pub absorption_db_per_m: f64,
}

impl Default for Tvg {
    fn default() -> Self {
        Tvg {
            spreading_db: 30.0,
            absorption_db_per_m: 0.0,
        }
    }
}

impl Map for Tvg {
    const NAME: &'static str = "sss.tvg";
    const SUMMARY: &'static str = "Time-varying gain: k·log10(r) + 2αr dB on every bin";
    type Config = Self;
    type In = SidescanPing;
    type Out = SidescanPing;
    const INPUT: In<SidescanPing> = In::new("pings", "side-scan pings");
    const OUTPUT: Out<SidescanPing> = Out::new("pings", "the same pings, range loss undone");

    fn new(c: Self, _: &BuildContext) -> Result<Self, ConfigError> {
        check::in_range("spreading_db", c.spreading_db, 0.0, 60.0)?;
        check::in_range("absorption_db_per_m", c.absorption_db_per_m, 0.0, 1.0)?;
        Ok(c)
    }

    fn map(&mut self, ping: &SidescanPing) -> Result<Option<SidescanPing>, OpError> {
        let mut ping = ping.clone();
        for side in [&mut ping.port, &mut ping.starboard] {
            for (i, v) in side.iter_mut().enumerate() {
                *v *= self.gain((i as f64 + 0.5) * ping.bin_size_m) as f32;
            }
        }
        Ok(Some(ping))
    }
}

impl Tvg {
    /// The amplitude factor at slant range `r_m` (ranges under 1 m get no spreading gain).
    pub fn gain(&self, r_m: f64) -> f64 {
        let db = self.spreading_db * r_m.max(1.0).log10() + 2.0 * self.absorption_db_per_m * r_m;
        10f64.powf(db / 20.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_log_r_doubles_the_gain_every_decade_by_thirty_db() {
        let tvg = Tvg::default();
        assert!((tvg.gain(1.0) - 1.0).abs() < 1e-12);
        // 30 dB of amplitude is a factor 10^1.5 = 31.62.
        assert!((tvg.gain(10.0) - 31.622_776_6).abs() < 1e-6);
        let a = Tvg {
            spreading_db: 0.0,
            absorption_db_per_m: 0.5,
        };
        // 2 · 0.5 dB/m · 20 m = 20 dB: a factor 10.
        assert!((a.gain(20.0) - 10.0).abs() < 1e-9);
    }

    #[test]
    fn out_of_range_parameters_are_refused_by_name() {
        let ctx = BuildContext::new("tvg", ".");
        let bad = Tvg {
            spreading_db: -1.0,
            ..Tvg::default()
        };
        assert_eq!(
            Tvg::new(bad, &ctx).unwrap_err().key.as_deref(),
            Some("spreading_db")
        );
    }
}
