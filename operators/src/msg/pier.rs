//! Messages of the pillar-mapping suite (*Underwater feature extraction and pillar mapping*):
//! navigation sensor readings, segmented beams, the 360° scan buffer with its candidates, and
//! the pillar map's truth.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// A DVL reading: body velocity (forward u, starboard v, down w), m/s, and the depth sensor's
/// depth, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DvlReading {
    pub time: Timestamp,
    pub velocity_m_s: [f64; 3],
    pub depth_m: f64,
}

impl Message for DvlReading {
    const TYPE_NAME: &'static str = "DvlReading";
}

/// A compass (attitude sensor) reading, degrees; heading clockwise from north.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CompassReading {
    pub time: Timestamp,
    pub heading_deg: f64,
    pub roll_deg: Option<f64>,
    pub pitch_deg: Option<f64>,
}

impl Message for CompassReading {
    const TYPE_NAME: &'static str = "CompassReading";
}

/// A USBL position fix in the local frame, metres, with its 1σ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct UsblFix {
    pub time: Timestamp,
    pub north_m: f64,
    pub east_m: f64,
    pub sigma_m: f64,
}

impl Message for UsblFix {
    const TYPE_NAME: &'static str = "UsblFix";
}

/// Class labels of the three-class classifier (the paper's nothing / wall / pillar).
pub const NOTHING: i32 = 0;
pub const WALL: i32 = 1;
pub const PILLAR: i32 = 2;

/// One hit of a segmented beam (Section III-A): the Gaussian fitted to a local maximum.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BeamHit {
    pub range_m: f64,
    /// The maximum's intensity (the beam's units).
    pub intensity: f64,
    /// The fitted Gaussian's σ, metres.
    pub sigma_m: f64,
    /// Simulator truth: [`NOTHING`], [`WALL`] or [`PILLAR`] by what the beam really hit at
    /// this range; None from real sonars.
    pub truth: Option<i32>,
    /// Simulator truth: the pillar's index in the scene, when it is one.
    pub truth_pillar: Option<u32>,
}

/// The hits of one beam.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BeamHits {
    pub time: Timestamp,
    /// Clockwise from the vehicle's heading, radians.
    pub bearing_rad: f64,
    pub hits: Vec<BeamHit>,
}

impl Message for BeamHits {
    const TYPE_NAME: &'static str = "BeamHits";
}

/// A hit placed in the odometry frame when it was seen (Section III-B).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ScanPoint {
    pub north_m: f64,
    pub east_m: f64,
    pub intensity: f64,
    /// Distance from the ROV when it was seen (eq. 42's D), metres.
    pub range_m: f64,
    pub time: Timestamp,
    /// Where the ROV was then (north, east, heading rad) in the odometry frame.
    pub from: [f64; 3],
    pub truth: Option<i32>,
    pub truth_pillar: Option<u32>,
}

/// A feature candidate of a scan: its hits in scan order, and what the later stages make of
/// it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Candidate {
    /// Found by RANSAC as a line (true) or by Euclidean clustering (false).
    pub line: bool,
    pub points: Vec<ScanPoint>,
    /// The 40-D vector of eq. 42 (`msis.pillar_features`).
    pub features: Option<Vec<f64>>,
    /// The classifier's label (`classify.svm`).
    pub class: Option<i32>,
    /// Simulator truth: the label most of its hits carry.
    pub truth: Option<i32>,
}

/// A 360° scan buffer and, once the feature stages have run, its candidates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Scan {
    /// Time of the scan's last beam.
    pub time: Timestamp,
    /// The ROV's pose (north, east, heading rad) in the odometry frame at `time`.
    pub pose: [f64; 3],
    /// The position filter's variance at `time` (mean of north and east), m², where it gave one.
    pub position_var_m2: Option<f64>,
    /// Hits no candidate has taken.
    pub points: Vec<ScanPoint>,
    pub candidates: Vec<Candidate>,
}

impl Message for Scan {
    const TYPE_NAME: &'static str = "Scan";
}

/// A pillar of the truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PillarTruth {
    pub north_m: f64,
    pub east_m: f64,
    pub radius_m: f64,
    /// (pair along the pier, row) in the pier's grid; None off the grid (the USBL pole).
    pub grid: Option<[u32; 2]>,
}

/// What a pier scene really holds, sent once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PierTruth {
    pub time: Timestamp,
    pub pillars: Vec<PillarTruth>,
    /// Wall polylines (north, east).
    pub walls: Vec<Vec<[f64; 2]>>,
}

impl Message for PierTruth {
    const TYPE_NAME: &'static str = "PierTruth";
}

/// One pillar of the map (Section IV): centre, confidence intensity, whether it is fixed, and
/// the measurements it has taken (map frame) for the evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MappedPillar {
    pub north_m: f64,
    pub east_m: f64,
    pub intensity: f64,
    pub fixed: bool,
    pub hits: Vec<[f64; 2]>,
}

/// The pillar map at `time`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PillarMap {
    pub time: Timestamp,
    pub pillars: Vec<MappedPillar>,
    /// Scans aligned by ICP, and scans whose alignment failed or had too few pillars.
    pub aligned: u64,
    pub unaligned: u64,
}

impl Message for PillarMap {
    const TYPE_NAME: &'static str = "PillarMap";
}

/// The sonar's measurement for the position filter (eqs. 25-27): the pose ICP puts the ROV
/// at, in the map frame, at `time`, and the pose the filter had given (odometry frame).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PoseCorrection {
    pub time: Timestamp,
    pub corrected: [f64; 3],
    pub odometry: [f64; 3],
}

impl Message for PoseCorrection {
    const TYPE_NAME: &'static str = "PoseCorrection";
}
