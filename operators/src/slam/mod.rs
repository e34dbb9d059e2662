//! SLAM sinks: FastSLAM 1.0 on point landmarks (*Sonar-based FastSLAM in an Underwater Environment
//! Using Walls as Features*), the ICP pillar map of *Underwater feature extraction and
//! pillar mapping*, and the Selective Submap Joining EKF-SLAM with JCBB of the cascade paper.

pub mod chi2;
pub mod config;
pub mod fastslam;
pub mod fastslam_op;
pub mod jcbb;
pub mod landmark_map;
pub mod observation;
pub mod pillar_map;
pub mod pillar_map_op;
pub mod pose2;
pub mod ssj;
pub mod ssj_local;
pub mod ssj_op;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<fastslam_op::SlamNode>()
        .register::<pillar_map_op::PillarMapNode>()
        .register::<ssj_op::SsjNode>();
}
