//! Mechanically scanned imaging sonar (MSIS): the wall filter chain of
//! *Sonar-based FastSLAM in an Underwater Environment Using Walls as Features*.

pub mod chain;
pub mod features_csv;
pub mod snr;
pub mod wall_candidates;
pub mod walls;

use sonarflow_runtime::{MapNode, Registry};

pub fn register(reg: &mut Registry) {
    reg.register::<MapNode<snr::Snr>>()
        .register::<MapNode<wall_candidates::WallCandidates>>()
        .register::<features_csv::FeaturesCsv>()
        .register::<walls::WallHeuristics>()
        .register::<walls::Group>();
}
