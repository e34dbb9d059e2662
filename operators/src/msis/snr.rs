//! `msis.snr`: Section IV-A step 1 of 002_3bd69f195c20e491.txt, the signal-to-noise ratio of
//! each bin from the known noise levels of the sonar setting (see [`super::chain::snr`]).
//!
//! The noise level of bin i is `noise_base + noise_per_m · r_i`, r_i the range of the bin's
//! centre; the defaults are the simulator's setting (`sim::msis::MsisSonar`). For a real head,
//! measure the two numbers once per setting (they do not depend on the environment).

use super::chain::snr;
use crate::msg::SonarBeam;
use crate::sim::msis::MsisSonar;
use crate::sources::common::positive;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, NodeImpl, OpError, Operator, Outputs, Packet, PortSpec, Process,
};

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

pub struct Snr(Config);

impl Snr {
    pub fn new(c: Config) -> Self {
        Snr(c)
    }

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

impl Operator for Snr {
    const NAME: &'static str = "msis.snr";
    const SUMMARY: &'static str =
        "Signal-to-noise ratio per bin from the setting's known noise levels";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SonarBeam>("beams", "beams of intensity")]
    }

    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SonarBeam>(
            "beams",
            "the same beams, bins as SNR",
        )]
    }

    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        if !positive(c.noise_base) || c.noise_per_m < 0.0 || !c.noise_per_m.is_finite() {
            return Err("noise levels must be positive".into());
        }
        Ok(NodeImpl::Process(Box::new(Snr(c))))
    }
}

#[async_trait]
impl Process for Snr {
    async fn on_message(&mut self, _: usize, p: Packet, out: &mut Outputs) -> Result<(), OpError> {
        let b = p.as_ref::<SonarBeam>()?;
        if b.snr {
            return Err(OpError::new("msis.snr received a beam already in SNR"));
        }
        out.send_msg(0, p.time, self.apply(b)).await;
        Ok(())
    }
}
