//! Evaluation against simulator ground truth.

pub mod detections;
pub mod detections_figure;
pub mod landmarks;
pub mod nav_frame;
pub mod objects;
pub mod objects_figure;
pub mod pillars;
pub mod pillars_figure;
pub mod pillars_op;
pub mod trajectory;
pub mod trajectory_plot;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<landmarks::EvalLandmarks>()
        .register::<objects::EvalObjects>()
        .register::<trajectory::EvalTrajectory>()
        .register::<pillars_op::EvalPillars>();
}
