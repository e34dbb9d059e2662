//! The messages of the FLS + profiling sonar suite: profiling-sonar beams, the FLS image split
//! into its areas, 3-D point clouds, submaps with their sectional slices and line features, and
//! the simulator's ground truth.

use super::{FlsImage, NavState};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// One beam of a profiling sonar laid on its side: it looks along the track at `angle_deg`
/// below the horizontal, with a narrow opening in that vertical plane and a wide one across
/// it. Bin k spans ranges [k, k + 1) × `bin_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ProfileBeam {
    pub time: Timestamp,
    /// Depression of the beam's axis below the horizontal, degrees (positive down).
    pub angle_deg: f64,
    pub bins: Vec<f32>,
    pub bin_m: f64,
    /// Navigation of the sonar at the ping.
    pub nav: NavState,
}

impl Message for ProfileBeam {
    const TYPE_NAME: &'static str = "ProfileBeam";
}

/// The sonar's mounting and the vehicle's state for one FLS image, and the image's areas
/// (eqs. 1-5 of the fusion paper).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FlsAreas {
    pub image: FlsImage,
    pub tilt_deg: f64,
    pub spread_deg: f64,
    pub altitude_m: f64,
    pub pitch_deg: f64,
    /// r_emin and r_emax: where the beam's lower and upper boundaries meet a flat seabed, m.
    pub r_emin_m: f64,
    pub r_emax_m: f64,
    /// I_min, I_max: the rows of r_emin and r_emax, clamped to the image. Rows up to I_min are
    /// the front area (eq. 3), rows above it up to I_max the effective area (eqs. 4-5).
    pub i_min: usize,
    pub i_max: usize,
    /// The front slope eq. 21 predicts for this geometry, degrees (`fls.front_slope`).
    pub predicted_slope_deg: Option<f64>,
}

impl Message for FlsAreas {
    const TYPE_NAME: &'static str = "FlsAreas";
}

/// What made a point of a cloud.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PointSource {
    /// An FLS critical point (eqs. 12-16).
    Fls,
    /// An FLS point moved by the slope correction (eq. 35).
    FlsCorrected,
    /// A profiling-sonar point.
    Ps,
    /// A profiling-sonar point copied into an occupied slice (padding and carving).
    PsPadded,
}

/// A point of a cloud: local tank or survey frame, x north (along the track), y east, z up
/// from the seabed, metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CloudPoint {
    pub p: [f64; 3],
    pub source: PointSource,
    /// Labelled as part of an object (not the seabed) by the line features; false before.
    pub object: bool,
}

/// Points in the local frame, as produced by one stage for one ping, scan or submap.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Cloud {
    pub time: Timestamp,
    pub points: Vec<CloudPoint>,
    /// The front slope eq. 21 predicts for the FLS that made these points, degrees, where a
    /// stage has attached it (`fls.front_slope`).
    pub predicted_slope_deg: Option<f64>,
    /// The vehicle's position along the track (north) when the points were made, metres.
    pub vehicle_x_m: f64,
}

impl Message for Cloud {
    const TYPE_NAME: &'static str = "Cloud";
}

/// A submap (Section 3.2): the FLS and PS points whose x lies in [x0, x1), with the
/// sectional slices the FLS points are cut into.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Submap {
    pub time: Timestamp,
    pub index: i64,
    pub x0_m: f64,
    pub x1_m: f64,
    /// The part of [x0, x1) this submap answers for when submaps overlap: objects whose
    /// critical point lies here, seabed points that lie here.
    pub own_x0_m: f64,
    pub own_x1_m: f64,
    pub fls: Vec<[f64; 3]>,
    pub ps: Vec<[f64; 3]>,
    /// Slices across the track (y from, y to), metres.
    pub slices: Vec<[f64; 2]>,
    pub predicted_slope_deg: Option<f64>,
}

impl Message for Submap {
    const TYPE_NAME: &'static str = "Submap";
}

impl Submap {
    /// Whether x lies in the band this submap answers for.
    pub fn owns(&self, x: f64) -> bool {
        x >= self.own_x0_m && x < self.own_x1_m
    }
}

/// A line feature of a sectional profile (eq. 29) with its inliers and label.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LineFeature {
    /// (s_x, s_z): the inliers' weighted centre, metres.
    pub s: [f64; 2],
    /// α': the slope from the x axis, degrees in (−90, 90]; positive rises towards +x.
    pub alpha_deg: f64,
    /// The inliers, as indices into the slice's (or the PS map's) points.
    pub inliers: Vec<usize>,
    /// The seabed criterion of Section 3.3 held.
    pub seabed: bool,
    /// Eq. 32's critical point of the inliers (the upper of the two ends), (x, z).
    pub critical: [f64; 2],
}

/// The points of one sectional slice (or of the PS map) and their line features.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SliceLines {
    /// y from, y to, metres (the PS map: the PS plane's y ± half a slice).
    pub y: [f64; 2],
    /// The indices of the submap's points in this slice.
    pub points: Vec<usize>,
    pub lines: Vec<LineFeature>,
}

/// A submap with the line features of its FLS slices and of its PS map (`ps.lines`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SubmapLines {
    pub submap: Submap,
    pub fls: Vec<SliceLines>,
    pub ps: SliceLines,
}

impl Message for SubmapLines {
    const TYPE_NAME: &'static str = "SubmapLines";
}

/// An object's exact shape, resting on the seabed (z = 0). x along the track, y across it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Shape {
    /// An axis-aligned box: centre (x, y), size (along x, across y, height z).
    Block { centre: [f64; 2], size_m: [f64; 3] },
    /// An upright cylinder.
    Cylinder {
        centre: [f64; 2],
        radius_m: f64,
        height_m: f64,
    },
    /// A sphere resting on the seabed.
    Sphere { centre: [f64; 2], radius_m: f64 },
    /// A trapezoid panel leaning back at `tilt_deg` from the seabed towards +x on a vertical
    /// back: its lower edge (`bottom_width_m` wide) at `front_x`, its upper edge
    /// (`top_width_m`) `length_m` up the slope.
    Ramp {
        front_x: f64,
        centre_y: f64,
        bottom_width_m: f64,
        top_width_m: f64,
        length_m: f64,
        tilt_deg: f64,
    },
}

/// One object of the simulated scene with the sizes the errors are measured against.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObjectTruth {
    pub name: String,
    pub shape: Shape,
    pub height_m: f64,
    /// Across the track.
    pub width_m: f64,
    /// The flat top's depth behind the front slope (d of eq. 37).
    pub depth_m: f64,
    /// The front face's slope from the seabed, degrees (90: upright).
    pub slope_deg: f64,
}

/// The simulator's scene (sent once, before the first ping).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SceneTruth {
    pub time: Timestamp,
    pub objects: Vec<ObjectTruth>,
    /// Which of the paper's experiments (1-3) the sonars are set up as.
    pub experiment: u32,
    pub fls_tilt_deg: f64,
    pub fls_spread_deg: f64,
    pub altitude_m: f64,
}

impl Message for SceneTruth {
    const TYPE_NAME: &'static str = "SceneTruth";
}
