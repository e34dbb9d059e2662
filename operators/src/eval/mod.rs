//! Evaluation against simulator ground truth.

pub mod landmarks;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<landmarks::EvalLandmarks>();
}
