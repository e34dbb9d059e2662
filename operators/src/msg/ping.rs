use super::NavState;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// How the sensor stored its samples (values are carried as `f32` whatever the source).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SampleFormat {
    U8,
    U16,
    I16,
    F32,
}

impl SampleFormat {
    pub fn bytes(self) -> usize {
        match self {
            SampleFormat::U8 => 1,
            SampleFormat::U16 | SampleFormat::I16 => 2,
            SampleFormat::F32 => 4,
        }
    }
}

/// One side-scan ping: a port and a starboard channel of slant-range bins.
///
/// Bin `i` of either side lies at slant range `(i + 0.5) * bin_size_m` from the transducer;
/// bin 0 is nearest the vehicle on both sides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SidescanPing {
    pub time: Timestamp,
    pub ping_number: u64,
    pub port: Vec<f32>,
    pub starboard: Vec<f32>,
    /// Slant-range resolution, metres per bin.
    pub bin_size_m: f64,
    /// Slant range of the far end of the last bin, metres.
    pub range_m: f64,
    pub sample_format: SampleFormat,
    pub frequency_hz: f64,
    pub sound_speed_m_s: f64,
    /// Navigation at ping time; None when the log gives none (never silently zero).
    pub nav: Option<NavState>,
}

impl Message for SidescanPing {
    const TYPE_NAME: &'static str = "SidescanPing";
}

/// One single-beam echo ping (down-looking echo sounder, or a non-side-scan channel).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EchoPing {
    pub time: Timestamp,
    pub ping_number: u64,
    /// Which channel of the log (`"B000"`, `"sl2 ch0 primary"`, `"852 head 17"`).
    pub channel: String,
    pub samples: Vec<f32>,
    /// Range resolution, metres per bin.
    pub bin_size_m: f64,
    /// Range of the far end of the last bin, metres.
    pub range_m: f64,
    pub sample_format: SampleFormat,
    pub frequency_hz: f64,
    pub sound_speed_m_s: f64,
    /// Depth the instrument reported (bottom detection), metres.
    pub depth_m: Option<f64>,
    pub nav: Option<NavState>,
}

impl Message for EchoPing {
    const TYPE_NAME: &'static str = "EchoPing";
}
