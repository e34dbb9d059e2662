//! Evaluation against simulator ground truth.

pub mod landmarks;
pub mod trajectory;
pub mod trajectory_plot;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<landmarks::EvalLandmarks>()
        .register::<trajectory::EvalTrajectory>();
}
