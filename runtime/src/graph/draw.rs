//! Drawing a graph as Graphviz dot or Mermaid.

use super::Plan;
use crate::channel::Policy;

fn edge_label(plan: &Plan, e: &super::PlannedEdge) -> String {
    let from = plan.nodes[e.from.0].outputs[e.from.1].name;
    let to = plan.nodes[e.to.0].spec.inputs[e.to.1].name;
    let mut label = format!("{from} → {to}: {}", plan.edge_type(e));
    match e.policy {
        Policy::Block => {}
        Policy::DropOldest => label.push_str(&format!(" [drop_oldest {}]", e.capacity)),
        Policy::Latest => label.push_str(" [latest]"),
    }
    if e.feedback {
        label.push_str(" [feedback]");
    }
    label
}

/// Graphviz dot.
pub fn to_dot(plan: &Plan) -> String {
    let mut s = format!(
        "digraph \"{}\" {{\n  rankdir=LR;\n  node [shape=box, fontname=\"monospace\"];\n",
        plan.name
    );
    for n in &plan.nodes {
        let shape = match n.spec.kind {
            crate::operator::Kind::Source => "invhouse",
            crate::operator::Kind::Sink => "house",
            crate::operator::Kind::Transform => "box",
        };
        s.push_str(&format!(
            "  \"{}\" [label=\"{}\\n{}\", shape={shape}];\n",
            n.id, n.id, n.spec.name
        ));
    }
    for e in &plan.edges {
        let style = if e.feedback { ", style=dashed" } else { "" };
        s.push_str(&format!(
            "  \"{}\" -> \"{}\" [label=\"{}\"{style}];\n",
            plan.nodes[e.from.0].id,
            plan.nodes[e.to.0].id,
            edge_label(plan, e)
        ));
    }
    s.push_str("}\n");
    s
}

/// Mermaid flowchart.
pub fn to_mermaid(plan: &Plan) -> String {
    let mut s = String::from("flowchart LR\n");
    for n in &plan.nodes {
        let (open, close) = match n.spec.kind {
            crate::operator::Kind::Source => ("([", "])"),
            crate::operator::Kind::Sink => ("[[", "]]"),
            crate::operator::Kind::Transform => ("[", "]"),
        };
        s.push_str(&format!(
            "  {}{open}\"{}<br/><small>{}</small>\"{close}\n",
            n.id, n.id, n.spec.name
        ));
    }
    for e in &plan.edges {
        let arrow = if e.feedback { "-.->" } else { "-->" };
        s.push_str(&format!(
            "  {} {arrow}|\"{}\"| {}\n",
            plan.nodes[e.from.0].id,
            edge_label(plan, e),
            plan.nodes[e.to.0].id
        ));
    }
    s
}
