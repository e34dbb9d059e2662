//! Loading graph files: TOML with spans, `include`, `[vars]` and `${var}`, `--set` overrides.
//!
//! The result is a [`GraphDef`]: nodes with their operator names, parameter tables (still as
//! spanned TOML, so configuration errors can point at the line) and input declarations.

use super::diagnostic::{did_you_mean, Diagnostic, SourceMap, Span};
use super::edges::input_def;
use super::overrides::apply_overrides;
use super::record::record_def;
pub use super::record::RecordDef;
use crate::clock::{ClockMode, Rate};
use crate::exec::{Merge, Policy};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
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
const TOP_LEVEL_KEYS: &[&str] = &["graph", "vars", "hosts", "nodes", "include", "record"];
const GRAPH_KEYS: &[&str] = &["name", "description", "clock"];

/// What one file contributed.
pub(super) struct FileDoc {
    pub(super) record: Option<RecordDef>,
    pub(super) vars: BTreeMap<String, Value>,
    pub(super) nodes: Vec<(String, Span, Value, PathBuf)>,
    graph: Option<Value>,
    extra: Vec<(String, Span, Value)>,
    hosts: Vec<(String, Span, Value)>,
}

/// Loads `path` and everything it includes, applies `--set` overrides and variables.
pub fn load_graph(
    path: &Path,
    overrides: &[String],
    sources: &mut SourceMap,
) -> Result<GraphDef, Vec<Diagnostic>> {
    load_graph_inner(path, None, overrides, sources)
}

/// Like [`load_graph`] for a graph held in memory; `path` names it in diagnostics and its
/// folder is where includes and relative paths are resolved.
pub fn load_graph_text(
    path: &Path,
    text: String,
    overrides: &[String],
    sources: &mut SourceMap,
) -> Result<GraphDef, Vec<Diagnostic>> {
    load_graph_inner(path, Some(text), overrides, sources)
}

fn load_graph_inner(
    path: &Path,
    text: Option<String>,
    overrides: &[String],
    sources: &mut SourceMap,
) -> Result<GraphDef, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let mut stack = Vec::new();
    let doc = load_file(path, text, None, sources, &mut stack, &mut diags);
    let Some(mut doc) = doc else {
        return Err(diags);
    };

    apply_overrides(&mut doc, overrides, sources, &mut diags);

    let mut graph = GraphDef {
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "graph".into()),
        description: String::new(),
        clock: ClockMode::Replay,
        nodes: Vec::new(),
        extra: doc.extra,
        record: doc.record,
        hosts: Vec::new(),
    };
    for (name, name_span, mut params) in doc.hosts {
        substitute(&mut params, &doc.vars, &mut diags);
        if let Some(bad) = invalid_chunk(&name) {
            diags.push(
                Diagnostic::error(
                    "invalid-id",
                    format!("host name `{name}` is not a valid zenoh key-expression chunk: {bad}"),
                )
                .label(name_span.clone(), "host name")
                .help("use letters, digits, `_` and `-` only"),
            );
        }
        graph.hosts.push(HostDef {
            name,
            name_span,
            params,
        });
    }
    if let Some(rec) = graph.record.as_mut() {
        for (_, v) in rec.params.iter_mut() {
            substitute(v, &doc.vars, &mut diags);
        }
    }

    if let Some(mut g) = doc.graph {
        substitute(&mut g, &doc.vars, &mut diags);
        if let DeValue::Table(t) = g.get_ref() {
            for (k, v) in t.iter() {
                match (k.get_ref().as_ref(), v.get_ref()) {
                    ("name", DeValue::String(s)) => graph.name = s.to_string(),
                    ("description", DeValue::String(s)) => graph.description = s.to_string(),
                    ("clock", DeValue::String(s)) if s == "replay" => {
                        graph.clock = ClockMode::Replay
                    }
                    ("clock", DeValue::String(s)) if s == "live" => graph.clock = ClockMode::Live,
                    ("clock", _) => diags.push(
                        Diagnostic::error("bad-value", "`clock` is \"replay\" or \"live\"")
                            .label(v.span(), "expected \"replay\" or \"live\""),
                    ),
                    (name @ ("name" | "description"), _) => diags.push(
                        Diagnostic::error("bad-value", format!("`graph.{name}` must be a string"))
                            .label(v.span(), format!("found {}", v.get_ref().type_str())),
                    ),
                    (other, _) => diags.push(
                        Diagnostic::error("unknown-key", format!("unknown key `graph.{other}`"))
                            .label(k.span(), "not a graph setting")
                            .help_opt(did_you_mean(other, GRAPH_KEYS.iter().copied()))
                            .help(format!("`[graph]` takes {}", list(GRAPH_KEYS))),
                    ),
                }
            }
        }
    }

    for (id, id_span, mut table, base_dir) in doc.nodes {
        substitute(&mut table, &doc.vars, &mut diags);
        if let Some(node) = node_def(id, id_span, table, base_dir, &mut diags) {
            graph.nodes.push(node);
        }
    }

    if diags.is_empty() {
        Ok(graph)
    } else {
        Err(diags)
    }
}

fn list(keys: &[&str]) -> String {
    keys.iter()
        .map(|k| format!("`{k}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn load_file(
    path: &Path,
    text: Option<String>,
    included_at: Option<Span>,
    sources: &mut SourceMap,
    stack: &mut Vec<PathBuf>,
    diags: &mut Vec<Diagnostic>,
) -> Option<FileDoc> {
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if stack.contains(&canonical) {
        let mut d = Diagnostic::error(
            "include-cycle",
            format!(
                "`{}` includes itself (through {})",
                path.display(),
                stack.len()
            ),
        );
        if let Some(s) = included_at {
            d = d.label(s, "this include closes the loop");
        }
        diags.push(d);
        return None;
    }
    let text = match text
        .map(Ok)
        .unwrap_or_else(|| std::fs::read_to_string(path))
    {
        Ok(t) => t,
        Err(e) => {
            let mut d = Diagnostic::error(
                "cannot-read",
                format!("cannot read graph file `{}`: {e}", path.display()),
            );
            if let Some(s) = included_at {
                d = d.label(s, "included here");
            }
            diags.push(d);
            return None;
        }
    };
    let base = sources.add(path.display().to_string(), Some(canonical.clone()), text);
    let text = sources.text_at(base);
    let root = match DeTable::parse(text) {
        Ok(t) => t,
        Err(e) => {
            let span = e
                .span()
                .map(|s| s.start + base..s.end + base)
                .unwrap_or(base..base);
            diags.push(
                Diagnostic::error(
                    "toml-syntax",
                    format!("invalid TOML: {}", e.message().trim()),
                )
                .label(span, "here"),
            );
            return None;
        }
    };
    let root = rebase(
        Spanned::new(root.span(), DeValue::Table(root.into_inner())),
        base,
    );
    let DeValue::Table(root) = root.into_inner() else {
        return None;
    };
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();

    let mut doc = FileDoc {
        record: None,
        vars: BTreeMap::new(),
        nodes: Vec::new(),
        graph: None,
        extra: Vec::new(),
        hosts: Vec::new(),
    };
    stack.push(canonical);

    // Includes first: what they declare comes before this file's own nodes, and this file's
    // variables override theirs.
    if let Some(inc) = root.get("include") {
        let items: Vec<&Value> = match inc.get_ref() {
            DeValue::Array(a) => a.iter().collect(),
            DeValue::String(_) => vec![inc],
            _ => {
                diags.push(
                    Diagnostic::error("bad-value", "`include` is a list of file paths")
                        .label(inc.span(), "expected [\"fragment.toml\", ...]"),
                );
                Vec::new()
            }
        };
        for item in items {
            let DeValue::String(p) = item.get_ref() else {
                diags.push(
                    Diagnostic::error("bad-value", "`include` entries are file paths")
                        .label(item.span(), "expected a string"),
                );
                continue;
            };
            let sub = dir.join(p.as_ref());
            if let Some(sub_doc) = load_file(&sub, None, Some(item.span()), sources, stack, diags) {
                doc.vars.extend(sub_doc.vars);
                for n in sub_doc.nodes {
                    push_node(&mut doc.nodes, n, diags);
                }
                if doc.graph.is_none() {
                    doc.graph = sub_doc.graph;
                }
                doc.extra.extend(sub_doc.extra);
                doc.hosts.extend(sub_doc.hosts);
            }
        }
    }

    for (k, v) in root {
        let key = k.get_ref().to_string();
        match key.as_str() {
            "include" => {}
            "record" => {
                if let Some(r) = record_def(&v, k.span(), &dir, diags) {
                    doc.record = Some(r);
                }
            }
            "graph" => {
                if matches!(v.get_ref(), DeValue::Table(_)) {
                    doc.graph = Some(v);
                } else {
                    diags.push(
                        Diagnostic::error("bad-value", "`graph` is a table")
                            .label(v.span(), "expected `[graph]`"),
                    );
                }
            }
            "vars" => match v.into_inner() {
                DeValue::Table(t) => {
                    for (name, value) in t {
                        doc.vars.insert(name.get_ref().to_string(), value);
                    }
                }
                _ => diags.push(
                    Diagnostic::error("bad-value", "`vars` is a table")
                        .label(k.span(), "expected `[vars]`"),
                ),
            },
            "hosts" => match v.into_inner() {
                DeValue::Table(t) => {
                    for (name, table) in t {
                        if !matches!(table.get_ref(), DeValue::Table(_)) {
                            diags.push(
                                Diagnostic::error(
                                    "bad-value",
                                    format!("host `{}` must be a table", name.get_ref()),
                                )
                                .label(name.span(), "expected `[hosts.NAME]` with its session"),
                            );
                            continue;
                        }
                        let span = name.span();
                        let name = name.into_inner().to_string();
                        if let Some(prev) = doc.hosts.iter().find(|h| h.0 == name) {
                            diags.push(
                                Diagnostic::error(
                                    "duplicate-id",
                                    format!("host `{name}` is declared twice"),
                                )
                                .label(span, "declared again here")
                                .label(prev.1.clone(), "first declared here"),
                            );
                            continue;
                        }
                        doc.hosts.push((name, span, table));
                    }
                }
                _ => diags.push(
                    Diagnostic::error("bad-value", "`hosts` is a table of host tables")
                        .label(k.span(), "expected `[hosts.NAME]`"),
                ),
            },
            "nodes" => match v.into_inner() {
                DeValue::Table(t) => {
                    for (id, table) in t {
                        let id_span = id.span();
                        if !matches!(table.get_ref(), DeValue::Table(_)) {
                            diags.push(
                                Diagnostic::error(
                                    "bad-value",
                                    format!("node `{}` must be a table", id.get_ref()),
                                )
                                .label(id_span, "expected `[nodes.ID]` with `operator = ...`"),
                            );
                            continue;
                        }
                        push_node(
                            &mut doc.nodes,
                            (id.into_inner().to_string(), id_span, table, dir.clone()),
                            diags,
                        );
                    }
                }
                _ => diags.push(
                    Diagnostic::error("bad-value", "`nodes` is a table of node tables")
                        .label(k.span(), "expected `[nodes.ID]`"),
                ),
            },
            other => diags.push(
                Diagnostic::error("unknown-key", format!("unknown top-level key `{other}`"))
                    .label(k.span(), "not part of a graph file")
                    .help_opt(did_you_mean(other, TOP_LEVEL_KEYS.iter().copied()))
                    .help(format!("a graph file holds {}", list(TOP_LEVEL_KEYS))),
            ),
        }
    }
    stack.pop();
    Some(doc)
}

fn push_node(
    nodes: &mut Vec<(String, Span, Value, PathBuf)>,
    node: (String, Span, Value, PathBuf),
    diags: &mut Vec<Diagnostic>,
) {
    if let Some(prev) = nodes.iter().find(|n| n.0 == node.0) {
        diags.push(
            Diagnostic::error(
                "duplicate-id",
                format!("node id `{}` is declared twice", node.0),
            )
            .label(node.1.clone(), "declared again here")
            .label(prev.1.clone(), "first declared here")
            .help("node ids must be unique across a graph and everything it includes"),
        );
        return;
    }
    nodes.push(node);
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

/// Replaces `${name}` in strings. A string that is only `${name}` takes the variable's value
/// and type; inside a longer string the variable is formatted in.
fn substitute(v: &mut Value, vars: &BTreeMap<String, Value>, diags: &mut Vec<Diagnostic>) {
    let span = v.span();
    match v.get_mut() {
        DeValue::Table(t) => {
            for (_, e) in t.iter_mut() {
                substitute(e, vars, diags);
            }
        }
        DeValue::Array(a) => {
            for e in a.iter_mut() {
                substitute(e, vars, diags);
            }
        }
        DeValue::String(s) if s.contains("${") => {
            let text = s.to_string();
            let trimmed = text.trim();
            if let Some(name) = trimmed
                .strip_prefix("${")
                .and_then(|r| r.strip_suffix('}'))
                .filter(|n| !n.contains('}') && !n.contains("${"))
            {
                match vars.get(name) {
                    Some(val) => *v = Spanned::new(span, val.get_ref().clone()),
                    None => diags.push(unknown_var(name, span, vars)),
                }
                return;
            }
            let mut out = String::new();
            let mut rest = text.as_str();
            while let Some(start) = rest.find("${") {
                out.push_str(&rest[..start]);
                let after = &rest[start + 2..];
                let Some(end) = after.find('}') else {
                    diags.push(
                        Diagnostic::error("bad-variable", "`${` without a closing `}`")
                            .label(span.clone(), "in this string"),
                    );
                    return;
                };
                let name = &after[..end];
                match vars.get(name).map(|v| v.get_ref()) {
                    Some(DeValue::String(s)) => out.push_str(s),
                    Some(DeValue::Integer(i)) => out.push_str(i.as_str()),
                    Some(DeValue::Float(f)) => out.push_str(f.as_str()),
                    Some(DeValue::Boolean(b)) => out.push_str(if *b { "true" } else { "false" }),
                    Some(other) => {
                        diags.push(
                            Diagnostic::error(
                                "bad-variable",
                                format!(
                                    "variable `{name}` is a {} and cannot be written into a string",
                                    other.type_str()
                                ),
                            )
                            .label(span.clone(), "used here"),
                        );
                        return;
                    }
                    None => {
                        diags.push(unknown_var(name, span.clone(), vars));
                        return;
                    }
                }
                rest = &after[end + 1..];
            }
            out.push_str(rest);
            *v = Spanned::new(span, DeValue::String(out.into()));
        }
        _ => {}
    }
}

fn unknown_var(name: &str, span: Span, vars: &BTreeMap<String, Value>) -> Diagnostic {
    Diagnostic::error("unknown-variable", format!("unknown variable `{name}`"))
        .label(span, "used here")
        .help_opt(did_you_mean(name, vars.keys().map(String::as_str)))
        .help("declare it under `[vars]` or pass `--set vars.NAME=VALUE`")
}

fn node_def(
    id: String,
    id_span: Span,
    table: Value,
    base_dir: PathBuf,
    diags: &mut Vec<Diagnostic>,
) -> Option<NodeDef> {
    let table_span = table.span();
    let DeValue::Table(t) = table.into_inner() else {
        return None;
    };
    if let Some(bad) = invalid_chunk(&id) {
        diags.push(
            Diagnostic::error(
                "invalid-id",
                format!("node id `{id}` is not a valid zenoh key-expression chunk: {bad}"),
            )
            .label(id_span.clone(), "node id")
            .help("use letters, digits, `_` and `-` only"),
        );
    }
    let mut operator = None;
    let mut inputs = Vec::new();
    let mut rate = None;
    let mut merge = Merge::Time;
    let mut merge_span = None;
    let mut placement = None;
    let mut params = DeTable::new();
    for (k, v) in t {
        match k.get_ref().as_ref() {
            "operator" => match v.get_ref() {
                DeValue::String(s) => operator = Some((s.to_string(), v.span())),
                _ => diags.push(
                    Diagnostic::error("bad-value", "`operator` must be a string")
                        .label(v.span(), "expected an operator name such as \"util.tick\""),
                ),
            },
            "inputs" => match v.into_inner() {
                DeValue::Table(ins) => {
                    for (port, spec) in ins {
                        if let Some(input) = input_def(port, spec, diags) {
                            inputs.push(input);
                        }
                    }
                }
                _ => diags.push(
                    Diagnostic::error("bad-value", "`inputs` is a table of port = \"node.port\"")
                        .label(k.span(), "expected `inputs.PORT = \"node.port\"`"),
                ),
            },
            "rate" => match Rate::parse_value(v.get_ref()) {
                Ok(r) => rate = Some((r, v.span())),
                Err(e) => diags.push(Diagnostic::error("bad-value", e).label(v.span(), "here")),
            },
            "merge" => {
                merge_span = Some(v.span());
                match v.get_ref() {
                    DeValue::String(s) if s == "time" => merge = Merge::Time,
                    DeValue::String(s) if s == "arrival" => merge = Merge::Arrival,
                    _ => diags.push(
                        Diagnostic::error("bad-value", "`merge` is \"time\" or \"arrival\"")
                            .label(v.span(), "expected \"time\" or \"arrival\""),
                    ),
                }
            }
            "host" => match v.get_ref() {
                DeValue::String(s) => placement = Some((s.to_string(), v.span())),
                _ => diags.push(
                    Diagnostic::error("bad-value", "`host` must be a string")
                        .label(v.span(), "expected a host name"),
                ),
            },
            _ => {
                params.insert(k, v);
            }
        }
    }
    let Some((operator, operator_span)) = operator else {
        diags.push(
            Diagnostic::error("missing-operator", format!("node `{id}` has no `operator`"))
                .label(id_span, "this node")
                .help("add `operator = \"...\"`; `sonarflow operators` lists them"),
        );
        return None;
    };
    Some(NodeDef {
        id,
        id_span,
        operator,
        operator_span,
        params: Spanned::new(table_span, DeValue::Table(params)),
        inputs,
        rate,
        merge,
        merge_span,
        placement,
        base_dir,
    })
}

/// Why `id` cannot be a zenoh key-expression chunk (or a node id), if it cannot.
pub fn invalid_chunk(id: &str) -> Option<String> {
    if id.is_empty() {
        return Some("it is empty".into());
    }
    if let Some(c) = id
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
    {
        let why = match c {
            '/' => "`/` separates chunks",
            '*' | '$' | '?' | '#' => "it is a zenoh wildcard or reserved character",
            '.' => "`.` separates node and port in edges",
            _ => "only letters, digits, `_` and `-` are allowed",
        };
        return Some(format!("`{c}` ({why})"));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str, overrides: &[&str]) -> Result<GraphDef, Vec<Diagnostic>> {
        let mut sm = SourceMap::new();
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        load_graph_text(Path::new("t.toml"), text.into(), &o, &mut sm)
    }

    fn param<'a>(g: &'a GraphDef, node: &str, key: &str) -> &'a DeValue<'static> {
        let n = g.nodes.iter().find(|n| n.id == node).unwrap();
        n.params.get_ref().get(key).unwrap().get_ref()
    }

    #[test]
    fn variables_keep_their_type_or_format_into_strings() {
        let g = load(
            "[vars]\nr = 30.0\nname = \"port\"\n[nodes.a]\noperator = \"x\"\nrange_m = \"${r}\"\nlabel = \"side-${name}-${r}\"\n",
            &[],
        )
        .unwrap();
        assert!(matches!(param(&g, "a", "range_m"), DeValue::Float(f) if f.as_str() == "30.0"));
        assert!(matches!(param(&g, "a", "label"), DeValue::String(s) if s == "side-port-30.0"));
    }

    #[test]
    fn overrides_set_parameters_and_variables() {
        let g = load(
            "[vars]\nr = 30.0\n[nodes.a]\noperator = \"x\"\nrange_m = \"${r}\"\nk = 1\n",
            &["vars.r=50", "a.k=7", "a.deep.key=\"s\""],
        )
        .unwrap();
        assert!(matches!(param(&g, "a", "range_m"), DeValue::Integer(i) if i.as_str() == "50"));
        assert!(matches!(param(&g, "a", "k"), DeValue::Integer(i) if i.as_str() == "7"));
        assert!(matches!(param(&g, "a", "deep"), DeValue::Table(_)));
    }

    #[test]
    fn ids_must_be_key_expression_chunks() {
        assert!(invalid_chunk("sonar_port-1").is_none());
        for bad in ["a/b", "a*", "$x", "a.b", "", "a?b", "a#b", "a b"] {
            assert!(invalid_chunk(bad).is_some(), "{bad}");
        }
    }

    #[test]
    fn edge_tables_take_capacity_policy_and_feedback() {
        let g = load(
            "[nodes.a]\noperator = \"x\"\ninputs.in = { from = \"b.out\", capacity = 3, policy = \"drop_oldest\", feedback = true }\n",
            &[],
        )
        .unwrap();
        let e = &g.nodes[0].inputs[0].edges[0];
        assert_eq!((e.from_node.as_str(), e.from_port.as_str()), ("b", "out"));
        assert_eq!(e.capacity, 3);
        assert_eq!(e.policy, Policy::DropOldest);
        assert!(e.feedback);
    }
}
