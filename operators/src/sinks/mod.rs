//! Sink operators: files and images.

pub mod waterfall;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<waterfall::WaterfallSink>();
}
