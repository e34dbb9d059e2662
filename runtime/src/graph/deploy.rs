//! Deployments: one graph over several hosts.
//!
//! A graph may declare `[hosts.NAME]` tables and place each node with `host = "NAME"`.
//! [`GraphDef::for_host`] cuts out one host's part: its own nodes, plus a bridge pair for every
//! edge whose ends are on different hosts, a publisher on the producing host and a subscriber
//! on the consuming one, both named after the output they carry:
//!
//! ```text
//! key expression  sonarflow/{deployment}/{node}/{port}
//! ```
//!
//! The runtime knows nothing of the transport: it is given the names of the two bridge
//! operators and hands them the key, the message type, the host's session table and the
//! edge's `link` table as parameters, with their spans, so a bad setting is reported at its
//! place in the graph file.

use super::def::{EdgeDef, GraphDef, HostDef, InputDef, NodeDef, Value, DEFAULT_CAPACITY};
use super::diagnostic::{did_you_mean, Diagnostic, Span};
use crate::channel::{Merge, Policy};
use crate::message::MsgType;
use crate::operator::Registry;
use crate::ports::PortType;
use std::collections::BTreeMap;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The operators that carry edges between hosts.
pub struct Bridge<'a> {
    /// Takes `in` (any type) and publishes it.
    pub publish: &'a str,
    /// Subscribes and emits on `out`.
    pub subscribe: &'a str,
    /// Operators that talk to the transport themselves and get the host's session table as
    /// their `session` parameter unless they set one.
    pub session_users: &'a [&'a str],
    /// The keys of an edge's `link` table that its subscriber takes (the rest are the
    /// publisher's, and are checked there).
    pub subscriber_link_keys: &'a [&'a str],
}

/// The name of a graph as a key-expression chunk (other characters become `_`).
pub fn deployment_name(graph: &str) -> String {
    let s: String = graph
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "graph".into()
    } else {
        s
    }
}

/// The key expression of the output `node.port` of `deployment`.
pub fn key_expr(deployment: &str, node: &str, port: &str) -> String {
    format!("sonarflow/{deployment}/{node}/{port}")
}

/// An output with consumers on other hosts.
struct Crossing {
    node: String,
    port: String,
    host: String,
    ty: MsgType,
    link: Option<Value>,
    span: Span,
    /// Hosts that consume it.
    to_hosts: Vec<String>,
}

impl GraphDef {
    /// Whether the graph declares hosts.
    pub fn is_deployment(&self) -> bool {
        !self.hosts.is_empty()
    }

    fn host(&self, name: &str) -> Option<&HostDef> {
        self.hosts.iter().find(|h| h.name == name)
    }

    /// Placement problems: nodes without a host or with an unknown one, `link` tables on
    /// edges that stay in one process.
    pub fn check_placement(&self) -> Vec<Diagnostic> {
        let mut diags = Vec::new();
        let names: Vec<&str> = self.hosts.iter().map(|h| h.name.as_str()).collect();
        for n in &self.nodes {
            match (&n.placement, self.hosts.is_empty()) {
                (Some((h, span)), true) => diags.push(
                    Diagnostic::error(
                        "unknown-host",
                        format!(
                            "node `{}` is placed on host `{h}`, but no hosts are declared",
                            n.id
                        ),
                    )
                    .label(span.clone(), "no such host")
                    .help(format!(
                        "declare it: `[hosts.{h}]` with its session settings"
                    )),
                ),
                (Some((h, span)), false) if self.host(h).is_none() => diags.push(
                    Diagnostic::error("unknown-host", format!("unknown host `{h}`"))
                        .label(span.clone(), "no such host")
                        .help_opt(did_you_mean(h, names.iter().copied()))
                        .help(format!("the hosts are {}", quoted(&names))),
                ),
                (None, false) => diags.push(
                    Diagnostic::error("unplaced-node", format!("node `{}` has no host", n.id))
                        .label(n.id_span.clone(), "place this node")
                        .help(format!(
                            "add `host = \"...\"`: the graph declares hosts {}",
                            quoted(&names)
                        )),
                ),
                _ => {}
            }
        }
        for n in &self.nodes {
            for i in &n.inputs {
                for e in &i.edges {
                    let Some(link) = &e.link else { continue };
                    let src_host = self
                        .nodes
                        .iter()
                        .find(|s| s.id == e.from_node)
                        .and_then(|s| s.placement.as_ref().map(|p| p.0.as_str()));
                    let dst_host = n.placement.as_ref().map(|p| p.0.as_str());
                    if src_host.is_none() || src_host == dst_host {
                        diags.push(
                            Diagnostic::error(
                                "bad-link",
                                "`link` options apply to edges between hosts",
                            )
                            .label(link.span(), "this edge stays in one process")
                            .help("remove `link`, or place the two nodes on different hosts"),
                        );
                    }
                }
            }
        }
        diags
    }

    /// The part of the deployment that runs on `host`: its nodes, and bridges for the edges
    /// that cross to or from other hosts. `host_span` points at where the host was asked for.
    pub fn for_host(
        mut self,
        host: &str,
        host_span: Span,
        registry: &Registry,
        bridge: &Bridge,
    ) -> Result<GraphDef, Vec<Diagnostic>> {
        let local = self.chosen_host(host, host_span)?;
        let mut diags = self.check_placement();
        if !diags.is_empty() {
            return Err(diags);
        }
        let deployment = deployment_name(&self.name);
        let crossings = self.crossings(registry, &mut diags);
        if !diags.is_empty() {
            return Err(diags);
        }
        let base_dir = (self.nodes.first())
            .map(|n| n.base_dir.clone())
            .unwrap_or_default();
        let mut nodes = self.local_nodes(host, &local, bridge);
        for c in &crossings {
            let key = key_expr(&deployment, &c.node, &c.port);
            let mut params = DeTable::new();
            put_str(&mut params, "key", &key, &c.span);
            put_str(&mut params, "type", c.ty.name, &c.span);
            params.insert(
                Spanned::new(local.name_span.clone(), "session".into()),
                local.params.clone(),
            );
            let subscribing = c.host != host;
            if let Some(link) = &c.link {
                let mut link = link.clone();
                if let (true, DeValue::Table(t)) = (subscribing, link.get_mut()) {
                    let mut kept = DeTable::new();
                    for (k, v) in std::mem::take(t) {
                        if bridge.subscriber_link_keys.contains(&k.get_ref().as_ref()) {
                            kept.insert(k, v);
                        }
                    }
                    *t = kept;
                }
                params.insert(Spanned::new(link.span(), "link".into()), link);
            }
            let node = |id, operator: &str, params, inputs| NodeDef {
                id,
                id_span: c.span.clone(),
                operator: operator.into(),
                operator_span: c.span.clone(),
                params: Spanned::new(c.span.clone(), DeValue::Table(params)),
                inputs,
                rate: None,
                merge: Merge::Time,
                merge_span: None,
                placement: Some((host.into(), c.span.clone())),
                base_dir: base_dir.clone(),
            };
            if c.host == host {
                let input = publisher_input(c);
                nodes.push(node(
                    publisher_id(&c.node, &c.port),
                    bridge.publish,
                    params,
                    vec![input],
                ));
            } else if c.to_hosts.iter().any(|h| h == host) {
                put_str(&mut params, "from_host", &c.host, &c.span);
                nodes.push(node(
                    subscriber_id(&c.node, &c.port),
                    bridge.subscribe,
                    params,
                    Vec::new(),
                ));
            }
        }
        self.nodes = nodes;
        Ok(self)
    }

    /// The `[hosts.NAME]` table of `--host NAME`.
    fn chosen_host(&self, host: &str, host_span: Span) -> Result<HostDef, Vec<Diagnostic>> {
        let names: Vec<&str> = self.hosts.iter().map(|h| h.name.as_str()).collect();
        if self.hosts.is_empty() {
            return Err(vec![Diagnostic::error(
                "unknown-host",
                format!("`--host {host}`, but the graph declares no hosts"),
            )
            .label(host_span, "no hosts to choose from")
            .help("run without `--host`, or declare `[hosts.NAME]` tables")]);
        }
        self.host(host).cloned().ok_or_else(|| {
            vec![
                Diagnostic::error("unknown-host", format!("unknown host `{host}`"))
                    .label(host_span, "no such host")
                    .help_opt(did_you_mean(host, names.iter().copied()))
                    .help(format!("the hosts are {}", quoted(&names))),
            ]
        })
    }

    /// The nodes placed on `host`, their inputs from other hosts fed by subscribers, and the
    /// host's session given to the nodes that open one.
    fn local_nodes(&mut self, host: &str, local: &HostDef, bridge: &Bridge) -> Vec<NodeDef> {
        let hosts: BTreeMap<String, Option<String>> = (self.nodes.iter())
            .map(|n| (n.id.clone(), n.placement.as_ref().map(|p| p.0.clone())))
            .collect();
        let mut nodes: Vec<NodeDef> = Vec::new();
        for mut n in std::mem::take(&mut self.nodes) {
            if n.placement.as_ref().map(|p| p.0.as_str()) != Some(host) {
                continue;
            }
            for input in &mut n.inputs {
                for e in &mut input.edges {
                    let src_host = hosts.get(&e.from_node).cloned().flatten();
                    if src_host.as_deref() != Some(host) {
                        e.from_node = subscriber_id(&e.from_node, &e.from_port);
                        e.from_port = "out".into();
                        e.link = None;
                    }
                }
            }
            if bridge.session_users.contains(&n.operator.as_str()) {
                if let DeValue::Table(t) = n.params.get_mut() {
                    if !t.contains_key("session") {
                        t.insert(
                            Spanned::new(local.name_span.clone(), "session".into()),
                            local.params.clone(),
                        );
                    }
                }
            }
            nodes.push(n);
        }
        nodes
    }

    /// Every output with a consumer on another host, with the type it carries.
    fn crossings(&self, registry: &Registry, diags: &mut Vec<Diagnostic>) -> Vec<Crossing> {
        let mut out: Vec<Crossing> = Vec::new();
        for n in &self.nodes {
            let dst_host = n
                .placement
                .as_ref()
                .map(|p| p.0.clone())
                .unwrap_or_default();
            for input in &n.inputs {
                for e in &input.edges {
                    let Some(src) = self.nodes.iter().position(|s| s.id == e.from_node) else {
                        continue; // reported by validation
                    };
                    let src_host = self.nodes[src]
                        .placement
                        .as_ref()
                        .map(|p| p.0.clone())
                        .unwrap_or_default();
                    if src_host == dst_host {
                        continue;
                    }
                    if let Some(c) = out
                        .iter_mut()
                        .find(|c| c.node == e.from_node && c.port == e.from_port)
                    {
                        if !c.to_hosts.contains(&dst_host) {
                            c.to_hosts.push(dst_host.clone());
                        }
                        if let Some(link) = &e.link {
                            match &c.link {
                                None => c.link = Some(link.clone()),
                                Some(first) => diags.push(
                                    Diagnostic::error(
                                        "bad-link",
                                        format!(
                                            "output `{}.{}` has `link` options on two edges",
                                            e.from_node, e.from_port
                                        ),
                                    )
                                    .label(link.span(), "second `link`")
                                    .label(first.span(), "first `link`")
                                    .help("an output crosses to other hosts once: set its link options on one edge"),
                                ),
                            }
                        }
                        continue;
                    }
                    let ty = self
                        .static_type(registry, src, &e.from_port, 0)
                        .or_else(|| input_type(registry, n, &input.port))
                        .or_else(|| {
                            link_str(e.link.as_ref(), "type")
                                .and_then(|t| registry.message_types().get(t).copied())
                        });
                    let Some(ty) = ty else {
                        diags.push(
                            Diagnostic::error(
                                "unknown-link-type",
                                format!(
                                    "cannot tell which message type `{}.{}` carries to host `{dst_host}`",
                                    e.from_node, e.from_port
                                ),
                            )
                            .label(e.from_span.clone(), "this edge crosses hosts")
                            .help("name it: `{ from = \"...\", link = { type = \"TypeName\" } }`"),
                        );
                        continue;
                    };
                    out.push(Crossing {
                        node: e.from_node.clone(),
                        port: e.from_port.clone(),
                        host: src_host,
                        ty,
                        link: e.link.clone(),
                        span: e.from_span.clone(),
                        to_hosts: vec![dst_host.clone()],
                    });
                }
            }
        }
        out
    }

    /// The type of output `port` of node `node` as far as it follows from the operators'
    /// declarations and parameters, without building anything (a host cannot build the nodes
    /// of another: their files live there).
    fn static_type(
        &self,
        registry: &Registry,
        node: usize,
        port: &str,
        depth: usize,
    ) -> Option<MsgType> {
        if depth > self.nodes.len() {
            return None;
        }
        let n = &self.nodes[node];
        let spec = registry.get(&n.operator)?;
        let p = spec.outputs.iter().find(|p| p.name == port)?;
        match p.ty {
            PortType::Is(t) => Some(t),
            PortType::SameAs(input) => {
                let e = n.inputs.iter().find(|i| i.port == input)?.edges.first()?;
                let src = self.nodes.iter().position(|s| s.id == e.from_node)?;
                self.static_type(registry, src, &e.from_port, depth + 1)
            }
            PortType::FromConfig => match n.params.get_ref() {
                DeValue::Table(t) => match t.get("type").map(|v| v.get_ref()) {
                    Some(DeValue::String(name)) => {
                        registry.message_types().get(name.as_ref()).copied()
                    }
                    _ => None,
                },
                _ => None,
            },
            PortType::Any => None,
        }
    }
}

/// The id of the bridge node that publishes `node.port`.
/// The publisher's input: the crossing output, on a `block` edge (the publisher queues and
/// drops by itself, as its `congestion` option says).
fn publisher_input(c: &Crossing) -> InputDef {
    InputDef {
        port: "in".into(),
        port_span: c.span.clone(),
        edges: vec![EdgeDef {
            from_node: c.node.clone(),
            from_port: c.port.clone(),
            from_span: c.span.clone(),
            capacity: DEFAULT_CAPACITY,
            policy: Policy::Block,
            feedback: false,
            span: c.span.clone(),
            link: None,
        }],
    }
}

pub fn publisher_id(node: &str, port: &str) -> String {
    format!("{node}.{port}>link")
}

/// The id of the bridge node that receives `node.port`.
pub fn subscriber_id(node: &str, port: &str) -> String {
    format!("link>{node}.{port}")
}

fn input_type(registry: &Registry, n: &NodeDef, port: &str) -> Option<MsgType> {
    let spec = registry.get(&n.operator)?;
    match spec.input(port)?.1.ty {
        PortType::Is(t) => Some(t),
        _ => None,
    }
}

fn link_str<'a>(link: Option<&'a Value>, key: &str) -> Option<&'a str> {
    match link?.get_ref() {
        DeValue::Table(t) => match t.get(key)?.get_ref() {
            DeValue::String(s) => Some(s.as_ref()),
            _ => None,
        },
        _ => None,
    }
}

fn put_str(t: &mut DeTable<'static>, key: &'static str, value: &str, span: &Span) {
    t.insert(
        Spanned::new(span.clone(), key.into()),
        Spanned::new(span.clone(), DeValue::String(value.to_string().into())),
    );
}

fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::{load_graph_text, SourceMap};
    use std::path::Path;

    const BRIDGE: Bridge = Bridge {
        publish: "test.publish",
        subscribe: "test.subscribe",
        session_users: &[],
        subscriber_link_keys: &["queue"],
    };

    const GRAPH: &str = r#"
        [graph]
        name = "two hosts"
        [hosts.a]
        listen = ["tcp/127.0.0.1:1"]
        [hosts.b]
        connect = ["tcp/127.0.0.1:1"]
        [nodes.ticks]
        operator = "util.tick"
        host = "a"
        [nodes.copy]
        operator = "util.passthrough"
        host = "a"
        inputs.in = "ticks.out"
        [nodes.sink]
        operator = "util.null"
        host = "b"
        inputs.in = [{ from = "copy.out", link = { decimate = 2 } }, "ticks.out"]
    "#;

    fn registry() -> Registry {
        let mut r = Registry::new();
        crate::ops::register(&mut r);
        r
    }

    fn part(host: &str) -> GraphDef {
        let mut sources = SourceMap::new();
        let def = load_graph_text(Path::new("g.toml"), GRAPH.into(), &[], &mut sources).unwrap();
        def.for_host(host, 0..0, &registry(), &BRIDGE)
            .unwrap_or_else(|d| panic!("{}", d[0].render(&sources)))
    }

    fn param<'a>(n: &'a NodeDef, key: &str) -> Option<&'a DeValue<'static>> {
        match n.params.get_ref() {
            DeValue::Table(t) => t.get(key).map(|v| v.get_ref()),
            _ => None,
        }
    }

    #[test]
    fn the_producing_host_gets_a_publisher_per_crossing_output() {
        let a = part("a");
        let ids: Vec<&str> = a.nodes.iter().map(|n| n.id.as_str()).collect();
        assert_eq!(ids, ["ticks", "copy", "copy.out>link", "ticks.out>link"]);
        let p = &a.nodes[2];
        assert_eq!(p.operator, "test.publish");
        assert_eq!(p.inputs[0].edges[0].from_node, "copy");
        // `copy.out` is `SameAs(in)`: its type follows from `ticks.out`, without building.
        assert!(matches!(param(p, "type"), Some(DeValue::String(s)) if s == "Tick"));
        assert!(
            matches!(param(p, "key"), Some(DeValue::String(s)) if s == "sonarflow/two_hosts/copy/out")
        );
        assert!(param(p, "link").is_some(), "the edge's link table");
        assert!(param(p, "session").is_some(), "the host's session table");
        assert!(param(&a.nodes[3], "link").is_none());
    }

    #[test]
    fn the_consuming_host_gets_subscribers_in_place_of_remote_outputs() {
        let b = part("b");
        let ids: Vec<&str> = b.nodes.iter().map(|n| n.id.as_str()).collect();
        assert_eq!(ids, ["sink", "link>copy.out", "link>ticks.out"]);
        let from: Vec<(&str, &str)> = b.nodes[0].inputs[0]
            .edges
            .iter()
            .map(|e| (e.from_node.as_str(), e.from_port.as_str()))
            .collect();
        assert_eq!(from, [("link>copy.out", "out"), ("link>ticks.out", "out")]);
        assert!(b.nodes[0].inputs[0].edges.iter().all(|e| e.link.is_none()));
        let s = &b.nodes[1];
        assert_eq!(s.operator, "test.subscribe");
        assert!(matches!(param(s, "from_host"), Some(DeValue::String(h)) if h == "a"));
    }

    #[test]
    fn an_unknown_host_is_refused_with_a_suggestion() {
        let mut sources = SourceMap::new();
        let def = load_graph_text(Path::new("g.toml"), GRAPH.into(), &[], &mut sources).unwrap();
        let d = def.for_host("bb", 0..0, &registry(), &BRIDGE).unwrap_err();
        assert_eq!(d[0].code, "unknown-host");
        assert!(
            d[0].help.iter().any(|h| h.contains("`b`")),
            "{:?}",
            d[0].help
        );
    }
}
