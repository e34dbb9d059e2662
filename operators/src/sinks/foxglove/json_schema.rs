//! The JSON Schema of a JSON channel as the viewers read it.
//!
//! Foxglove and Lichtblick read a `jsonschema` channel schema to learn a message's fields (the
//! Plot panel's paths, the Raw Messages panel's tree), and they fail the whole channel on what
//! their reader does not take: a `$ref`, a `type` that is a list (`["number", "null"]` for an
//! `Option`), an `anyOf`. The schemas sonarflow derives for its types (schemars) have all three:
//! a `Timestamp` field is a `$ref` to `$defs`. [`for_viewer`] writes the same fields in the
//! subset those readers take:
//!
//! - local `$ref`s are replaced by their definitions (to [`MAX_DEPTH`] levels: a recursive type
//!   ends in a plain object);
//! - an `Option` (a list type with `"null"`, or `anyOf` / `oneOf` with a `null` branch) is its
//!   other type;
//! - any other choice between shapes (an enum with data) is an object with no declared fields;
//! - a property with no type at all (a free JSON value) or a list of lists is left out.
//!
//! The messages are unchanged: a field left out of the schema is still in the message and shown
//! by the Raw Messages panel; only the viewer's list of plottable fields lacks it. The native
//! CBOR channels keep the type's full schema (and its fingerprint).

use serde_json::{Map, Value};

/// How deep definitions are inlined; deeper (a recursive type) becomes a plain object.
pub const MAX_DEPTH: usize = 8;

/// The type's schema in the viewers' subset (see the module above). The top level is always an
/// object, as the viewers require of a message.
pub fn for_viewer(schema: &Value) -> Value {
    let mut out = simplify(schema, schema, 0);
    if out.get("type").and_then(Value::as_str) != Some("object") {
        // A message that is not an object (a newtype over a number): the viewers cannot name
        // its fields; an empty object schema keeps the channel readable.
        out = object(Map::new(), out.get("description").cloned());
    }
    out
}

fn object(properties: Map<String, Value>, description: Option<Value>) -> Value {
    let mut m = Map::new();
    m.insert("type".into(), "object".into());
    m.insert("properties".into(), Value::Object(properties));
    if let Some(d) = description {
        m.insert("description".into(), d);
    }
    Value::Object(m)
}

/// The definition a local `$ref` names (`#/$defs/X` or `#/definitions/X`) in the schema's
/// root.
fn resolve<'a>(reference: &str, root: &'a Value) -> Option<&'a Value> {
    let name = reference
        .strip_prefix("#/$defs/")
        .or_else(|| reference.strip_prefix("#/definitions/"))?;
    ["$defs", "definitions"]
        .iter()
        .find_map(|key| root.get(key)?.get(name))
}

/// The one non-null branch of a choice, if the choice is an `Option`.
fn non_null_branch(branches: &[Value]) -> Option<&Value> {
    let is_null = |b: &Value| b.get("type").and_then(Value::as_str) == Some("null");
    let rest: Vec<&Value> = branches.iter().filter(|b| !is_null(b)).collect();
    (rest.len() == 1 && rest.len() < branches.len()).then(|| rest[0])
}

fn simplify(schema: &Value, root: &Value, depth: usize) -> Value {
    let Value::Object(s) = schema else {
        // `true` (anything): no type.
        return Value::Object(Map::new());
    };
    if depth > MAX_DEPTH {
        if s.get("type").and_then(Value::as_str) == Some("array") {
            return serde_json::json!({"type": "array", "items": {"type": "object"}});
        }
        return object(Map::new(), s.get("description").cloned());
    }
    if let Some(target) = s.get("$ref").and_then(Value::as_str) {
        return match resolve(target, root) {
            Some(def) => with_description(simplify(def, root, depth + 1), s),
            None => Value::Object(Map::new()),
        };
    }
    for key in ["anyOf", "oneOf"] {
        if let Some(Value::Array(branches)) = s.get(key) {
            return match non_null_branch(branches) {
                Some(b) => with_description(simplify(b, root, depth + 1), s),
                // Numbered constants (a C-like enum) are read by the viewers as they are.
                None if key == "oneOf" && branches.iter().all(|b| b["const"].is_number()) => {
                    schema.clone()
                }
                None if branches.iter().all(|b| b["const"].is_string()) => {
                    with_description(serde_json::json!({"type": "string"}), s)
                }
                None => object(Map::new(), s.get("description").cloned()),
            };
        }
    }
    let ty = match s.get("type") {
        Some(Value::String(t)) => Some(t.clone()),
        Some(Value::Array(types)) => {
            let rest: Vec<&str> = (types.iter().filter_map(Value::as_str))
                .filter(|t| *t != "null")
                .collect();
            (rest.len() == 1).then(|| rest[0].to_string())
        }
        _ if s.get("const").is_some_and(Value::is_string) => Some("string".into()),
        _ => None,
    };
    let Some(ty) = ty else {
        return Value::Object(Map::new());
    };
    let mut out = Map::new();
    for key in [
        "description",
        "title",
        "format",
        "minimum",
        "contentEncoding",
        "enum",
    ] {
        if let Some(v) = s.get(key) {
            out.insert(key.into(), v.clone());
        }
    }
    match ty.as_str() {
        "object" => {
            let mut props = Map::new();
            if let Some(Value::Object(p)) = s.get("properties") {
                for (name, field) in p {
                    let f = simplify(field, root, depth + 1);
                    if f.get("type").is_some() {
                        props.insert(name.clone(), f);
                    }
                }
            }
            out.insert("properties".into(), Value::Object(props));
        }
        "array" => {
            // A tuple (`prefixItems`) or an untyped list: items of no declared shape.
            let items = (s.get("items").map(|i| simplify(i, root, depth + 1)))
                .filter(|i| i.get("type").is_some())
                .unwrap_or_else(|| serde_json::json!({"type": "object"}));
            if items["type"] == "array" {
                // A list of lists: the viewers type no such field.
                return Value::Object(Map::new());
            }
            out.insert("items".into(), items);
        }
        _ => {}
    }
    out.insert("type".into(), ty.into());
    Value::Object(out)
}

/// A resolved schema keeps the description written where it was referred to.
fn with_description(mut resolved: Value, at: &Map<String, Value>) -> Value {
    if let (Some(d), Value::Object(m)) = (at.get("description"), &mut resolved) {
        m.insert("description".into(), d.clone());
    }
    resolved
}

/// Whether a schema is in the subset (see the module above), with the path of the first field
/// that is not: what the viewers' reader checks, written out so tests can hold every type to it.
pub fn check_viewer_subset(schema: &Value) -> Result<(), String> {
    fn field(f: &Value, path: &str) -> Result<(), String> {
        if let Some(Value::Array(b)) = f.get("oneOf") {
            return if b.iter().all(|x| x["const"].is_number()) {
                Ok(())
            } else {
                Err(format!("{path}: oneOf of other than numbers"))
            };
        }
        if f.get("$ref").is_some() || f.get("anyOf").is_some() {
            return Err(format!("{path}: $ref or anyOf"));
        }
        match f.get("type").and_then(Value::as_str) {
            Some("boolean" | "string" | "number" | "integer") => Ok(()),
            Some("object") => obj(f, path),
            Some("array") => {
                let items = &f["items"];
                match items.get("type").and_then(Value::as_str) {
                    Some("boolean" | "string" | "number" | "integer") => Ok(()),
                    Some("object") => obj(items, &format!("{path}[]")),
                    other => Err(format!("{path}[]: item type {other:?}")),
                }
            }
            other => Err(format!("{path}: type {other:?}")),
        }
    }
    fn obj(s: &Value, path: &str) -> Result<(), String> {
        if s.get("type").and_then(Value::as_str) != Some("object") {
            return Err(format!("{path}: not an object"));
        }
        if let Some(Value::Object(p)) = s.get("properties") {
            for (name, f) in p {
                field(f, &format!("{path}.{name}"))?;
            }
        }
        Ok(())
    }
    obj(schema, "")
}

#[cfg(test)]
// The sample types exist for their derived schemas only.
#[allow(dead_code)]
mod tests {
    use super::*;
    use schemars::JsonSchema;
    use serde::Serialize;

    #[derive(Serialize, JsonSchema)]
    struct Stamp(i64);

    #[derive(Serialize, JsonSchema)]
    struct Inner {
        a: f64,
    }

    #[derive(Serialize, JsonSchema)]
    enum Kind {
        Plain,
        WithData { x: f64 },
    }

    #[derive(Serialize, JsonSchema)]
    enum Class {
        Elevated,
        Lowered,
    }

    #[derive(Serialize, JsonSchema)]
    struct Tree {
        children: Vec<Tree>,
    }

    /// Every shape the derived schemas use: a newtype behind a `$ref`, an `Option`, a list of
    /// structs, an enum with data, a string enum, a free JSON value and a recursive type.
    #[derive(Serialize, JsonSchema)]
    struct Sample {
        /// When.
        time: Stamp,
        maybe: Option<f64>,
        inner: Option<Inner>,
        list: Vec<Inner>,
        kind: Kind,
        class: Class,
        free: serde_json::Value,
        pair: (f64, f64),
        grid: Vec<Vec<f64>>,
        tree: Tree,
    }

    fn sample() -> Value {
        schemars::schema_for!(Sample).as_value().clone()
    }

    #[test]
    fn the_derived_schema_is_outside_the_subset_and_its_viewer_form_inside() {
        let raw = sample();
        assert!(check_viewer_subset(&raw).is_err(), "{raw}");
        let v = for_viewer(&raw);
        check_viewer_subset(&v).unwrap_or_else(|e| panic!("{e}: {v}"));
    }

    #[test]
    fn fields_keep_their_types_and_descriptions() {
        let v = for_viewer(&sample());
        let p = &v["properties"];
        assert_eq!(p["time"]["type"], "integer");
        assert_eq!(p["time"]["description"], "When.");
        assert_eq!(p["maybe"]["type"], "number");
        assert_eq!(p["inner"]["properties"]["a"]["type"], "number");
        assert_eq!(p["list"]["items"]["properties"]["a"]["type"], "number");
        assert_eq!(p["class"]["type"], "string");
        assert_eq!(p["kind"]["type"], "object");
        assert_eq!(p["pair"]["type"], "array");
        assert!(p.get("free").is_none(), "a free value has no type: {v}");
        assert!(p.get("grid").is_none(), "a list of lists has no type: {v}");
    }

    #[test]
    fn a_recursive_type_ends_in_a_plain_object() {
        let v = for_viewer(&sample());
        let mut node = &v["properties"]["tree"];
        let mut levels = 0;
        while let Some(next) = node["properties"].get("children") {
            assert_eq!(next["type"], "array", "{v}");
            node = &next["items"];
            levels += 1;
        }
        assert!((1..=MAX_DEPTH).contains(&levels), "{levels} levels");
        assert_eq!(node["type"], "object", "{}", v["properties"]["tree"]);
    }

    #[test]
    fn a_message_that_is_not_an_object_is_an_empty_object() {
        let raw = schemars::schema_for!(Stamp).as_value().clone();
        let v = for_viewer(&raw);
        assert_eq!(v["type"], "object");
        check_viewer_subset(&v).unwrap();
    }
}
