//! `[record]`: recording edges without editing the nodes.

use super::def::{EdgeDef, GraphDef, InputDef, NodeDef, RecordDef, Value, DEFAULT_CAPACITY};
use super::diagnostic::{Diagnostic, Span};
use crate::channel::{Merge, Policy};
use std::path::{Path, PathBuf};
use toml::de::{DeTable, DeValue};
use toml::Spanned;

impl GraphDef {
    /// Adds a node of `operator` (a recorder such as `sink.mcap`) that writes `path` and takes
    /// `edges` (`node.port`), or every output that feeds an input when `edges` is None.
    #[allow(clippy::too_many_arguments)]
    pub fn attach_recorder(
        &mut self,
        operator: &str,
        path: &str,
        edges: Option<Vec<(String, Span)>>,
        extra: Vec<(Spanned<toml::de::DeString<'static>>, Value)>,
        span: Span,
        base_dir: PathBuf,
    ) -> Result<(), Diagnostic> {
        let edges = match edges {
            Some(e) => e,
            None => {
                let mut all: Vec<(String, Span)> = Vec::new();
                for n in &self.nodes {
                    for i in &n.inputs {
                        for e in &i.edges {
                            let name = format!("{}.{}", e.from_node, e.from_port);
                            if !all.iter().any(|(a, _)| *a == name) {
                                all.push((name, span.clone()));
                            }
                        }
                    }
                }
                all
            }
        };
        if edges.is_empty() {
            return Err(Diagnostic::error(
                "bad-record",
                "nothing to record: the graph has no edges",
            )
            .label(span, "recording asked for here"));
        }
        let mut id = "record".to_string();
        let mut k = 1;
        while self.nodes.iter().any(|n| n.id == id) {
            k += 1;
            id = format!("record-{k}");
        }
        let mut edge_defs = Vec::new();
        for (name, s) in edges {
            let Some((node, port)) = name.split_once('.') else {
                return Err(Diagnostic::error(
                    "bad-edge",
                    format!("`{name}` is not an output reference"),
                )
                .label(s, "expected \"node.port\""));
            };
            edge_defs.push(EdgeDef {
                from_node: node.to_string(),
                from_port: port.to_string(),
                from_span: s.clone(),
                capacity: DEFAULT_CAPACITY,
                policy: Policy::Block,
                feedback: false,
                span: s,
                link: None,
            });
        }
        let mut params = DeTable::new();
        params.insert(
            Spanned::new(span.clone(), "path".into()),
            Spanned::new(span.clone(), DeValue::String(path.to_string().into())),
        );
        for (k, v) in extra {
            params.insert(k, v);
        }
        self.nodes.push(NodeDef {
            id,
            id_span: span.clone(),
            operator: operator.to_string(),
            operator_span: span.clone(),
            params: Spanned::new(span.clone(), DeValue::Table(params)),
            inputs: vec![InputDef {
                port: "in".into(),
                port_span: span,
                edges: edge_defs,
            }],
            rate: None,
            merge: Merge::Time,
            merge_span: None,
            placement: None,
            base_dir,
        });
        Ok(())
    }
}

pub(super) fn record_def(
    v: &Value,
    key_span: Span,
    dir: &Path,
    diags: &mut Vec<Diagnostic>,
) -> Option<RecordDef> {
    let DeValue::Table(t) = v.get_ref() else {
        diags.push(
            Diagnostic::error("bad-value", "`record` is a table")
                .label(key_span, "expected `[record]`"),
        );
        return None;
    };
    let mut path = None;
    let mut host = None;
    let mut edges = None;
    let mut params = Vec::new();
    for (k, val) in t.iter() {
        match (k.get_ref().as_ref(), val.get_ref()) {
            ("path", DeValue::String(s)) => path = Some(s.to_string()),
            ("host", DeValue::String(s)) => host = Some((s.to_string(), val.span())),
            ("edges", DeValue::Array(a)) => {
                let mut list = Vec::new();
                for item in a.iter() {
                    match item.get_ref() {
                        DeValue::String(s) => list.push((s.to_string(), item.span())),
                        _ => diags.push(
                            Diagnostic::error(
                                "bad-value",
                                "`record.edges` lists outputs as \"node.port\"",
                            )
                            .label(item.span(), "expected a string"),
                        ),
                    }
                }
                edges = Some(list);
            }
            ("path", _) => diags.push(
                Diagnostic::error("bad-value", "`record.path` must be a string")
                    .label(val.span(), "the MCAP file to write"),
            ),
            // Anything else is a parameter of the recorder, checked by its configuration.
            _ => params.push((k.clone(), val.clone())),
        }
    }
    let Some(path) = path else {
        diags.push(
            Diagnostic::error("bad-record", "`[record]` needs `path`")
                .label(key_span, "the output file is missing"),
        );
        return None;
    };
    Some(RecordDef {
        path,
        params,
        edges,
        span: v.span(),
        base_dir: dir.to_path_buf(),
        host,
    })
}
