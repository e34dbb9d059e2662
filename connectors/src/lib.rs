//! Connectors between sonarflow graphs and the outside world: MCAP recording and replay, and
//! zenoh publish/subscribe (which also carries the edges of a graph spread over hosts).

pub mod mcap;
pub mod zenoh;

use sonarflow_runtime::Registry;

/// Registers the connector operators of this crate.
pub fn register(reg: &mut Registry) {
    reg.register::<mcap::sink::McapSink>()
        .register::<mcap::source::McapSource>()
        .register::<zenoh::publish::ZenohPublish>()
        .register::<zenoh::subscribe::ZenohSubscribe>();
}
