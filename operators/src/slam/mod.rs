//! SLAM sinks: FastSLAM 1.0 on point landmarks (*Sonar-based FastSLAM in an Underwater Environment
//! Using Walls as Features*), and the ICP pillar map of *Underwater feature extraction and
//! pillar mapping*.

pub mod config;
pub mod fastslam;
pub mod fastslam_op;
pub mod landmark_map;
pub mod observation;
pub mod pillar_map;
pub mod pillar_map_op;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<fastslam_op::SlamNode>()
        .register::<pillar_map_op::PillarMapNode>();
}
