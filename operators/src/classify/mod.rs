//! Classifiers: the support vector machine of the scanning-sonar papers.

pub mod grid;
pub mod svm;
pub mod svm_op;

use sonarflow_runtime::{MapNode, Registry};

pub fn register(reg: &mut Registry) {
    reg.register::<MapNode<svm_op::SvmFilter>>();
}
