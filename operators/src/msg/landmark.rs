use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// Elevated objects (rocks, boulders, mounds) cast a shadow behind an echo; lowered ones
/// (holes, depressions) an echo behind a shadow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LandmarkClass {
    Elevated,
    Lowered,
}

/// One landmark on the seabed: a detection, or a simulator's ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Landmark {
    pub id: u64,
    /// Local NED position, metres.
    pub north_m: f64,
    pub east_m: f64,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub class: LandmarkClass,
    /// Height above (elevated) or depth below (lowered) the surrounding seabed, metres.
    pub height_m: f64,
    /// Largest horizontal extent (diameter), metres.
    pub extent_m: f64,
    /// Area (of the shadow for detections, of the footprint for truth), m².
    pub area_m2: f64,
    /// How many swaths observed it (0 for ground truth).
    pub observing_swaths: u32,
    /// The detector's confidence where it gives one (`sss.cascade`: its last layer's margin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub score: Option<f64>,
}

/// A set of landmarks at one time (a batch of detections, or the ground truth).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LandmarkList {
    pub time: Timestamp,
    pub landmarks: Vec<Landmark>,
}

impl Message for LandmarkList {
    const TYPE_NAME: &'static str = "Landmarks";
}
