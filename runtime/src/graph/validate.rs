//! From a [`GraphDef`] to a runnable [`Plan`]: operators looked up, configurations built,
//! edges resolved, types checked, cycles and loose ends found. Every problem becomes a
//! [`Diagnostic`] pointing into the graph file; nothing runs until there are none.

use super::diagnostic::{did_you_mean, Diagnostic};
use super::load::{GraphDef, NodeDef};
use crate::clock::{ClockMode, Rate};
use crate::exec::{Merge, Policy};
use crate::message::MsgType;
use crate::operator::{BuildContext, BuildError, Kind, NodeImpl, OperatorSpec, PortType, Registry};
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
    pub outputs: Vec<crate::operator::PortSpec>,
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

/// Looks up operators, builds every node from its configuration and checks the wiring.
pub fn plan(def: GraphDef, registry: &Registry) -> Result<Plan, Vec<Diagnostic>> {
    let mut diags = Vec::new();
    let ids: Vec<&str> = def.nodes.iter().map(|n| n.id.as_str()).collect();
    let index: HashMap<&str, usize> = ids.iter().enumerate().map(|(i, id)| (*id, i)).collect();

    // Operators.
    let specs: Vec<Option<Arc<OperatorSpec>>> = def
        .nodes
        .iter()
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
        .collect();

    // Configurations.
    let mut imps: Vec<Option<NodeImpl>> = Vec::new();
    let types = registry.message_types();
    for (n, spec) in def.nodes.iter().zip(&specs) {
        imps.push(
            spec.as_ref()
                .and_then(|s| build_node(n, s, &types, &mut diags)),
        );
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

    // Output ports of each node (declared, or chosen by its configuration).
    let outs: Vec<Vec<crate::operator::PortSpec>> = specs
        .iter()
        .zip(&imps)
        .map(|(s, imp)| {
            imp.as_ref()
                .and_then(|i| i.dynamic_outputs())
                .or_else(|| s.as_ref().map(|s| s.outputs.clone()))
                .unwrap_or_default()
        })
        .collect();

    // Edges.
    let mut edges = Vec::new();
    let mut edge_spans = Vec::new();
    let mut fed: HashMap<(usize, usize), usize> = HashMap::new();
    for (ni, n) in def.nodes.iter().enumerate() {
        let Some(spec) = &specs[ni] else { continue };
        for input in &n.inputs {
            let Some((pi, port)) = spec.input(&input.port) else {
                let d = Diagnostic::error(
                    "unknown-port",
                    format!("`{}` has no input `{}`", spec.name, input.port),
                )
                .label(input.port_span.clone(), "no such input");
                let d = if spec.inputs.is_empty() {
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
                };
                diags.push(d);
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
                        .help_opt(did_you_mean(&e.from_node, ids.iter().copied())),
                    );
                    continue;
                };
                let Some(src_spec) = &specs[src] else {
                    continue;
                };
                let Some(po) = outs[src].iter().position(|p| p.name == e.from_port) else {
                    let d = Diagnostic::error(
                        "unknown-port",
                        format!(
                            "node `{}` ({}) has no output `{}`",
                            e.from_node, src_spec.name, e.from_port
                        ),
                    )
                    .label(e.from_span.clone(), "no such output");
                    let d = if outs[src].is_empty() {
                        d.help(format!("`{}` is a sink and has no outputs", src_spec.name))
                    } else {
                        d.help_opt(did_you_mean(&e.from_port, outs[src].iter().map(|p| p.name)))
                            .help(format!(
                                "its outputs are {}",
                                port_list(outs[src].iter().map(|p| p.name))
                            ))
                    };
                    diags.push(d);
                    continue;
                };
                edges.push(super::PlannedEdge {
                    from: (src, po),
                    to: (ni, pi),
                    capacity: e.capacity,
                    policy: e.policy,
                    feedback: e.feedback,
                });
                edge_spans.push(e.clone());
            }
        }
        // Inputs left unconnected.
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

    // Cycles (feedback edges excepted).
    if let Some(cycle) = find_cycle(def.nodes.len(), &edges) {
        let names: Vec<&str> = cycle.iter().map(|&e| ids[edges[e].from.0]).collect();
        let last = *cycle.last().unwrap_or(&0);
        let path = names
            .iter()
            .chain(std::iter::once(&names[0]))
            .copied()
            .collect::<Vec<_>>()
            .join(" -> ");
        diags.push(
            Diagnostic::error("cycle", format!("the graph has a cycle: {path}"))
                .label(edge_spans[last].span.clone(), "this edge closes the cycle")
                .help("mark an edge `{ from = \"...\", feedback = true }` if the loop is intended"),
        );
    }

    // Types.
    let mut output_types: Vec<Vec<Option<MsgType>>> =
        outs.iter().map(|o| vec![None; o.len()]).collect();
    let mut input_types: Vec<Vec<Option<MsgType>>> = specs
        .iter()
        .map(|s| {
            s.as_ref()
                .map(|s| vec![None; s.inputs.len()])
                .unwrap_or_default()
        })
        .collect();
    for _ in 0..=def.nodes.len() {
        let mut changed = false;
        for e in &edges {
            if let Some(t) = output_types[e.from.0][e.from.1] {
                if input_types[e.to.0][e.to.1].is_none() {
                    input_types[e.to.0][e.to.1] = Some(t);
                    changed = true;
                }
            }
        }
        for (ni, spec) in specs.iter().enumerate() {
            let Some(spec) = spec else { continue };
            for (po, port) in outs[ni].iter().enumerate() {
                if output_types[ni][po].is_some() {
                    continue;
                }
                let t = match port.ty {
                    PortType::Is(t) => Some(t),
                    PortType::SameAs(input) => {
                        spec.input(input).and_then(|(pi, _)| input_types[ni][pi])
                    }
                    PortType::FromConfig => {
                        imps[ni].as_ref().and_then(|i| i.output_type(port.name))
                    }
                    PortType::Any => None,
                };
                if t.is_some() {
                    output_types[ni][po] = t;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    for (e, def_edge) in edges.iter().zip(&edge_spans) {
        let (Some(_), Some(dst_spec)) = (&specs[e.from.0], &specs[e.to.0]) else {
            continue;
        };
        let Some(have) = output_types[e.from.0][e.from.1] else {
            continue;
        };
        let dst_port = &dst_spec.inputs[e.to.1];
        let want = match dst_port.ty {
            PortType::Is(t) => Some(t),
            // A generic input is bound by its first edge; later edges must agree.
            PortType::SameAs(_) | PortType::FromConfig => input_types[e.to.0][e.to.1],
            PortType::Any => None,
        };
        if let Some(want) = want {
            if want != have {
                let src = format!("{}.{}", ids[e.from.0], outs[e.from.0][e.from.1].name);
                let dst = format!("{}.{}", ids[e.to.0], dst_port.name);
                diags.push(
                    Diagnostic::error(
                        "type-mismatch",
                        format!(
                            "type mismatch: output `{src}` gives `{}`, input `{dst}` takes `{}`",
                            have.name, want.name
                        ),
                    )
                    .label(
                        def_edge.from_span.clone(),
                        format!("`{src}` is `{}`", have.name),
                    )
                    .help(format!(
                        "`{}` ({}) input `{}` takes `{}`; connect an output of that type",
                        ids[e.to.0], dst_spec.name, dst_port.name, want.name
                    )),
                );
            }
        }
    }

    if !diags.is_empty() {
        return Err(diags);
    }
    let nodes = def
        .nodes
        .into_iter()
        .zip(specs)
        .zip(imps)
        .zip(output_types.into_iter().zip(input_types))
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
    Ok(Plan {
        name: def.name,
        description: def.description,
        clock: def.clock,
        nodes,
        edges,
    })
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
        Err(BuildError::Invalid(message)) => {
            diags.push(
                Diagnostic::error(
                    "invalid-config",
                    format!("node `{}` ({}): {message}", n.id, spec.name),
                )
                .label(n.id_span.clone(), "in this node"),
            );
            None
        }
    }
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

/// A cycle of non-feedback edges, as the edge indices along it.
fn find_cycle(n: usize, edges: &[super::PlannedEdge]) -> Option<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, e) in edges.iter().enumerate() {
        if !e.feedback {
            out[e.from.0].push(i);
        }
    }
    // 0 unvisited, 1 on stack, 2 done
    let mut state = vec![0u8; n];
    let mut path: Vec<usize> = Vec::new();
    fn dfs(
        v: usize,
        out: &[Vec<usize>],
        edges: &[super::PlannedEdge],
        state: &mut [u8],
        path: &mut Vec<usize>,
    ) -> Option<Vec<usize>> {
        state[v] = 1;
        for &ei in &out[v] {
            let w = edges[ei].to.0;
            path.push(ei);
            if state[w] == 1 {
                let start = path.iter().position(|&p| edges[p].from.0 == w).unwrap_or(0);
                return Some(path[start..].to_vec());
            }
            if state[w] == 0 {
                if let Some(c) = dfs(w, out, edges, state, path) {
                    return Some(c);
                }
            }
            path.pop();
        }
        state[v] = 2;
        None
    }
    for v in 0..n {
        if state[v] == 0 {
            if let Some(c) = dfs(v, &out, edges, &mut state, &mut path) {
                return Some(c);
            }
        }
    }
    None
}
