//! Connectors between sonarflow graphs and the outside world (zenoh, MCAP recordings).

use sonarflow_runtime::Registry;

/// Registers the connector operators of this crate.
pub fn register(_reg: &mut Registry) {}
