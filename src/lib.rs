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

use sonarflow_runtime::graph::{self, Diagnostic, SourceMap};
use sonarflow_runtime::Plan;
use std::path::Path;

/// The recorder operator that `[record]` and `--record` attach.
pub const RECORDER: &str = "sink.mcap";

/// Loads a graph, attaches the recorder its `[record]` table or `record_all` asks for, and
/// validates it.
pub fn load_plan(
    path: &Path,
    overrides: &[String],
    record_all: Option<&Path>,
    registry: &Registry,
    sources: &mut SourceMap,
) -> Result<Plan, Vec<Diagnostic>> {
    let mut def = graph::load_graph(path, overrides, sources)?;
    if let Some(r) = def.record.clone() {
        def.attach_recorder(RECORDER, &r.path, r.edges, r.params, r.span, r.base_dir)
            .map_err(|d| vec![d])?;
    }
    if let Some(file) = record_all {
        let base = sources.add("<--record>".into(), None, file.display().to_string());
        let span = base..base + file.display().to_string().len();
        let cwd = std::env::current_dir().unwrap_or_default();
        def.attach_recorder(
            RECORDER,
            &file.display().to_string(),
            None,
            Vec::new(),
            span,
            cwd,
        )
        .map_err(|d| vec![d])?;
    }
    graph::plan(def, registry)
}
