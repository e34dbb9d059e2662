//! Connectors between sonarflow graphs and the outside world: MCAP recording and replay.

pub mod mcap;

use sonarflow_runtime::Registry;

/// Registers the connector operators of this crate.
pub fn register(reg: &mut Registry) {
    reg.register::<mcap::sink::McapSink>()
        .register::<mcap::source::McapSource>();
}
