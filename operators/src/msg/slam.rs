//! What the submap SLAM (`slam.ssj`) tells about itself: its submaps and the associations
//! it made, for inspection.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// A pairing made: which observation (detection id, or the landmark id of the newer submap
/// in a loop) with which landmark.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Pairing {
    pub observation: u64,
    pub landmark: u64,
}

/// What one association did, for inspection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AssociationRecord {
    /// "local" (detections in the current submap) or "loop" (submap against submap).
    pub kind: String,
    /// The submap observed into, and for a loop the newer one.
    pub submap: usize,
    pub other_submap: Option<usize>,
    pub observations: usize,
    pub pairs: Vec<Pairing>,
    pub joint_nis: f64,
    /// Interpretation-tree nodes visited.
    pub nodes: u64,
    /// For a loop: accepted (enough pairings), and fused.
    pub accepted: bool,
    pub fused: bool,
}

/// A submap's extent, for the boundary output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SubmapInfo {
    pub index: usize,
    pub start_time_ns: i64,
    pub end_time_ns: i64,
    /// The world pose of its origin: north m, east m, heading deg.
    pub origin: [f64; 3],
    pub landmarks: usize,
}

/// The submaps so far, the current one last.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SubmapList {
    pub time: Timestamp,
    pub submaps: Vec<SubmapInfo>,
}

impl Message for SubmapList {
    const TYPE_NAME: &'static str = "SubmapList";
}

/// The associations made by one batch of detections (and the loops it closed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AssociationLog {
    pub time: Timestamp,
    pub records: Vec<AssociationRecord>,
}

impl Message for AssociationLog {
    const TYPE_NAME: &'static str = "AssociationLog";
}
