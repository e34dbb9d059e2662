//! From a [`GraphDef`] to a runnable [`Plan`]: operators looked up, configurations built,
//! edges resolved, types checked, cycles and loose ends found. Every problem becomes a
//! [`Diagnostic`] pointing into the graph file; nothing runs until there are none.

use super::def::{GraphDef, NodeDef, Value};
use super::diagnostic::{did_you_mean, Diagnostic};
use crate::channel::{Merge, Policy};
use crate::clock::{ClockMode, Rate};
use crate::message::MsgType;
use crate::operator::{BuildContext, BuildError, Kind, NodeImpl, OperatorSpec, Registry};
use crate::ports::{PortSpec, PortType};
use std::collections::HashMap;
use std::sync::Arc;

/// A node ready to run.
pub struct PlannedNode {
    pub id: String,
    pub spec: Arc<OperatorSpec>,
    pub imp: NodeImpl,
    pub rate: Rate,
    pub merge: Merge,
    pub host: Option<String>,
    /// Output ports: the operator's, or the ones its configuration chose.
    pub outputs: Vec<crate::ports::PortSpec>,
    /// Resolved type of each output port (None: not determinable, e.g. unconnected generic).
    pub output_types: Vec<Option<MsgType>>,
    /// Resolved type of each input port.
    pub input_types: Vec<Option<MsgType>>,
}

/// An edge from an output port to an input port.
#[derive(Clone, Debug)]
pub struct PlannedEdge {
    pub from: (usize, usize),
    pub to: (usize, usize),
    pub capacity: usize,
    pub policy: Policy,
    pub feedback: bool,
}

/// A validated graph.
pub struct Plan {
    pub name: String,
    pub description: String,
    pub clock: ClockMode,
    pub nodes: Vec<PlannedNode>,
    pub edges: Vec<PlannedEdge>,
    /// What `check` should say although the graph is valid.
    pub warnings: Vec<Diagnostic>,
}

impl Plan {
    pub fn node_index(&self, id: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.id == id)
    }

    /// `node.port` of an edge's two ends.
    pub fn edge_names(&self, e: &PlannedEdge) -> (String, String) {
        let a = &self.nodes[e.from.0];
        let b = &self.nodes[e.to.0];
        (
            format!("{}.{}", a.id, a.outputs[e.from.1].name),
            format!("{}.{}", b.id, b.spec.inputs[e.to.1].name),
        )
    }

    /// The type name carried by an edge.
    pub fn edge_type(&self, e: &PlannedEdge) -> &'static str {
        self.nodes[e.from.0].output_types[e.from.1]
            .map(|t| t.name)
            .unwrap_or("?")
    }
}

/// Validates a graph: each pass below adds its diagnostics; the plan is made only when there
/// are none.
pub fn plan(def: GraphDef, registry: &Registry) -> Result<Plan, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let specs = operators_pass(&def, registry, &mut diags);
    let imps = configs_pass(&def, &specs, registry, &mut diags);
    let outs = output_ports(&specs, &imps);
    let wiring = edges_pass(&def, &specs, &outs, &mut diags);
    cycles_pass(&def, &wiring, &mut diags);
    let types = types_pass(&def, &specs, &imps, &outs, &wiring, &mut diags);
    if !diags.is_empty() {
        return Err(diags);
    }
    let id_spans: Vec<_> = def.nodes.iter().map(|n| n.id_span.clone()).collect();
    let nodes: Vec<PlannedNode> = def
        .nodes
        .into_iter()
        .zip(specs)
        .zip(imps)
        .zip(types.outputs.into_iter().zip(types.inputs))
        .zip(outs)
        .filter_map(|((((n, spec), imp), (out_types, ins)), outputs)| {
            Some(PlannedNode {
                outputs,
                id: n.id,
                spec: spec?,
                imp: imp?,
                rate: n.rate.map(|r| r.0).unwrap_or_default(),
                merge: n.merge,
                host: n.placement.map(|p| p.0),
                output_types: out_types,
                input_types: ins,
            })
        })
        .collect();
    let warnings = held_back_merges(&id_spans, &nodes, &wiring.edges);
    Ok(Plan {
        name: def.name,
        description: def.description,
        clock: def.clock,
        nodes,
        edges: wiring.edges,
        warnings,
    })
}

/// Warns where a node merges in time order two paths from one source, and one of them passes
/// a node that holds messages back ([`crate::Operator::HOLDS_BACK`]): while the merge waits for
/// the held-back path, the other path's messages queue up. The engine lets them spill past the
/// queue's capacity (up to [`crate::channel::MAX_OVERFLOW`] per edge, counted), so this runs;
/// a hold-back longer than that ends the run as a deadlock. Graphs of more than 10 000 edges
/// are not searched (the search is quadratic at worst).
fn held_back_merges(
    id_spans: &[super::diagnostic::Span],
    nodes: &[PlannedNode],
    edges: &[PlannedEdge],
) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    if edges.len() > 10_000 || !nodes.iter().any(|n| n.spec.holds_back.is_some()) {
        return out;
    }
    let mut into: Vec<Vec<&PlannedEdge>> = vec![Vec::new(); nodes.len()];
    for e in edges.iter().filter(|e| !e.feedback) {
        into[e.to.0].push(e);
    }
    // The nodes a node's messages come from, itself included.
    let upstream = |start: usize| {
        let mut seen = vec![false; nodes.len()];
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(n) = stack.pop() {
            for e in &into[n] {
                if !std::mem::replace(&mut seen[e.from.0], true) {
                    stack.push(e.from.0);
                }
            }
        }
        seen
    };
    for (m, node) in nodes.iter().enumerate() {
        if node.merge != Merge::Time || into[m].len() < 2 {
            continue;
        }
        let ups: Vec<Vec<bool>> = into[m].iter().map(|e| upstream(e.from.0)).collect();
        let found = (0..ups.len())
            .flat_map(|i| (0..ups.len()).map(move |j| (i, j)))
            .find_map(|(i, j)| {
                let (a, b) = (&ups[i], &ups[j]);
                let source = (0..nodes.len()).find(|&n| a[n] && b[n])?;
                let holder = (0..nodes.len())
                    .find(|&n| a[n] && !b[n] && nodes[n].spec.holds_back.is_some())?;
                Some((i, j, source, holder))
            });
        let Some((i, j, source, holder)) = found else {
            continue;
        };
        let name = |e: &PlannedEdge| {
            let f = &nodes[e.from.0];
            format!("{}.{}", f.id, f.outputs[e.from.1].name)
        };
        let (held, other) = (into[m][i], into[m][j]);
        let what = nodes[holder].spec.holds_back.unwrap_or("messages");
        out.push(
            Diagnostic::warning(
                "held-back-merge",
                format!(
                    "`{}` merges in time order `{}` and `{}`, two paths from `{}`; `{}` ({}) holds back {what} on the first",
                    node.id, name(held), name(other), nodes[source].id, nodes[holder].id, nodes[holder].spec.name
                ),
            )
            .label(id_spans[m].clone(), "this node waits for the held-back path")
            .help(format!(
                "while it waits, `{}`'s messages queue up past the edge's capacity (up to {} per edge, counted as `spilled`); a longer hold-back ends the run as a deadlock. If time order is not needed here, `merge = \"arrival\"`",
                name(other),
                crate::channel::MAX_OVERFLOW
            )),
        );
    }
    out
}

type Specs = Vec<Option<Arc<OperatorSpec>>>;

/// Pass 1: every node's operator exists.
fn operators_pass(def: &GraphDef, registry: &Registry, diags: &mut Vec<Diagnostic>) -> Specs {
    (def.nodes.iter())
        .map(|n| {
            let spec = registry.get(&n.operator).cloned();
            if spec.is_none() {
                diags.push(
                    Diagnostic::error(
                        "unknown-operator",
                        format!("unknown operator `{}`", n.operator),
                    )
                    .label(n.operator_span.clone(), "no operator with this name")
                    .help_opt(did_you_mean(&n.operator, registry.names()))
                    .help("`sonarflow operators` lists every operator"),
                );
            }
            spec
        })
        .collect()
}

/// Pass 2: every node's configuration builds (and `rate` is only on sources).
fn configs_pass(
    def: &GraphDef,
    specs: &Specs,
    registry: &Registry,
    diags: &mut Vec<Diagnostic>,
) -> Vec<Option<NodeImpl>> {
    let types = registry.message_types();
    let mut imps = Vec::with_capacity(def.nodes.len());
    for (n, spec) in def.nodes.iter().zip(specs) {
        imps.push(spec.as_ref().and_then(|s| build_node(n, s, &types, diags)));
        if let (Some(spec), Some((_, span))) = (spec, &n.rate) {
            if spec.kind != Kind::Source {
                diags.push(
                    Diagnostic::error("bad-value", "`rate` applies to sources only").label(
                        span.clone(),
                        format!("`{}` is a {}", spec.name, spec.kind.as_str()),
                    ),
                );
            }
        }
    }
    imps
}

/// The output ports of each node: declared, or chosen by its configuration.
fn output_ports(specs: &Specs, imps: &[Option<NodeImpl>]) -> Vec<Vec<PortSpec>> {
    specs
        .iter()
        .zip(imps)
        .map(|(s, imp)| {
            imp.as_ref()
                .and_then(|i| i.dynamic_outputs())
                .or_else(|| s.as_ref().map(|s| s.outputs.clone()))
                .unwrap_or_default()
        })
        .collect()
}

/// The resolved edges, with the declaration each came from.
struct Wiring {
    edges: Vec<PlannedEdge>,
    declared: Vec<super::def::EdgeDef>,
}

/// Pass 3: every edge names a node and ports that exist; inputs are fed once (unless they take
/// many) and none required is left unconnected.
fn edges_pass(
    def: &GraphDef,
    specs: &Specs,
    outs: &[Vec<PortSpec>],
    diags: &mut Vec<Diagnostic>,
) -> Wiring {
    let index: HashMap<&str, usize> = (def.nodes.iter().enumerate())
        .map(|(i, n)| (n.id.as_str(), i))
        .collect();
    let mut wiring = Wiring {
        edges: Vec::new(),
        declared: Vec::new(),
    };
    let mut fed: HashMap<(usize, usize), usize> = HashMap::new();
    for (ni, n) in def.nodes.iter().enumerate() {
        let Some(spec) = &specs[ni] else { continue };
        for input in &n.inputs {
            let Some((pi, port)) = spec.input(&input.port) else {
                diags.push(unknown_input(spec, input));
                continue;
            };
            for e in &input.edges {
                let count = fed.entry((ni, pi)).or_insert(0);
                *count += 1;
                if *count > 1 && !port.many {
                    diags.push(
                        Diagnostic::error(
                            "input-fed-twice",
                            format!("input `{}.{}` is fed more than once", n.id, input.port),
                        )
                        .label(e.span.clone(), "another source for the same input")
                        .label(input.port_span.clone(), "this input takes one edge")
                        .help("put a merging operator in between, or feed another input"),
                    );
                    continue;
                }
                let Some(&src) = index.get(e.from_node.as_str()) else {
                    diags.push(
                        Diagnostic::error(
                            "unknown-node",
                            format!("unknown node `{}`", e.from_node),
                        )
                        .label(e.from_span.clone(), "no node with this id")
                        .help_opt(did_you_mean(
                            &e.from_node,
                            def.nodes.iter().map(|n| n.id.as_str()),
                        )),
                    );
                    continue;
                };
                let Some(src_spec) = &specs[src] else {
                    continue;
                };
                let Some(po) = outs[src].iter().position(|p| p.name == e.from_port) else {
                    diags.push(unknown_output(e, src_spec, &outs[src]));
                    continue;
                };
                wiring.edges.push(PlannedEdge {
                    from: (src, po),
                    to: (ni, pi),
                    capacity: e.capacity,
                    policy: e.policy,
                    feedback: e.feedback,
                });
                wiring.declared.push(e.clone());
            }
        }
        for (pi, port) in spec.inputs.iter().enumerate() {
            if !fed.contains_key(&(ni, pi)) && !port.optional {
                diags.push(
                    Diagnostic::error(
                        "unconnected-input",
                        format!("input `{}.{}` is not connected", n.id, port.name),
                    )
                    .label(
                        n.id_span.clone(),
                        format!("`{}` needs input `{}`", spec.name, port.name),
                    )
                    .help(format!(
                        "add `inputs.{} = \"NODE.PORT\"` ({})",
                        port.name,
                        port.ty.describe()
                    )),
                );
            }
        }
    }
    wiring
}

fn unknown_input(spec: &OperatorSpec, input: &super::def::InputDef) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-port",
        format!("`{}` has no input `{}`", spec.name, input.port),
    )
    .label(input.port_span.clone(), "no such input");
    if spec.inputs.is_empty() {
        d.help(format!(
            "`{}` is a {} and takes no inputs",
            spec.name,
            spec.kind.as_str()
        ))
    } else {
        d.help_opt(did_you_mean(
            &input.port,
            spec.inputs.iter().map(|p| p.name),
        ))
        .help(format!(
            "its inputs are {}",
            port_list(spec.inputs.iter().map(|p| p.name))
        ))
    }
}

fn unknown_output(e: &super::def::EdgeDef, src: &OperatorSpec, outs: &[PortSpec]) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-port",
        format!(
            "node `{}` ({}) has no output `{}`",
            e.from_node, src.name, e.from_port
        ),
    )
    .label(e.from_span.clone(), "no such output");
    if outs.is_empty() {
        d.help(format!("`{}` is a sink and has no outputs", src.name))
    } else {
        d.help_opt(did_you_mean(&e.from_port, outs.iter().map(|p| p.name)))
            .help(format!(
                "its outputs are {}",
                port_list(outs.iter().map(|p| p.name))
            ))
    }
}

/// Pass 4: no cycle but through edges marked `feedback`.
fn cycles_pass(def: &GraphDef, wiring: &Wiring, diags: &mut Vec<Diagnostic>) {
    let edges = &wiring.edges;
    let Some(cycle) = find_cycle(def.nodes.len(), edges) else {
        return;
    };
    let names: Vec<&str> = (cycle.iter())
        .map(|&e| def.nodes[edges[e].from.0].id.as_str())
        .collect();
    let last = *cycle.last().unwrap_or(&0);
    let path = names
        .iter()
        .chain(std::iter::once(&names[0]))
        .copied()
        .collect::<Vec<_>>()
        .join(" -> ");
    diags.push(
        Diagnostic::error("cycle", format!("the graph has a cycle: {path}"))
            .label(
                wiring.declared[last].span.clone(),
                "this edge closes the cycle",
            )
            .help("mark an edge `{ from = \"...\", feedback = true }` if the loop is intended"),
    );
}

/// The message type of every port, where it can be known.
struct Types {
    outputs: Vec<Vec<Option<MsgType>>>,
    inputs: Vec<Vec<Option<MsgType>>>,
}

/// Pass 5: types flow along the edges (generic ports take theirs from what feeds them) and
/// every edge carries what its input takes.
fn types_pass(
    def: &GraphDef,
    specs: &Specs,
    imps: &[Option<NodeImpl>],
    outs: &[Vec<PortSpec>],
    wiring: &Wiring,
    diags: &mut Vec<Diagnostic>,
) -> Types {
    let types = propagate_types(specs, imps, outs, &wiring.edges);
    for (e, declared) in wiring.edges.iter().zip(&wiring.declared) {
        let Some(dst_spec) = &specs[e.to.0] else {
            continue;
        };
        let Some(have) = types.outputs[e.from.0][e.from.1] else {
            continue;
        };
        let dst_port = &dst_spec.inputs[e.to.1];
        let want = match dst_port.ty {
            PortType::Is(t) => Some(t),
            // A generic input is bound by its first edge; later edges must agree.
            PortType::SameAs(_) | PortType::FromConfig => types.inputs[e.to.0][e.to.1],
            PortType::Any => None,
        };
        let Some(want) = want.filter(|w| *w != have) else {
            continue;
        };
        let ids = |i: usize| def.nodes[i].id.as_str();
        let src = format!("{}.{}", ids(e.from.0), outs[e.from.0][e.from.1].name);
        let dst = format!("{}.{}", ids(e.to.0), dst_port.name);
        diags.push(
            Diagnostic::error(
                "type-mismatch",
                format!(
                    "type mismatch: output `{src}` gives `{}`, input `{dst}` takes `{}`",
                    have.name, want.name
                ),
            )
            .label(
                declared.from_span.clone(),
                format!("`{src}` is `{}`", have.name),
            )
            .help(format!(
                "`{}` ({}) input `{}` takes `{}`; connect an output of that type",
                ids(e.to.0),
                dst_spec.name,
                dst_port.name,
                want.name
            )),
        );
    }
    types
}

/// Resolves port types from the declared ones along the edges: an input takes the type of its
/// first typed edge, a `SameAs` output the type of its input. A worklist visits each node again
/// only when one of its inputs gained a type, so the work is linear in the graph's size.
fn propagate_types(
    specs: &Specs,
    imps: &[Option<NodeImpl>],
    outs: &[Vec<PortSpec>],
    edges: &[PlannedEdge],
) -> Types {
    let mut t = Types {
        outputs: outs.iter().map(|o| vec![None; o.len()]).collect(),
        inputs: (specs.iter())
            .map(|s| {
                s.as_ref()
                    .map(|s| vec![None; s.inputs.len()])
                    .unwrap_or_default()
            })
            .collect(),
    };
    let mut from_node: Vec<Vec<usize>> = vec![Vec::new(); specs.len()];
    for (i, e) in edges.iter().enumerate() {
        from_node[e.from.0].push(i);
    }
    let mut work: Vec<usize> = (0..specs.len()).collect();
    let mut queued = vec![true; specs.len()];
    while let Some(ni) = work.pop() {
        queued[ni] = false;
        let Some(spec) = &specs[ni] else { continue };
        for (po, port) in outs[ni].iter().enumerate() {
            if t.outputs[ni][po].is_some() {
                continue;
            }
            t.outputs[ni][po] = match port.ty {
                PortType::Is(ty) => Some(ty),
                PortType::SameAs(input) => spec.input(input).and_then(|(pi, _)| t.inputs[ni][pi]),
                PortType::FromConfig => imps[ni].as_ref().and_then(|i| i.output_type(port.name)),
                PortType::Any => None,
            };
        }
        for &ei in &from_node[ni] {
            let e = &edges[ei];
            let Some(ty) = t.outputs[e.from.0][e.from.1] else {
                continue;
            };
            if t.inputs[e.to.0][e.to.1].is_none() {
                t.inputs[e.to.0][e.to.1] = Some(ty);
                if !queued[e.to.0] {
                    queued[e.to.0] = true;
                    work.push(e.to.0);
                }
            }
        }
    }
    t
}

fn port_list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    names
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn build_node(
    n: &NodeDef,
    spec: &OperatorSpec,
    types: &std::collections::BTreeMap<&'static str, MsgType>,
    diags: &mut Vec<Diagnostic>,
) -> Option<NodeImpl> {
    let ctx = BuildContext {
        node: n.id.clone(),
        types: types.clone(),
        base_dir: n.base_dir.clone(),
    };
    let de = toml::de::ValueDeserializer::from(n.params.clone());
    match (spec.build)(de, &ctx) {
        Ok(imp) => Some(imp),
        Err(BuildError::Config { message, span }) => {
            let params = spec.params();
            let names: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
            let (code, help) = classify_config_error(&message, &names);
            let mut d =
                Diagnostic::error(code, format!("node `{}` ({}): {message}", n.id, spec.name));
            let span = span.unwrap_or(n.id_span.clone());
            // A missing field has no span of its own: point at the node.
            let span = if code == "missing-parameter" {
                n.id_span.clone()
            } else {
                span
            };
            d = d.label(span, label_for(code)).help_opt(help);
            d = d.help(format!(
                "`sonarflow operators {}` lists its parameters",
                spec.name
            ));
            diags.push(d);
            None
        }
        Err(BuildError::Invalid(e)) => {
            let d = Diagnostic::error(
                "invalid-config",
                format!("node `{}` ({}): {e}", n.id, spec.name),
            );
            // Point at the key's value where the graph sets it; a default that was refused
            // (or a refusal of the whole node) points at the node.
            let d = match e.key.as_deref() {
                Some(key) => match key_span(&n.params, key) {
                    Some(span) => d.label(span, "invalid value"),
                    None => d
                        .label(n.id_span.clone(), format!("`{key}` takes its default here"))
                        .help(format!("set `{key}` in this node")),
                },
                None => d.label(n.id_span.clone(), "in this node"),
            };
            diags.push(d);
            None
        }
    }
}

/// The span of the value of `key` (dotted for nested tables) in a node's parameters.
fn key_span(params: &Value, key: &str) -> Option<std::ops::Range<usize>> {
    let mut value = params;
    for part in key.split('.') {
        value = value.get_ref().get(part)?;
    }
    Some(value.span())
}

fn label_for(code: &str) -> &'static str {
    match code {
        "unknown-parameter" => "unknown parameter",
        "missing-parameter" => "required parameter missing",
        "parameter-type" => "wrong type",
        _ => "invalid value",
    }
}

fn classify_config_error(message: &str, names: &[&str]) -> (&'static str, Option<String>) {
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let field = rest.split('`').next().unwrap_or("");
        let help = did_you_mean(field, names.iter().copied()).or_else(|| {
            (!names.is_empty())
                .then(|| format!("parameters are {}", port_list(names.iter().copied())))
        });
        return ("unknown-parameter", help);
    }
    if message.starts_with("missing field `") {
        return ("missing-parameter", None);
    }
    if message.starts_with("invalid type") {
        return ("parameter-type", None);
    }
    ("invalid-parameter", None)
}

/// A cycle of non-feedback edges, as the edge indices along it. Depth-first without recursion,
/// so a graph of any depth is searched without overflowing the stack.
fn find_cycle(n: usize, edges: &[PlannedEdge]) -> Option<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, e) in edges.iter().enumerate() {
        if !e.feedback {
            out[e.from.0].push(i);
        }
    }
    // 0 unvisited, 1 on the path, 2 done
    let mut state = vec![0u8; n];
    for root in 0..n {
        if state[root] != 0 {
            continue;
        }
        // (node, next out-edge to look at); `path` holds the edges taken to reach the top.
        let mut stack: Vec<(usize, usize)> = vec![(root, 0)];
        let mut path: Vec<usize> = Vec::new();
        state[root] = 1;
        while let Some(&mut (v, ref mut next)) = stack.last_mut() {
            let Some(&ei) = out[v].get(*next) else {
                state[v] = 2;
                stack.pop();
                path.pop();
                continue;
            };
            *next += 1;
            let w = edges[ei].to.0;
            match state[w] {
                1 => {
                    path.push(ei);
                    let start = path.iter().position(|&p| edges[p].from.0 == w).unwrap_or(0);
                    return Some(path[start..].to_vec());
                }
                0 => {
                    state[w] = 1;
                    path.push(ei);
                    stack.push((w, 0));
                }
                _ => {}
            }
        }
    }
    None
}
