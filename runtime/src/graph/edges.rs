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

/// The largest queue an edge may ask for, in messages. A queue is allocated whole when the
/// graph starts, so a larger one is almost always a mistake (`capacity = 1e7` holds 10 million
/// messages of any size).
pub const MAX_CAPACITY: usize = 1_000_000;

const EDGE_KEYS: [&str; 5] = ["from", "capacity", "policy", "feedback", "link"];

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
        DeValue::Table(t) => edge_table(v, t, diags),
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

/// What an edge table says, key by key.
#[derive(Default)]
struct EdgeOptions {
    from: Option<((String, String), Span)>,
    capacity: Option<(usize, Span)>,
    policy: Option<(Policy, Span)>,
    feedback: bool,
    link: Option<Value>,
    ok: bool,
}

/// `{ from = "node.port", capacity = 64, policy = "drop_oldest", feedback = true, link = {...} }`.
fn edge_table(
    v: &Value,
    t: &toml::de::DeTable<'static>,
    diags: &mut Vec<Diagnostic>,
) -> Option<EdgeDef> {
    let mut o = EdgeOptions {
        ok: true,
        ..EdgeOptions::default()
    };
    for (k, val) in t.iter() {
        edge_option(k, val, &mut o, diags);
    }
    let policy = o.policy.as_ref().map_or(Policy::Block, |p| p.0);
    if policy == Policy::Latest {
        if let Some((_, span)) = &o.capacity {
            let policy_span = o.policy.as_ref().map_or(span.clone(), |p| p.1.clone());
            diags.push(
                Diagnostic::error(
                    "bad-value",
                    "policy \"latest\" keeps one message; `capacity` does not apply",
                )
                .label(span.clone(), "remove this")
                .label(policy_span, "policy set here"),
            );
            o.ok = false;
        }
    }
    let Some(((from_node, from_port), from_span)) = o.from else {
        if o.ok {
            diags.push(
                Diagnostic::error("bad-edge", "edge table without `from`")
                    .label(v.span(), "add `from = \"node.port\"`"),
            );
        }
        return None;
    };
    if !o.ok {
        return None;
    }
    Some(EdgeDef {
        from_node,
        from_port,
        from_span,
        capacity: if policy == Policy::Latest {
            1
        } else {
            o.capacity.map(|c| c.0).unwrap_or(DEFAULT_CAPACITY)
        },
        policy,
        feedback: o.feedback,
        span: v.span(),
        link: o.link,
    })
}

/// One key of an edge table.
fn edge_option(
    k: &Spanned<toml::de::DeString<'static>>,
    val: &Value,
    o: &mut EdgeOptions,
    diags: &mut Vec<Diagnostic>,
) {
    match (k.get_ref().as_ref(), val.get_ref()) {
        ("from", DeValue::String(s)) => {
            o.from = parse_from(s, val.span(), diags).map(|f| (f, val.span()));
            o.ok &= o.from.is_some();
        }
        ("capacity", DeValue::Integer(i)) => match i.as_str().replace('_', "").parse::<usize>() {
            Ok(c) if (1..=MAX_CAPACITY).contains(&c) => o.capacity = Some((c, val.span())),
            _ => {
                o.ok = false;
                diags.push(
                    Diagnostic::error(
                        "bad-value",
                        format!(
                            "`capacity` must be a whole number of messages, from 1 to {MAX_CAPACITY}"
                        ),
                    )
                    .label(val.span(), "here")
                    .help("a queue is allocated whole when the graph starts"),
                )
            }
        },
        ("policy", DeValue::String(s)) => match parse_policy(s) {
            Some(p) => o.policy = Some((p, val.span())),
            None => {
                o.ok = false;
                diags.push(
                    Diagnostic::error("bad-value", format!("unknown policy `{s}`"))
                        .label(
                            val.span(),
                            "expected \"block\", \"drop_oldest\" or \"latest\"",
                        )
                        .help_opt(did_you_mean(s, ["block", "drop_oldest", "latest"])),
                );
            }
        },
        ("feedback", DeValue::Boolean(b)) => o.feedback = *b,
        ("link", DeValue::Table(_)) => o.link = Some(val.clone()),
        (key @ ("from" | "capacity" | "policy" | "feedback" | "link"), other) => {
            o.ok = false;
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
            o.ok = false;
            diags.push(
                Diagnostic::error("unknown-key", format!("unknown edge option `{other}`"))
                    .label(k.span(), "not an edge option")
                    .help_opt(did_you_mean(other, EDGE_KEYS))
                    .help("an edge takes `from`, `capacity`, `policy`, `feedback` and `link`"),
            );
        }
    }
}

fn parse_policy(s: &str) -> Option<Policy> {
    match s {
        "block" => Some(Policy::Block),
        "drop_oldest" => Some(Policy::DropOldest),
        "latest" => Some(Policy::Latest),
        _ => None,
    }
}
