use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use sonarflow_runtime::{Message, Timestamp};

/// Where a swath was taken, as a map remembers it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SwathPose {
    pub time: Timestamp,
    pub ping_number: u64,
    pub north_m: f64,
    pub east_m: f64,
    pub heading_deg: f64,
    pub altitude_m: f64,
    /// Geographic position of the swath (to place what the map shows on the globe).
    pub lat_deg: f64,
    pub lon_deg: f64,
}

/// A probabilistic 2D intensity map of the seabed from a batch of swaths.
///
/// Cell `(row, col)` covers north `[origin_north_m − (row+1)·res, origin_north_m − row·res]` and
/// east `[origin_east_m + col·res, origin_east_m + (col+1)·res]` (row 0 is the northern edge).
/// Cells are row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SonarMap {
    pub time: Timestamp,
    /// Index of the batch this map was made from.
    pub batch: u64,
    pub origin_north_m: f64,
    pub origin_east_m: f64,
    pub resolution_m: f64,
    pub rows: usize,
    pub cols: usize,
    /// M(q) (eq. 8), normalised reflectance; NaN where unobserved.
    pub intensity: Vec<f32>,
    /// P(q) (eq. 7): the summed observation probability; 0 where unobserved (also 0 for cells
    /// filled by the kNN gap fill).
    pub weight: Vec<f32>,
    /// The swaths that observed each cell: for cell `k`, indices into `swaths` are
    /// `observers[observer_offsets[k]..observer_offsets[k + 1]]` (compressed rows).
    pub observer_offsets: Vec<u32>,
    pub observers: Vec<u32>,
    pub swaths: Vec<SwathPose>,
}

impl Message for SonarMap {
    const TYPE_NAME: &'static str = "SonarMap";
}

impl SonarMap {
    pub fn index(&self, row: usize, col: usize) -> usize {
        row * self.cols + col
    }

    /// Centre of cell (row, col) as (north, east).
    pub fn cell_centre(&self, row: usize, col: usize) -> (f64, f64) {
        (
            self.origin_north_m - (row as f64 + 0.5) * self.resolution_m,
            self.origin_east_m + (col as f64 + 0.5) * self.resolution_m,
        )
    }

    pub fn observers_of(&self, cell: usize) -> &[u32] {
        let (a, b) = (
            self.observer_offsets[cell] as usize,
            self.observer_offsets[cell + 1] as usize,
        );
        &self.observers[a..b]
    }
}
