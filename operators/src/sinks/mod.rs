//! Sink operators: files and images.

pub mod map_png;
pub mod waterfall;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<waterfall::WaterfallSink>()
        .register::<map_png::MapPng>();
}
