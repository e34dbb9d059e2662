//! SLAM sinks: FastSLAM 1.0 on point landmarks (*Sonar-based FastSLAM in an Underwater Environment
//! Using Walls as Features*).

pub mod config;
pub mod fastslam;
pub mod fastslam_op;
pub mod landmark_map;
pub mod observation;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<fastslam_op::SlamNode>();
}
