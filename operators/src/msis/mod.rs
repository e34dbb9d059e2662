//! Mechanically scanned imaging sonar (MSIS): the wall filter chain of
//! 002_3bd69f195c20e491.txt.

pub mod chain;
pub mod features_csv;
pub mod snr;
pub mod wall_candidates;
pub mod walls;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<snr::Snr>()
        .register::<wall_candidates::WallCandidates>()
        .register::<features_csv::FeaturesCsv>()
        .register::<walls::WallHeuristics>()
        .register::<walls::Group>();
}
