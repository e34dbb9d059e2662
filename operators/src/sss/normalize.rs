//! `sss.normalize`: intensity normalisation by a smoothing cubic spline (000_d5d68a332894a7fd.txt,
//! Section III).
//!
//! Each side of a ping is modelled as luminance × reflectance, `I(r_s) = L(r_s) R(r_s)`; the
//! luminance is estimated by a smoothing spline fitted to the valid (non-NaN) bins of that side
//! and the output is `I / L̂`, so values centre on 1 (the landmark thresholds 0.96 and 0.98
//! assume it). The spline is in the csaps convention with `x` the bin index and `p` from the
//! paper's Table I (6·10⁻⁶, which smooths over about 20 bins); see [`super::spline`].

use super::spline::smooth;
use crate::msg::SidescanPing;
use async_trait::async_trait;
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{
    BuildContext, Kind, NodeImpl, OpError, Operator, Outputs, Packet, PortSpec, Process,
};

/// Parameters of `sss.normalize`.
#[derive(Clone, Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Smoothing parameter p (csaps convention, x in bin index). Table I: 6e-6.
    pub p: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config { p: 6.0e-6 }
    }
}

/// Normalises one side in place: valid bins divided by the fitted luminance; bins whose fit is
/// not positive become NaN.
pub fn normalize_side(samples: &mut [f32], p: f64) {
    let (x, y): (Vec<f64>, Vec<f64>) = samples
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .map(|(i, v)| (i as f64, *v as f64))
        .unzip();
    if x.len() < 3 {
        return;
    }
    let fit = smooth(&x, &y, p);
    for (&xi, f) in x.iter().zip(fit) {
        let v = &mut samples[xi as usize];
        *v = if f > 1e-9 {
            (*v as f64 / f) as f32
        } else {
            f32::NAN
        };
    }
}

pub struct Normalize {
    p: f64,
}

impl Operator for Normalize {
    const NAME: &'static str = "sss.normalize";
    const SUMMARY: &'static str =
        "Divides each side by a smoothing-spline luminance estimate (values centre on 1)";
    const KIND: Kind = Kind::Transform;
    type Config = Config;

    fn inputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SidescanPing>(
            "pings",
            "side-scan pings (blind zone NaN)",
        )]
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::of::<SidescanPing>(
            "pings",
            "normalised pings (reflectance around 1)",
        )]
    }
    fn build(c: Config, _: &BuildContext) -> Result<NodeImpl, String> {
        if !(c.p > 0.0 && c.p <= 1.0) {
            return Err(format!("`p` must lie in (0, 1], got {}", c.p));
        }
        Ok(NodeImpl::Process(Box::new(Normalize { p: c.p })))
    }
}

#[async_trait]
impl Process for Normalize {
    async fn on_message(&mut self, _: usize, p: Packet, out: &mut Outputs) -> Result<(), OpError> {
        let mut ping = (*p.get::<SidescanPing>()?).clone();
        normalize_side(&mut ping.port, self.p);
        normalize_side(&mut ping.starboard, self.p);
        out.send_msg(0, p.time, ping).await;
        Ok(())
    }
}
