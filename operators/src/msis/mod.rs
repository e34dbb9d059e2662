//! Mechanically scanned imaging sonar (MSIS): the wall filter chain of
//! *Sonar-based FastSLAM in an Underwater Environment Using Walls as Features*, and the
//! feature extraction of *Underwater feature extraction and pillar mapping* (segmentation,
//! scan buffer, RANSAC walls, Euclidean clusters, the 40-D feature).

pub mod chain;
pub mod clusters;
pub mod features_csv;
pub mod pillar_features;
pub mod ransac;
pub mod scan_buffer;
pub mod segment;
pub mod snr;
pub mod wall_candidates;
pub mod walls;

use sonarflow_runtime::{MapNode, Registry};

/// The noise level at the head of the simulated setting, in intensity units (`msis.snr`'s
/// default).
pub const NOISE_BASE: f64 = 4.0;
/// The rise of the simulated setting's noise level per metre of range.
pub const NOISE_PER_M: f64 = 0.4;

fn default_noise_base() -> f64 {
    NOISE_BASE
}
fn default_noise_per_m() -> f64 {
    NOISE_PER_M
}

pub fn register(reg: &mut Registry) {
    reg.register::<MapNode<snr::Snr>>()
        .register::<MapNode<wall_candidates::WallCandidates>>()
        .register::<features_csv::FeaturesCsv>()
        .register::<walls::WallHeuristics>()
        .register::<walls::Group>()
        .register::<MapNode<segment::Segment>>()
        .register::<scan_buffer::ScanBuffer>()
        .register::<MapNode<ransac::RansacWalls>>()
        .register::<MapNode<clusters::Clusters>>()
        .register::<MapNode<pillar_features::PillarFeatures>>()
        .register::<pillar_features::ScanFeaturesCsv>();
}
