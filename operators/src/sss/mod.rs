//! The side-scan landmark pipeline of *Side-scan sonar based landmark detection for underwater
//! vehicles*: blind zone, normalisation, map.

pub mod blind_zone;
mod corners;
pub mod detector;
pub mod fastmath;
pub mod fit;
pub mod geometry;
pub mod grid;
pub mod knn_map;
pub mod landmarks;
pub mod luminance;
pub mod map;
pub mod mapper;
pub mod nav_smooth;
pub mod normalize;
pub mod ray;
pub mod spline;
pub mod spurious;
pub mod tvg;

use sonarflow_runtime::{MapNode, Registry};

pub fn register(reg: &mut Registry) {
    reg.register::<MapNode<blind_zone::BlindZone>>()
        .register::<MapNode<normalize::Normalize>>()
        .register::<map::MapOp>()
        .register::<landmarks::Landmarks>()
        .register::<nav_smooth::NavSmooth>()
        .register::<spurious::Spurious>()
        .register::<MapNode<tvg::Tvg>>();
}
