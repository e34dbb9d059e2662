//! sonarflow: a streaming dataflow framework for sonar perception and navigation.
//!
//! This crate is the command line; [`registry`] gathers every operator the other crates offer.

pub use sonarflow_runtime as runtime;

use sonarflow_runtime::Registry;

/// Every operator of sonarflow: the generic `util.*` ones, the sonar operators and connectors.
pub fn registry() -> Registry {
    let mut reg = Registry::new();
    sonarflow_runtime::ops::register(&mut reg);
    sonarflow_operators::register(&mut reg);
    sonarflow_connectors::register(&mut reg);
    reg
}
