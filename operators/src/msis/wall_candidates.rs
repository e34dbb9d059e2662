//! `msis.wall_candidates`: Section IV-A step 2 of *Sonar-based FastSLAM in an Underwater
//! Environment Using Walls as Features* (Fig. 3): the SNR smoothed with a Gaussian kernel is swept
//! from far to near, and the first bin reaching the threshold is the beam's wall candidate (see
//! [`super::chain::wall_candidate`]); step 3, the features F1-F9 of eq. (5)-(14), is computed here
//! too, since it needs the beam's SNR and the previous beam's candidate (F5).
//!
//! The paper gives neither the smoothing nor the threshold; the defaults (σ = 2 bins, SNR 4)
//! are ours. A beam without a candidate sends nothing (counted as discarded).

use super::chain::{wall_candidate, wall_features, Windows};
use crate::msg::{SonarBeam, WallCandidate};
use schemars::JsonSchema;
use serde::Deserialize;
use sonarflow_runtime::{check, BuildContext, ConfigError, In, Map, OpError, Out};

/// Parameters of `msis.wall_candidates`.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// SNR a candidate must reach. Default 4.
    #[serde(default = "threshold")]
    pub threshold: f64,
    /// Smoothing σ, bins. Default 2.
    #[serde(default = "sigma")]
    pub sigma_bins: f64,
    /// Window of the peak search, eq. (5), bins (the paper's k). Default 20.
    #[serde(default = "k")]
    pub k: usize,
    /// Window around the peak, eq. (11)-(12), bins (k_p). Default 5.
    #[serde(default = "k_p")]
    pub k_p: usize,
    /// Window around the candidate, eq. (13)-(14), bins (k_m). Default 3.
    #[serde(default = "k_m")]
    pub k_m: usize,
    /// With simulator truth: a candidate within this range of the true wall is a wall,
    /// metres. Default 1.
    #[serde(default = "tolerance")]
    pub truth_tolerance_m: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            threshold: threshold(),
            sigma_bins: sigma(),
            k: k(),
            k_p: k_p(),
            k_m: k_m(),
            truth_tolerance_m: tolerance(),
        }
    }
}

fn threshold() -> f64 {
    4.0
}
fn sigma() -> f64 {
    2.0
}
fn k() -> usize {
    Windows::default().k
}
fn k_p() -> usize {
    Windows::default().k_p
}
fn k_m() -> usize {
    Windows::default().k_m
}
fn tolerance() -> f64 {
    1.0
}

pub struct WallCandidates {
    c: Config,
    previous: Option<usize>,
}

impl WallCandidates {
    pub fn with_config(c: Config) -> Self {
        WallCandidates { c, previous: None }
    }

    /// The candidate of a beam in SNR, with its features and, from a simulator, its label.
    pub fn candidate(&mut self, b: &SonarBeam) -> Option<WallCandidate> {
        let snr: Vec<f64> = b.bins.iter().map(|&v| v as f64).collect();
        let Some(bin) = wall_candidate(&snr, self.c.sigma_bins, self.c.threshold) else {
            self.previous = None;
            return None;
        };
        let w = Windows {
            k: self.c.k,
            k_p: self.c.k_p,
            k_m: self.c.k_m,
        };
        let features = wall_features(&snr, bin, self.previous, &w);
        self.previous = Some(bin);
        let range_m = (bin as f64 + 0.5) * b.bin_size_m;
        Some(WallCandidate {
            time: b.time,
            bearing_rad: b.bearing_rad,
            bin: bin as u32,
            range_m,
            features: Some(features),
            truth_is_wall: b.truth.as_ref().map(|t| {
                t.wall_range_m
                    .is_some_and(|r| (r - range_m).abs() <= self.c.truth_tolerance_m)
            }),
        })
    }
}

impl Map for WallCandidates {
    const NAME: &'static str = "msis.wall_candidates";
    const SUMMARY: &'static str =
        "Wall candidate per beam (first SNR crossing from far to near) with features F1-F9";
    type Config = Config;
    type In = SonarBeam;
    type Out = WallCandidate;
    const INPUT: In<SonarBeam> = In::new("beams", "beams in SNR (from msis.snr)");
    const OUTPUT: Out<WallCandidate> =
        Out::new("candidates", "one per beam that has one, with its features");

    fn new(c: Config, _: &BuildContext) -> Result<Self, ConfigError> {
        check::at_least("k", c.k, 1)?;
        check::non_negative("sigma_bins", c.sigma_bins)?;
        Ok(WallCandidates::with_config(c))
    }

    /// A beam without a candidate sends nothing (counted as discarded).
    fn map(&mut self, b: &SonarBeam) -> Result<Option<WallCandidate>, OpError> {
        if !b.snr {
            return Err(OpError::new(
                "msis.wall_candidates needs beams in SNR: put msis.snr before it",
            ));
        }
        Ok(self.candidate(b))
    }
}
