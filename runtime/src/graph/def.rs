//! The types a graph file becomes, before operators are looked up: what the loader produces
//! and every later pass (overrides, includes, recording, deployment, validation) reads. The
//! parameter tables stay spanned TOML, so configuration errors can point at the line.

use super::diagnostic::Span;
use crate::channel::{Merge, Policy};
use crate::clock::{ClockMode, Rate};
use std::collections::BTreeMap;
use std::path::PathBuf;
use toml::de::{DeArray, DeTable, DeValue};
use toml::Spanned;

pub type Value = Spanned<DeValue<'static>>;

/// The default queue capacity of an edge, in messages.
pub const DEFAULT_CAPACITY: usize = 16;

/// A whole graph as written, before operators are looked up.
#[derive(Debug)]
pub struct GraphDef {
    pub name: String,
    pub description: String,
    pub clock: ClockMode,
    pub nodes: Vec<NodeDef>,
    /// Tables this loader does not interpret itself, for later stages.
    pub extra: Vec<(String, Span, Value)>,
    /// `[record]`: edges to record without editing the nodes.
    pub record: Option<RecordDef>,
    /// `[hosts.NAME]`: the machines of a deployment (empty: one process).
    pub hosts: Vec<HostDef>,
}

/// One `[hosts.NAME]` table. Its keys (session settings) belong to the transport and are
/// checked by the bridge operators that receive them.
#[derive(Debug, Clone)]
pub struct HostDef {
    pub name: String,
    pub name_span: Span,
    pub params: Value,
}

/// One `[nodes.ID]` table.
#[derive(Debug)]
pub struct NodeDef {
    pub id: String,
    pub id_span: Span,
    pub operator: String,
    pub operator_span: Span,
    /// Every key but the reserved ones, for the operator's `Config`.
    pub params: Value,
    pub inputs: Vec<InputDef>,
    pub rate: Option<(Rate, Span)>,
    pub merge: Merge,
    pub merge_span: Option<Span>,
    /// Other reserved keys (`host`) with their values, for later stages.
    pub placement: Option<(String, Span)>,
    /// Folder of the file that declared the node.
    pub base_dir: PathBuf,
}

/// `inputs.PORT = ...`: one input port and the edges feeding it.
#[derive(Debug)]
pub struct InputDef {
    pub port: String,
    pub port_span: Span,
    pub edges: Vec<EdgeDef>,
}

/// One edge into an input.
#[derive(Debug, Clone)]
pub struct EdgeDef {
    pub from_node: String,
    pub from_port: String,
    /// The `"node.port"` string.
    pub from_span: Span,
    pub capacity: usize,
    pub policy: Policy,
    /// Closes a cycle on purpose: not waited on for ordering or end of stream.
    pub feedback: bool,
    /// Where the edge is declared (string or inline table).
    pub span: Span,
    /// `link = { ... }`: transport options of an edge between hosts, for the bridge.
    pub link: Option<Value>,
}

/// Reserved keys of a node table; everything else is a parameter.
pub const RESERVED_NODE_KEYS: &[&str] = &["operator", "inputs", "rate", "merge", "host"];

/// `[record] path = "run.mcap"  edges = ["sonar.pings", ...]` (all connected outputs when
/// `edges` is absent).
#[derive(Debug, Clone)]
pub struct RecordDef {
    pub path: String,
    /// Further keys, passed to the recorder as parameters (`chunk_size_bytes`).
    pub params: Vec<(Spanned<toml::de::DeString<'static>>, Value)>,
    pub edges: Option<Vec<(String, Span)>>,
    pub span: Span,
    pub base_dir: PathBuf,
    /// `host = "..."`: where the recorder runs in a deployment.
    pub host: Option<(String, Span)>,
}

/// What one file contributed.
pub(super) struct FileDoc {
    pub(super) record: Option<RecordDef>,
    pub(super) vars: BTreeMap<String, Value>,
    pub(super) nodes: Vec<(String, Span, Value, PathBuf)>,
    /// Each node id's index in `nodes` (duplicates are found in constant time).
    pub(super) node_index: std::collections::HashMap<String, usize>,
    pub(super) graph: Option<Value>,
    pub(super) extra: Vec<(String, Span, Value)>,
    pub(super) hosts: Vec<(String, Span, Value)>,
}

/// Shifts every span in `v` by `base`, into the source map's global address space.
pub fn rebase(v: Value, base: usize) -> Value {
    let s = v.span();
    let span = s.start + base..s.end + base;
    let inner = match v.into_inner() {
        DeValue::Table(t) => {
            let mut out = DeTable::new();
            for (k, v) in t {
                let ks = k.span();
                out.insert(
                    Spanned::new(ks.start + base..ks.end + base, k.into_inner()),
                    rebase(v, base),
                );
            }
            DeValue::Table(out)
        }
        DeValue::Array(a) => {
            DeValue::Array(a.into_iter().map(|e| rebase(e, base)).collect::<DeArray>())
        }
        other => other,
    };
    Spanned::new(span, inner)
}
