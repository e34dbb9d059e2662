//! The side-scan landmark pipeline of 000_d5d68a332894a7fd.txt: blind zone, normalisation, map.

pub mod blind_zone;
mod corners;
pub mod detector;
pub mod fastmath;
pub mod fit;
pub mod grid;
pub mod knn_map;
pub mod landmarks;
pub mod map;
pub mod mapper;
pub mod nav_smooth;
pub mod normalize;
pub mod spline;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<blind_zone::BlindZone>()
        .register::<normalize::Normalize>()
        .register::<map::MapOp>()
        .register::<landmarks::Landmarks>()
        .register::<nav_smooth::NavSmooth>();
}
