//! `msis.snr`: Section IV-A step 1 of *Sonar-based FastSLAM in an Underwater Environment Using
//! Walls as Features*, the signal-to-noise ratio of each bin from the known noise levels of the
//! sonar setting (see [`super::chain::snr`]).
//!
//! The noise level of bin i is `noise_base + noise_per_m · r_i`, r_i the range of the bin's
//! centre; the defaults are the simulator's setting (`sim::msis::MsisSonar`). For a real head,
//! measure the two numbers once per setting (they do not depend on the environment).

use super::chain::snr;
use crate::msg::SonarBeam;
use crate::sim::msis::MsisSonar;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `msis.snr`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Noise level at the head, in the beam's intensity units. Default 4 (the simulator's).
    #[serde(default = "base")]
    pub noise_base: f64,
    /// Rise of the noise level per metre of range. Default 0.4 (the simulator's).
    #[serde(default = "per_m")]
    pub noise_per_m: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            noise_base: base(),
            noise_per_m: per_m(),
        }
    }
}

fn base() -> f64 {
    MsisSonar::default().noise_base
}
fn per_m() -> f64 {
    MsisSonar::default().noise_per_m
}

pub struct Snr(pub Config);

impl Snr {
    /// The beam in SNR.
    pub fn apply(&self, b: &SonarBeam) -> SonarBeam {
        let noise: Vec<f32> = (0..b.bins.len())
            .map(|i| {
                (self.0.noise_base + self.0.noise_per_m * (i as f64 + 0.5) * b.bin_size_m) as f32
            })
            .collect();
        let v = snr(&b.bins, &noise);
        SonarBeam {
            bins: v.iter().map(|&x| x as f32).collect(),
            snr: true,
            ..b.clone()
        }
    }
}

impl Map for Snr {
    const NAME: &'static str = "msis.snr";
    const SUMMARY: &'static str =
        "Signal-to-noise ratio per bin from the setting's known noise levels";
    type Config = Config;
    type In = SonarBeam;
    type Out = SonarBeam;
    const INPUT: In<SonarBeam> = In::new("beams", "beams of intensity");
    const OUTPUT: Out<SonarBeam> = Out::new("beams", "the same beams, bins as SNR");

    fn new(c: Config, _: &BuildContext) -> Result<Self, ConfigError> {
        check::positive("noise_base", c.noise_base)?;
        check::non_negative("noise_per_m", c.noise_per_m)?;
        Ok(Snr(c))
    }

    fn map(&mut self, b: &SonarBeam) -> Result<Option<SonarBeam>, OpError> {
        if b.snr {
            return Err(OpError::new("msis.snr received a beam already in SNR"));
        }
        Ok(Some(self.apply(b)))
    }
}
