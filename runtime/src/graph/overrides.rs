//! `--set` overrides: `vars.NAME=value`, `record.KEY=value` and `NODE.KEY[.KEY]=value`, each
//! parsed as TOML (or taken as a bare string) and pointed at on the command line when wrong.

use super::def::{rebase, FileDoc, Value};
use super::diagnostic::{did_you_mean, Diagnostic, SourceMap, Span};
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// `--set NODE.KEY.KEY=value`: node id and its span, the key path, the value.
type NodeOverride = (String, Span, Vec<(String, Span)>, Value);

/// Applies `overrides` to what the files declared; problems go to `diags`.
pub(super) fn apply_overrides(
    doc: &mut FileDoc,
    overrides: &[String],
    sources: &mut SourceMap,
    diags: &mut Vec<Diagnostic>,
) {
    // --set: `vars.NAME=value` or `NODE.KEY[.KEY]=value`.
    let mut node_overrides: Vec<NodeOverride> = Vec::new();
    for (i, arg) in overrides.iter().enumerate() {
        let base = sources.add(format!("<--set {}>", i + 1), None, arg.clone());
        let text = sources.text_at(base);
        let Some(eq) = text.find('=') else {
            diags.push(
                Diagnostic::error("bad-override", format!("`--set {text}` has no `=`"))
                    .label(base..base + text.len(), "expected `node.param=value`"),
            );
            continue;
        };
        let key_text = &text[..eq];
        let value_text = &text[eq + 1..];
        let value = match DeValue::parse(value_text) {
            Ok(v) => rebase(v, base + eq + 1),
            // Not a TOML value: take it as a bare string (paths, names).
            Err(_) => Spanned::new(
                base + eq + 1..base + text.len(),
                DeValue::String(value_text.into()),
            ),
        };
        let mut parts = Vec::new();
        let mut offset = base;
        for part in key_text.split('.') {
            parts.push((part.trim().to_string(), offset..offset + part.len()));
            offset += part.len() + 1;
        }
        if parts.len() < 2 || parts.iter().any(|(p, _)| p.is_empty()) {
            diags.push(
                Diagnostic::error(
                    "bad-override",
                    format!("`--set {text}`: bad key `{key_text}`"),
                )
                .label(base..base + eq, "expected `node.param` or `vars.name`"),
            );
            continue;
        }
        let (first, first_span) = parts.remove(0);
        if first == "vars" && parts.len() == 1 {
            doc.vars.insert(parts[0].0.clone(), value);
        } else if first == "record"
            && parts.len() == 1
            && !doc.nodes.iter().any(|n| n.0 == "record")
        {
            let Some(rec) = doc.record.as_mut() else {
                diags.push(
                    Diagnostic::error(
                        "bad-override",
                        "`--set record.*` but the graph has no `[record]` table",
                    )
                    .label(first_span, "no recording to change")
                    .help("use `sonarflow run --record FILE` to record every edge"),
                );
                continue;
            };
            let (key, key_span) = parts[0].clone();
            if key == "path" {
                match value.get_ref() {
                    DeValue::String(s) => rec.path = s.to_string(),
                    _ => diags.push(
                        Diagnostic::error("bad-value", "`record.path` must be a string")
                            .label(value.span(), "the MCAP file to write"),
                    ),
                }
            } else {
                rec.params.retain(|(k, _)| k.get_ref().as_ref() != key);
                rec.params.push((Spanned::new(key_span, key.into()), value));
            }
        } else {
            node_overrides.push((first, first_span, parts, value));
        }
    }

    for (node, node_span, keys, value) in node_overrides {
        let Some(entry) = doc.nodes.iter_mut().find(|(id, ..)| *id == node) else {
            let ids: Vec<&str> = doc.nodes.iter().map(|(id, ..)| id.as_str()).collect();
            diags.push(
                Diagnostic::error(
                    "unknown-node",
                    format!("`--set` names unknown node `{node}`"),
                )
                .label(node_span, "no node with this id")
                .help_opt(did_you_mean(&node, ids)),
            );
            continue;
        };
        set_path(&mut entry.2, &keys, value);
    }
}

fn set_path(table: &mut Value, keys: &[(String, Span)], value: Value) {
    let DeValue::Table(t) = table.get_mut() else {
        return;
    };
    let (key, span) = &keys[0];
    if keys.len() == 1 {
        t.insert(Spanned::new(span.clone(), key.clone().into()), value);
        return;
    }
    if !matches!(
        t.get(key.as_str()).map(|v| v.get_ref()),
        Some(DeValue::Table(_))
    ) {
        t.insert(
            Spanned::new(span.clone(), key.clone().into()),
            Spanned::new(span.clone(), DeValue::Table(DeTable::new())),
        );
    }
    if let Some(sub) = t.get_mut(key.as_str()) {
        set_path(sub, &keys[1..], value);
    }
}
