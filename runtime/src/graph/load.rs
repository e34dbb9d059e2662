//! Loading graph files: TOML with spans, `include`, `[vars]` and `${var}`, `--set` overrides.
//!
//! The result is a [`GraphDef`]: nodes with their operator names, parameter tables (still as
//! spanned TOML, so configuration errors can point at the line) and input declarations.

use super::def::*;
use super::diagnostic::{did_you_mean, Diagnostic, SourceMap, Span};
use super::edges::input_def;
use super::overrides::apply_overrides;
use super::record::record_def;
use crate::channel::Merge;
use crate::clock::{ClockMode, Rate};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::de::{DeTable, DeValue};
use toml::Spanned;

const GRAPH_KEYS: &[&str] = &["name", "description", "clock"];
const TOP_LEVEL_KEYS: &[&str] = &["graph", "vars", "hosts", "nodes", "include", "record"];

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
        // `path = "${out}/run.mcap"`, as a node's path would be.
        let mut path = Spanned::new(
            rec.span.clone(),
            DeValue::String(std::mem::take(&mut rec.path).into()),
        );
        substitute(&mut path, &doc.vars, &mut diags);
        rec.path = match path.into_inner() {
            DeValue::String(s) => s.into_owned(),
            other => {
                diags.push(
                    Diagnostic::error("bad-value", "`record.path` must be a string").label(
                        rec.span.clone(),
                        format!("its variable is a {}", other.type_str()),
                    ),
                );
                String::new()
            }
        };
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

/// Graph files included within each other deeper than this are refused (a chain this deep is
/// a mistake, and each level holds a file open on the stack).
const MAX_INCLUDE_DEPTH: usize = 64;

fn load_file(
    path: &Path,
    text: Option<String>,
    included_at: Option<Span>,
    sources: &mut SourceMap,
    stack: &mut Vec<PathBuf>,
    diags: &mut Vec<Diagnostic>,
) -> Option<FileDoc> {
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if let Some(d) = include_refused(path, &canonical, stack, included_at.clone()) {
        diags.push(d);
        return None;
    }
    let root = read_table(path, &canonical, text, included_at, sources, diags)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut doc = FileDoc {
        record: None,
        vars: BTreeMap::new(),
        nodes: Vec::new(),
        node_index: Default::default(),
        graph: None,
        extra: Vec::new(),
        hosts: Vec::new(),
    };
    stack.push(canonical);
    // Includes first: what they declare comes before this file's own nodes, and this file's
    // variables override theirs.
    if let Some(inc) = root.get("include") {
        load_includes(inc, &dir, &mut doc, sources, stack, diags);
    }
    for (k, v) in root {
        top_level_entry(k, v, &dir, &mut doc, diags);
    }
    stack.pop();
    Some(doc)
}

/// An include that would close a loop or go deeper than [`MAX_INCLUDE_DEPTH`].
fn include_refused(
    path: &Path,
    canonical: &PathBuf,
    stack: &[PathBuf],
    included_at: Option<Span>,
) -> Option<Diagnostic> {
    let (d, label) = if stack.contains(canonical) {
        let d = Diagnostic::error(
            "include-cycle",
            format!(
                "`{}` includes itself (through {})",
                path.display(),
                stack.len()
            ),
        );
        (d, "this include closes the loop")
    } else if stack.len() >= MAX_INCLUDE_DEPTH {
        let d = Diagnostic::error(
            "include-depth",
            format!(
                "`{}` is included {} files deep; at most {MAX_INCLUDE_DEPTH} are allowed",
                path.display(),
                stack.len()
            ),
        )
        .help("include the fragments from one file instead of from each other");
        (d, "included here")
    } else {
        return None;
    };
    Some(match included_at {
        Some(s) => d.label(s, label),
        None => d,
    })
}

/// Reads and parses one graph file into its top-level table, spans in the source map's
/// address space.
fn read_table(
    path: &Path,
    canonical: &Path,
    text: Option<String>,
    included_at: Option<Span>,
    sources: &mut SourceMap,
    diags: &mut Vec<Diagnostic>,
) -> Option<DeTable<'static>> {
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
    let base = sources.add(
        path.display().to_string(),
        Some(canonical.to_path_buf()),
        text,
    );
    let root = match DeTable::parse(sources.text_at(base)) {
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
    match root.into_inner() {
        DeValue::Table(t) => Some(t),
        _ => None,
    }
}

/// `include = ["a.toml", ...]`: loads each file and adds what it declares to `doc`.
fn load_includes(
    inc: &Value,
    dir: &Path,
    doc: &mut FileDoc,
    sources: &mut SourceMap,
    stack: &mut Vec<PathBuf>,
    diags: &mut Vec<Diagnostic>,
) {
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
        let Some(sub_doc) = load_file(&sub, None, Some(item.span()), sources, stack, diags) else {
            continue;
        };
        doc.vars.extend(sub_doc.vars);
        for n in sub_doc.nodes {
            push_node(doc, n, diags);
        }
        if doc.graph.is_none() {
            doc.graph = sub_doc.graph;
        }
        doc.extra.extend(sub_doc.extra);
        doc.hosts.extend(sub_doc.hosts);
    }
}

/// One top-level key of a graph file.
fn top_level_entry(
    k: Spanned<toml::de::DeString<'static>>,
    v: Value,
    dir: &Path,
    doc: &mut FileDoc,
    diags: &mut Vec<Diagnostic>,
) {
    let key = k.get_ref().to_string();
    match key.as_str() {
        "include" => {}
        "record" => {
            if let Some(r) = record_def(&v, k.span(), dir, diags) {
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
            DeValue::Table(t) => host_tables(t, doc, diags),
            _ => diags.push(
                Diagnostic::error("bad-value", "`hosts` is a table of host tables")
                    .label(k.span(), "expected `[hosts.NAME]`"),
            ),
        },
        "nodes" => match v.into_inner() {
            DeValue::Table(t) => node_tables(t, dir, doc, diags),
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

/// `[hosts.NAME]` tables.
fn host_tables(t: DeTable<'static>, doc: &mut FileDoc, diags: &mut Vec<Diagnostic>) {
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
                Diagnostic::error("duplicate-id", format!("host `{name}` is declared twice"))
                    .label(span, "declared again here")
                    .label(prev.1.clone(), "first declared here"),
            );
            continue;
        }
        doc.hosts.push((name, span, table));
    }
}

/// `[nodes.ID]` tables.
fn node_tables(t: DeTable<'static>, dir: &Path, doc: &mut FileDoc, diags: &mut Vec<Diagnostic>) {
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
            doc,
            (
                id.into_inner().to_string(),
                id_span,
                table,
                dir.to_path_buf(),
            ),
            diags,
        );
    }
}

fn push_node(doc: &mut FileDoc, node: (String, Span, Value, PathBuf), diags: &mut Vec<Diagnostic>) {
    if let Some(&prev) = doc.node_index.get(&node.0) {
        diags.push(
            Diagnostic::error(
                "duplicate-id",
                format!("node id `{}` is declared twice", node.0),
            )
            .label(node.1.clone(), "declared again here")
            .label(doc.nodes[prev].1.clone(), "first declared here")
            .help("node ids must be unique across a graph and everything it includes"),
        );
        return;
    }
    doc.node_index.insert(node.0.clone(), doc.nodes.len());
    doc.nodes.push(node);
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
    use crate::channel::Policy;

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
    fn the_record_path_takes_variables() {
        let text = "[vars]\nout = \"runs/7\"\n[nodes.a]\noperator = \"x\"\n[record]\npath = \"${out}/r.mcap\"\n";
        let g = load(text, &[]).unwrap();
        assert_eq!(g.record.unwrap().path, "runs/7/r.mcap");
        let g = load(text, &["vars.out=\"/tmp/x\""]).unwrap();
        assert_eq!(g.record.unwrap().path, "/tmp/x/r.mcap");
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
