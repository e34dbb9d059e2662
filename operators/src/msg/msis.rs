//! Messages of the scanning-sonar (MSIS) wall pipeline.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// One beam of a mechanically scanned sonar: bin 0 nearest the head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SonarBeam {
    pub time: Timestamp,
    /// Bearing of the beam clockwise from the vehicle's heading, radians in (−π, π].
    pub bearing_rad: f64,
    /// Echo intensity per bin (after `msis.snr`: the signal-to-noise ratio).
    pub bins: Vec<f32>,
    pub bin_size_m: f64,
    /// True when `bins` hold SNR rather than intensity.
    pub snr: bool,
    /// Ground truth of a simulator; None from real sonars.
    pub truth: Option<BeamTruth>,
}

/// What a simulated beam really saw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BeamTruth {
    /// Range of the wall or pillar the main lobe hits; None when none is within range.
    pub wall_range_m: Option<f64>,
    /// Every target within the main lobe's width (a simulator with a finite lobe): range,
    /// class label (1 wall, 2 pillar) and the pillar's index. Empty for a thin beam.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub targets: Vec<TargetTruth>,
}

/// A target a beam's lobe hit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TargetTruth {
    pub range_m: f64,
    pub label: i32,
    pub pillar: Option<u32>,
}

impl Message for SonarBeam {
    const TYPE_NAME: &'static str = "SonarBeam";
}

/// A wall candidate of one beam (Section IV-A step 2) with its SVM features (step 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WallCandidate {
    pub time: Timestamp,
    pub bearing_rad: f64,
    /// Bin of the candidate and its range, metres.
    pub bin: u32,
    pub range_m: f64,
    /// F1-F9 of eq. (5)-(14), once `msis.wall_features` has run.
    pub features: Option<[f64; 9]>,
    /// Ground truth of a simulator: whether the candidate lies on a wall (within
    /// `msis.wall_candidates`' `truth_tolerance_m`); None from real sonars.
    pub truth_is_wall: Option<bool>,
}

impl Message for WallCandidate {
    const TYPE_NAME: &'static str = "WallCandidate";
}

/// A group of adjacent wall points, the observation FastSLAM takes (Section IV-A step 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WallObservation {
    /// Time of the group's last point.
    pub time: Timestamp,
    /// (range m, bearing rad clockwise from the heading, seconds before `time` the point was
    /// seen) of each point, in scan order.
    pub points: Vec<[f64; 3]>,
}

impl Message for WallObservation {
    const TYPE_NAME: &'static str = "WallObservation";
}

/// One landmark of a FastSLAM map: its EKF mean and covariance and how often it was seen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MapPoint {
    pub north_m: f64,
    pub east_m: f64,
    /// Covariance (north², north·east, east²), m².
    pub cov_m2: [f64; 3],
    pub hits: u32,
}

/// A landmark map: the heaviest particle's at `time`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PointMap {
    pub time: Timestamp,
    pub landmarks: Vec<MapPoint>,
}

impl Message for PointMap {
    const TYPE_NAME: &'static str = "PointMap";
}

/// The particles of a filter: (north m, east m, heading deg) and normalised weight of each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ParticleCloud {
    pub time: Timestamp,
    pub poses: Vec<[f64; 3]>,
    pub weights: Vec<f64>,
}

impl Message for ParticleCloud {
    const TYPE_NAME: &'static str = "ParticleCloud";
}
