//! sonarflow: a streaming dataflow framework for sonar perception and navigation.
//!
//! This crate is the command line; [`registry`] gathers every operator the other crates offer.

pub use sonarflow_runtime as runtime;

pub mod experiment;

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

/// The bridge operators that carry edges between hosts.
pub fn bridge() -> graph::Bridge<'static> {
    use sonarflow_connectors::zenoh;
    graph::Bridge {
        publish: zenoh::PUBLISH,
        subscribe: zenoh::SUBSCRIBE,
        session_users: &[zenoh::PUBLISH, zenoh::SUBSCRIBE],
        subscriber_link_keys: zenoh::SubscribeLinkConfig::KEYS,
    }
}

/// Loads a graph, attaches the recorder its `[record]` table or `record_all` asks for, and
/// validates it. A graph with hosts runs whole, in this one process.
pub fn load_plan(
    path: &Path,
    overrides: &[String],
    record_all: Option<&Path>,
    registry: &Registry,
    sources: &mut SourceMap,
) -> Result<Plan, Vec<Diagnostic>> {
    load_plan_on(path, overrides, record_all, None, registry, sources)
}

/// Like [`load_plan`], for the part of a deployment that runs on `host` (its nodes and the
/// bridges of its edges to other hosts).
pub fn load_plan_on(
    path: &Path,
    overrides: &[String],
    record_all: Option<&Path>,
    host: Option<&str>,
    registry: &Registry,
    sources: &mut SourceMap,
) -> Result<Plan, Vec<Diagnostic>> {
    let mut def = graph::load_graph(path, overrides, sources)?;
    // `--record FILE` sets where the recording goes: on a graph with a `[record]` table it
    // replaces the table's path (its edges and options stay) and adds no second recorder; on
    // any other graph it records every edge.
    let mut record_all = record_all;
    if let (Some(file), Some(r)) = (record_all, def.record.as_mut()) {
        let to = std::env::current_dir().unwrap_or_default().join(file);
        tracing::warn!(
            "--record {} replaces the path of the graph's [record] table ({})",
            file.display(),
            r.path
        );
        r.path = to.display().to_string();
        record_all = None;
    }
    if let Some(r) = def.record.clone() {
        def.attach_recorder(RECORDER, &r.path, r.edges, r.params, r.span, r.base_dir)
            .map_err(|d| vec![d])?;
        if let Some(n) = def.nodes.last_mut() {
            n.placement = r.host;
        }
    }
    match host {
        Some(h) => {
            let base = sources.add("<--host>".into(), None, h.to_string());
            def = def.for_host(h, base..base + h.len(), registry, &bridge())?;
        }
        None => {
            let diags = def.check_placement();
            if !diags.is_empty() {
                return Err(diags);
            }
        }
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

/// Validates a graph and, when it declares hosts, every host's part of it with its bridges.
/// Returns a one-line summary and the warnings of the whole graph.
pub fn check_deployment(
    path: &Path,
    overrides: &[String],
    registry: &Registry,
    sources: &mut SourceMap,
) -> Result<(String, Vec<Diagnostic>), Vec<Diagnostic>> {
    let plan = load_plan(path, overrides, None, registry, sources)?;
    let mut summary = format!("{} nodes, {} edges", plan.nodes.len(), plan.edges.len());
    let warnings = plan.warnings.clone();
    drop(plan);
    let hosts: Vec<String> = graph::load_graph(path, overrides, sources)?
        .hosts
        .iter()
        .map(|h| h.name.clone())
        .collect();
    for h in &hosts {
        let part = load_plan_on(path, overrides, None, Some(h), registry, sources)?;
        let bridges = part
            .nodes
            .iter()
            .filter(|n| {
                n.spec.name == sonarflow_connectors::zenoh::PUBLISH
                    || n.spec.name == sonarflow_connectors::zenoh::SUBSCRIBE
            })
            .count();
        summary += &format!(
            "; host `{h}`: {} nodes, {bridges} bridges",
            part.nodes.len()
        );
    }
    Ok((summary, warnings))
}
