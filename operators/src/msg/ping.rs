use super::NavState;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};
use std::sync::Arc;

/// The mounting and beam of a side-scan transducer pair. The source declares it once (a log
/// does not record it; a simulator knows it) and every ping carries the same `Arc`, so the
/// stages that need it (`sss.blind_zone`, `sss.map`) read it from the data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SidescanGeometry {
    /// Mounting angle β of the acoustic axis below the body y-axis, degrees, in (0, 90).
    /// Default 25 (the landmark paper's sonar).
    pub mounting_angle_deg: f64,
    /// Vertical opening α_v, degrees, in (0, 180). Default 60.
    pub vertical_opening_deg: f64,
    /// Horizontal opening α_h, degrees, in (0, 45). Default 1.
    pub horizontal_opening_deg: f64,
    /// Transducer lever arm from the navigation reference, forward, metres. Default 0.
    pub lever_arm_x_m: f64,
    /// Transducer lever arm, starboard, metres. Default 0.
    pub lever_arm_y_m: f64,
    /// Transducer lever arm, down, metres. Default 0.
    pub lever_arm_z_m: f64,
}

impl Default for SidescanGeometry {
    fn default() -> Self {
        SidescanGeometry {
            mounting_angle_deg: 25.0,
            vertical_opening_deg: 60.0,
            horizontal_opening_deg: 1.0,
            lever_arm_x_m: 0.0,
            lever_arm_y_m: 0.0,
            lever_arm_z_m: 0.0,
        }
    }
}

impl SidescanGeometry {
    /// Checks the geometry as a source's `key` table (`geometry.mounting_angle_deg`, ...).
    pub fn check(&self, key: &str) -> Result<(), sonarflow_runtime::ConfigError> {
        use sonarflow_runtime::check;
        let k = |f: &str| format!("{key}.{f}");
        check::in_open_range(&k("mounting_angle_deg"), self.mounting_angle_deg, 0.0, 90.0)?;
        check::in_open_range(
            &k("vertical_opening_deg"),
            self.vertical_opening_deg,
            0.0,
            180.0,
        )?;
        check::in_open_range(
            &k("horizontal_opening_deg"),
            self.horizontal_opening_deg,
            0.0,
            45.0,
        )?;
        for (f, v) in [
            ("lever_arm_x_m", self.lever_arm_x_m),
            ("lever_arm_y_m", self.lever_arm_y_m),
            ("lever_arm_z_m", self.lever_arm_z_m),
        ] {
            check::in_range(&k(f), v, -100.0, 100.0)?;
        }
        Ok(())
    }
}

/// How the sensor stored its samples (values are carried as `f32` whatever the source).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SampleFormat {
    U8,
    U16,
    I16,
    F32,
    /// Unsigned 24-bit (Oculus 24-bit images).
    U24,
    /// Unsigned 32-bit (Oculus 32-bit images; carried as `f32`, exact up to 2^24).
    U32,
}

impl SampleFormat {
    pub fn bytes(self) -> usize {
        match self {
            SampleFormat::U8 => 1,
            SampleFormat::U16 | SampleFormat::I16 => 2,
            SampleFormat::U24 => 3,
            SampleFormat::F32 | SampleFormat::U32 => 4,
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
    /// The transducers' mounting and beam, shared by every ping of the source.
    pub sensor: Arc<SidescanGeometry>,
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
