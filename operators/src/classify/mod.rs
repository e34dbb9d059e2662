//! Classifiers: the support vector machine of the scanning-sonar papers.

pub mod confusion;
pub mod grid;
pub mod svm;
pub mod svm_op;
pub mod svm_scan;

use sonarflow_runtime::{MapNode, Registry};

pub fn register(reg: &mut Registry) {
    reg.register::<MapNode<svm_op::SvmFilter>>()
        .register::<MapNode<svm_scan::SvmScan>>();
}
