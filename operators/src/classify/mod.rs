//! Classifiers: the support vector machine of the scanning-sonar papers.

pub mod grid;
pub mod svm;
