//! Forward-looking imaging sonar frames.

use super::NavState;
use super::SampleFormat;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// One forward-looking sonar image in polar form: `bearings_deg.len()` beams side by side,
/// `n_ranges` range rows. Sample `(r, b)` (row r, beam b) is `intensity[r * n_beams + b]` and
/// lies at range `start_range_m + (r + 0.5) × range_resolution_m` along beam b; row 0 is
/// nearest the sonar.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FlsImage {
    pub time: Timestamp,
    pub ping_number: u64,
    /// The device's own ping counter, where it sends one (gaps in it are pings lost).
    pub device_ping_id: Option<u64>,
    /// Which sensor (`"oculus 7892"`, `"sim fls"`).
    pub source: String,
    /// Each beam's bearing from the sonar's axis, degrees, as the device gives them (the
    /// Oculus: negative to port, positive to starboard), ascending.
    pub bearings_deg: Vec<f64>,
    pub range_resolution_m: f64,
    /// Range of the near edge of row 0, metres (the window start: 0 for the Oculus, 0.42 in
    /// the DIDSON experiments of the fusion paper).
    pub start_range_m: f64,
    pub n_ranges: usize,
    pub intensity: Vec<f32>,
    /// One receiver gain per row, where the device sends them (the Oculus's gain words).
    pub row_gains: Option<Vec<f32>>,
    pub sample_format: SampleFormat,
    pub frequency_hz: f64,
    pub sound_speed_m_s: f64,
    /// The device's gain demand, percent, where known.
    pub gain_percent: Option<f64>,
    /// The device's own time stamp of the ping, as it sends it (the Oculus: a counter of no
    /// published unit in version 1 messages, seconds from power-up in version 2).
    pub device_time: Option<f64>,
    /// Vertical opening of the beams, degrees, where known.
    pub vertical_aperture_deg: Option<f64>,
    /// Tilt of the sonar's axis below the horizontal, degrees, where known.
    pub tilt_deg: Option<f64>,
    /// Navigation at ping time; None when the source has none.
    pub nav: Option<NavState>,
}

impl Message for FlsImage {
    const TYPE_NAME: &'static str = "FlsImage";
}

impl FlsImage {
    pub fn n_beams(&self) -> usize {
        self.bearings_deg.len()
    }

    /// The range of the far edge of the last row, metres.
    pub fn range_m(&self) -> f64 {
        self.start_range_m + self.n_ranges as f64 * self.range_resolution_m
    }

    /// Whether the samples fill rows × beams and the range resolution is a positive number:
    /// what indexing the image needs (a peer's or a damaged recording's may not).
    pub fn is_consistent(&self) -> bool {
        let res = self.range_resolution_m;
        self.intensity.len() == self.n_ranges.saturating_mul(self.n_beams())
            && res.is_finite()
            && res > 0.0
    }

    /// Sample of row `r`, beam `b`.
    pub fn at(&self, r: usize, b: usize) -> f32 {
        self.intensity[r * self.n_beams() + b]
    }
}
