//! `msis.snr`: Section IV-A step 1 of the FastSLAM-on-walls paper, the SNR of each bin from the
//! known noise levels of the sonar setting, `noise_base + noise_per_m · r_i` at the bin's centre
//! ([`super::chain::beam_snr`]). For a real head, measure the two numbers once per setting (they
//! do not depend on the environment); the defaults are the simulator's.

use super::chain::beam_snr;
use crate::msg::SonarBeam;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `msis.snr`.
#[derive(Clone, Debug, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Snr {
    /// Noise level at the head, in the beam's intensity units, positive. Default 4.
    #[serde(default = "super::default_noise_base")]
    pub noise_base: f64,
    /// Rise of the noise level per metre of range, zero or more. Default 0.4.
    #[serde(default = "super::default_noise_per_m")]
    pub noise_per_m: f64,
}

impl Map for Snr {
    const NAME: &'static str = "msis.snr";
    const SUMMARY: &'static str = "Signal-to-noise ratio per bin from the setting's noise levels";
    type Config = Self;
    type In = SonarBeam;
    type Out = SonarBeam;
    const INPUT: In<SonarBeam> = In::new("beams", "beams of intensity");
    const OUTPUT: Out<SonarBeam> = Out::new("beams", "the same beams, bins as SNR");

    fn new(c: Self, _: &BuildContext) -> Result<Self, ConfigError> {
        check::positive("noise_base", c.noise_base)?;
        check::non_negative("noise_per_m", c.noise_per_m)?;
        Ok(c)
    }

    fn map(&mut self, b: &SonarBeam) -> Result<Option<SonarBeam>, OpError> {
        if b.snr {
            return Err(OpError::new("msis.snr received a beam already in SNR"));
        }
        Ok(Some(beam_snr(b, self.noise_base, self.noise_per_m)))
    }
}
