//! Sink operators: files and images.

pub mod landmark_files;
pub mod map_png;
pub mod waterfall;

use sonarflow_runtime::Registry;

pub fn register(reg: &mut Registry) {
    reg.register::<waterfall::WaterfallSink>()
        .register::<map_png::MapPng>()
        .register::<landmark_files::GeoJsonSink>()
        .register::<landmark_files::CsvSink>();
}
