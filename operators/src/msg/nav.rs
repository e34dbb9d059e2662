use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// A navigation state: where the sensor was, how it was oriented and moving.
///
/// Fields a log does not record are `None`, never zero.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct NavState {
    pub time: Timestamp,
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Local tangent-plane position (NED), metres from the source's origin.
    pub north_m: f64,
    pub east_m: f64,
    /// Depth below the surface, metres (positive down).
    pub depth_m: Option<f64>,
    /// Height above the seabed, metres.
    pub altitude_m: Option<f64>,
    pub roll_deg: Option<f64>,
    pub pitch_deg: Option<f64>,
    /// Clockwise from true north.
    pub heading_deg: Option<f64>,
    pub speed_m_s: Option<f64>,
    /// Covariance of (north, east), m², row-major 2×2, where known.
    pub position_cov_m2: Option<[f64; 4]>,
    /// Variances of (roll, pitch, heading), deg², where known.
    pub attitude_var_deg2: Option<[f64; 3]>,
}

impl Message for NavState {
    const TYPE_NAME: &'static str = "NavState";
}

impl NavState {
    /// A state with only a position.
    pub fn at(time: Timestamp, lat_deg: f64, lon_deg: f64, north_m: f64, east_m: f64) -> Self {
        NavState {
            time,
            lat_deg,
            lon_deg,
            north_m,
            east_m,
            depth_m: None,
            altitude_m: None,
            roll_deg: None,
            pitch_deg: None,
            heading_deg: None,
            speed_m_s: None,
            position_cov_m2: None,
            attitude_var_deg2: None,
        }
    }
}
