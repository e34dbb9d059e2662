//! Graph files: loading, validation and drawing, as one-way passes over [`def`]'s types:
//! load (parse, `include`, `[vars]`) → `--set` overrides → `[record]` → deployment split
//! ([`deploy`]) → validation passes (operators, configurations, edges, cycles, types) → the
//! [`Plan`] that [`crate::exec::run`] runs.

pub mod def;
pub mod deploy;
pub mod diagnostic;
pub mod draw;
mod edges;
pub mod load;
mod overrides;
mod record;
pub mod validate;

pub use def::{GraphDef, HostDef, NodeDef};
pub use deploy::Bridge;
pub use diagnostic::{Diagnostic, SourceMap, Span};
pub use load::{load_graph, load_graph_text};
pub use validate::{plan, Plan, PlannedEdge, PlannedNode};

use crate::operator::Registry;
use std::path::Path;

/// Loads and validates a graph file with overrides. On failure, the diagnostics are rendered
/// against `sources`.
pub fn load_and_plan(
    path: &Path,
    overrides: &[String],
    registry: &Registry,
    sources: &mut SourceMap,
) -> Result<Plan, Vec<Diagnostic>> {
    let def = load_graph(path, overrides, sources)?;
    plan(def, registry)
}

/// Loads and validates a graph held in memory (tests, generated graphs).
pub fn plan_text(
    path: &Path,
    text: &str,
    overrides: &[String],
    registry: &Registry,
    sources: &mut SourceMap,
) -> Result<Plan, Vec<Diagnostic>> {
    let def = load_graph_text(path, text.to_string(), overrides, sources)?;
    plan(def, registry)
}
