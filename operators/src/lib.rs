//! The sonar domain of sonarflow: message types and operators, grouped by sensor and stage.

use sonarflow_runtime::Registry;

/// Registers the sonar operators of this crate.
pub fn register(_reg: &mut Registry) {}
