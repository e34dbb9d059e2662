//! Object detection in side-scan images with a boosted cascade of Haar-like features, after
//! the cascade paper (`../shared/papers/001_4abcbf3439f68bc1.txt`, the Haar-like cascade with
//! Selective Submap Joining SLAM; the stored copy has no title line): Viola and Jones's
//! detector with two-region "bright echo, dark shadow" features along range and a
//! boundary-to-centroid distance feature.
//!
//! - [`image`]: grey images, integral and squared integral images, resampling;
//! - [`features`]: the feature pool and its evaluation on a window;
//! - [`boost`]: Discrete AdaBoost with decision stumps, layer thresholds;
//! - [`model`]: the cascade, its scan over an image pyramid, grouping;
//! - [`train`]: layer-by-layer training with bootstrapped negatives (Table I's targets);
//! - [`template`]: the matched-template baseline the cascade is measured against;
//! - [`op`]: `sss.cascade`, the cascade over the tiles of a ping stream;
//! - [`synthetic`]: synthetic labelled tiles for tests.

pub mod boost;
pub mod features;
pub mod image;
pub mod model;
pub mod op;
pub mod synthetic;
pub mod template;
pub mod train;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<op::CascadeOp>();
}
