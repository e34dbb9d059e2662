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
    /// What became of the detector's candidates in the map these came from (`sss.landmarks`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stages: Option<StageCounts>,
}

/// The shadow detector's candidates in one map (or summed over maps), stage by stage: every
/// candidate (a component of the `t_i,h` mask, or a darker part of a split one) is either
/// split or ends in exactly one of the counts from `too_small` to `landmarks`, in the order
/// the detector tests them: `split` + those = `high_components` + `parts`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct StageCounts {
    /// Components of the `t_i,l` mask, and those of them passing the geometric filter.
    pub low_components: u64,
    pub low_kept: u64,
    /// Components of the `t_i,h` mask.
    pub high_components: u64,
    /// Candidates too large for `t_A,h` searched for darker parts, and the parts found.
    pub split: u64,
    pub parts: u64,
    /// Area below `t_A,l`.
    pub too_small: u64,
    /// Area above `t_A,h` (and not split further).
    pub too_large: u64,
    /// Bounding-box fill ratio below `t_ρbb`.
    pub too_sparse: u64,
    /// Sharing no cell with a kept `t_i,l` component.
    pub no_low_core: u64,
    /// Touching an unobserved cell (the map's edge, a gap, the blind zone).
    pub touches_unobserved: u64,
    /// Darkest tenth not below `max_shadow_intensity`.
    pub too_bright: u64,
    /// One dark run among several alike along the middle swath's ray (ripple texture).
    #[serde(default)]
    pub texture: u64,
    /// No swath's profile long enough for the class fit.
    pub no_class_vote: u64,
    /// Height below `t_h`.
    pub too_low: u64,
    pub landmarks: u64,
}

impl StageCounts {
    /// Adds another map's counts (saturating: the counts may come from a peer).
    pub fn add(&mut self, o: &StageCounts) {
        for (a, b) in self.fields_mut().into_iter().zip(o.fields()) {
            *a = a.saturating_add(b.1);
        }
    }

    /// The counts with their names, in the detector's order.
    pub fn fields(&self) -> [(&'static str, u64); 15] {
        [
            ("low_components", self.low_components),
            ("low_kept", self.low_kept),
            ("high_components", self.high_components),
            ("split", self.split),
            ("parts", self.parts),
            ("too_small", self.too_small),
            ("too_large", self.too_large),
            ("too_sparse", self.too_sparse),
            ("no_low_core", self.no_low_core),
            ("touches_unobserved", self.touches_unobserved),
            ("too_bright", self.too_bright),
            ("texture", self.texture),
            ("no_class_vote", self.no_class_vote),
            ("too_low", self.too_low),
            ("landmarks", self.landmarks),
        ]
    }

    fn fields_mut(&mut self) -> [&mut u64; 15] {
        [
            &mut self.low_components,
            &mut self.low_kept,
            &mut self.high_components,
            &mut self.split,
            &mut self.parts,
            &mut self.too_small,
            &mut self.too_large,
            &mut self.too_sparse,
            &mut self.no_low_core,
            &mut self.touches_unobserved,
            &mut self.too_bright,
            &mut self.texture,
            &mut self.no_class_vote,
            &mut self.too_low,
            &mut self.landmarks,
        ]
    }
}

impl Message for LandmarkList {
    const TYPE_NAME: &'static str = "Landmarks";
}

/// The evaluation so far (`eval.landmarks`' `scores`): the detections that arrived until
/// `time`, merged and matched to the whole ground truth as at the end of a run. Recall grows
/// as the survey covers more of the truth; at the last batch both equal the final report's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunningScore {
    pub time: Timestamp,
    /// Detection batches so far.
    pub batches: u64,
    pub true_positives: u64,
    pub false_positives: u64,
    pub false_negatives: u64,
    /// TP / (TP + FP); NaN (null in JSON) before any detection.
    pub precision: f64,
    /// TP / P; NaN without ground truth.
    pub recall: f64,
}

impl Message for RunningScore {
    const TYPE_NAME: &'static str = "RunningScore";
}
