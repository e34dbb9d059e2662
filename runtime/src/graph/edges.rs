//! Input declarations: `inputs.PORT = "node.port"`, an edge table, or a list of them.

use super::def::{EdgeDef, InputDef, Value, DEFAULT_CAPACITY};
use super::diagnostic::{did_you_mean, Diagnostic, Span};
use crate::channel::Policy;
use toml::de::DeValue;
use toml::Spanned;

pub(super) fn input_def(
    port: Spanned<toml::de::DeString<'static>>,
    spec: Value,
    diags: &mut Vec<Diagnostic>,
) -> Option<InputDef> {
    let port_span = port.span();
    let port = port.into_inner().to_string();
    let mut edges = Vec::new();
    match spec.get_ref() {
        DeValue::Array(items) => {
            for item in items.iter() {
                if let Some(e) = edge_def(item, diags) {
                    edges.push(e);
                }
            }
        }
        _ => {
            if let Some(e) = edge_def(&spec, diags) {
                edges.push(e);
            }
        }
    }
    Some(InputDef {
        port,
        port_span,
        edges,
    })
}

fn parse_from(s: &str, span: Span, diags: &mut Vec<Diagnostic>) -> Option<(String, String)> {
    match s.split_once('.') {
        Some((n, p)) if !n.is_empty() && !p.is_empty() => Some((n.to_string(), p.to_string())),
        _ => {
            diags.push(
                Diagnostic::error("bad-edge", format!("`{s}` is not an output reference"))
                    .label(span, "expected \"node.port\"")
                    .help(
                        "an input names the node and output port that feed it, e.g. \"sonar.out\"",
                    ),
            );
            None
        }
    }
}

fn edge_def(v: &Value, diags: &mut Vec<Diagnostic>) -> Option<EdgeDef> {
    match v.get_ref() {
        DeValue::String(s) => {
            let (from_node, from_port) = parse_from(s, v.span(), diags)?;
            Some(EdgeDef {
                from_node,
                from_port,
                from_span: v.span(),
                capacity: DEFAULT_CAPACITY,
                policy: Policy::Block,
                feedback: false,
                span: v.span(),
                link: None,
            })
        }
        DeValue::Table(t) => {
            let mut from = None;
            let mut capacity = None;
            let mut policy = Policy::Block;
            let mut policy_span = None;
            let mut feedback = false;
            let mut link = None;
            let mut ok = true;
            for (k, val) in t.iter() {
                match (k.get_ref().as_ref(), val.get_ref()) {
                    ("from", DeValue::String(s)) => {
                        from = parse_from(s, val.span(), diags).map(|f| (f, val.span()));
                        ok &= from.is_some();
                    }
                    ("capacity", DeValue::Integer(i)) => {
                        match i.as_str().replace('_', "").parse::<usize>() {
                            Ok(c) if c > 0 => capacity = Some((c, val.span())),
                            _ => {
                                ok = false;
                                diags.push(
                                    Diagnostic::error(
                                        "bad-value",
                                        "`capacity` must be a whole number of messages, at least 1",
                                    )
                                    .label(val.span(), "here"),
                                )
                            }
                        }
                    }
                    ("policy", DeValue::String(s)) => {
                        policy_span = Some(val.span());
                        policy = match s.as_ref() {
                            "block" => Policy::Block,
                            "drop_oldest" => Policy::DropOldest,
                            "latest" => Policy::Latest,
                            other => {
                                ok = false;
                                diags.push(
                                    Diagnostic::error(
                                        "bad-value",
                                        format!("unknown policy `{other}`"),
                                    )
                                    .label(
                                        val.span(),
                                        "expected \"block\", \"drop_oldest\" or \"latest\"",
                                    )
                                    .help_opt(did_you_mean(
                                        other,
                                        ["block", "drop_oldest", "latest"],
                                    )),
                                );
                                Policy::Block
                            }
                        }
                    }
                    ("feedback", DeValue::Boolean(b)) => feedback = *b,
                    ("link", DeValue::Table(_)) => link = Some(val.clone()),
                    (key @ ("from" | "capacity" | "policy" | "feedback" | "link"), other) => {
                        ok = false;
                        let want = match key {
                            "from" => "a string \"node.port\"",
                            "capacity" => "an integer",
                            "policy" => "a string",
                            "link" => "a table of link options",
                            _ => "a boolean",
                        };
                        diags.push(
                            Diagnostic::error("bad-value", format!("`{key}` must be {want}"))
                                .label(val.span(), format!("found {}", other.type_str())),
                        );
                    }
                    (other, _) => {
                        ok = false;
                        diags.push(
                            Diagnostic::error(
                                "unknown-key",
                                format!("unknown edge option `{other}`"),
                            )
                            .label(k.span(), "not an edge option")
                            .help_opt(did_you_mean(
                                other,
                                ["from", "capacity", "policy", "feedback", "link"],
                            ))
                            .help(
                                "an edge takes `from`, `capacity`, `policy`, `feedback` and `link`",
                            ),
                        );
                    }
                }
            }
            if policy == Policy::Latest {
                if let Some((_, span)) = &capacity {
                    diags.push(
                        Diagnostic::error(
                            "bad-value",
                            "policy \"latest\" keeps one message; `capacity` does not apply",
                        )
                        .label(span.clone(), "remove this")
                        .label(
                            policy_span.clone().unwrap_or(span.clone()),
                            "policy set here",
                        ),
                    );
                    ok = false;
                }
            }
            let Some(((from_node, from_port), from_span)) = from else {
                if ok {
                    diags.push(
                        Diagnostic::error("bad-edge", "edge table without `from`")
                            .label(v.span(), "add `from = \"node.port\"`"),
                    );
                }
                return None;
            };
            if !ok {
                return None;
            }
            Some(EdgeDef {
                from_node,
                from_port,
                from_span,
                capacity: if policy == Policy::Latest {
                    1
                } else {
                    capacity.map(|c| c.0).unwrap_or(DEFAULT_CAPACITY)
                },
                policy,
                feedback,
                span: v.span(),
                link,
            })
        }
        other => {
            diags.push(
                Diagnostic::error(
                    "bad-edge",
                    "an input is \"node.port\", a table or a list of them",
                )
                .label(v.span(), format!("found {}", other.type_str())),
            );
            None
        }
    }
}
