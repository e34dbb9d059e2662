//! Classifiers: the support vector machine of the scanning-sonar papers.

pub mod confusion;
pub mod grid;
pub mod svm;
pub mod svm_op;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<svm_op::Svm>();
}
