//! Checking a JSON value against one of our channel schemas, in the subset of JSON Schema
//! (draft 2020-12) that `schema` writes: `type`, `properties`, `required`, `items`, `enum`,
//! `minimum`, `maximum`, `minItems`, `maxItems`, `allOf`, and the annotations `$schema`, `title`,
//! `description` and `contentEncoding`, which assert nothing.
//!
//! The recorder checks each message of a topic whose type it knows before it writes the
//! message under that type's schema, so that every message in a file validates against its
//! channel's schema (the recording test checks the files with Python's `jsonschema`). A
//! keyword outside the subset is a mismatch, never silently ignored: a schema that grew one
//! fails its own unit test before it could pass a message this check does not understand.

use serde_json::Value;

/// The keywords [`check`] understands.
pub(crate) const KEYWORDS: &[&str] = &[
    "$schema",
    "title",
    "description",
    "contentEncoding",
    "type",
    "properties",
    "required",
    "items",
    "enum",
    "minimum",
    "maximum",
    "minItems",
    "maxItems",
    "allOf",
    "anyOf",
    "additionalProperties",
];

/// Where and why a value does not fit a schema.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Mismatch {
    /// A JSON path into the value: `$`, `$.tree.nodes[0].id`.
    pub(crate) at: String,
    pub(crate) why: String,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at {}: {}", self.at, self.why)
    }
}

/// Checks `value` against `schema`.
pub(crate) fn check(schema: &Value, value: &Value) -> Result<(), Mismatch> {
    let mut at = String::from("$");
    walk(schema, value, &mut at)
}

fn walk(schema: &Value, value: &Value, at: &mut String) -> Result<(), Mismatch> {
    let fail = |at: &str, why: String| {
        Err(Mismatch {
            at: at.to_owned(),
            why,
        })
    };
    let Value::Object(keywords) = schema else {
        return fail(at, format!("the schema is not an object: {schema}"));
    };
    for (keyword, arg) in keywords {
        match (keyword.as_str(), value) {
            ("$schema" | "title" | "description" | "contentEncoding", _) => {}
            ("type", _) => {
                let names: Vec<&str> = match arg {
                    Value::String(name) => vec![name.as_str()],
                    Value::Array(names) => names.iter().filter_map(Value::as_str).collect(),
                    _ => return fail(at, format!("`type` is not a name or a list: {arg}")),
                };
                if !names.iter().any(|name| is_type(value, name)) {
                    return fail(
                        at,
                        format!("expected {}, found {}", names.join(" or "), kind(value)),
                    );
                }
            }
            ("properties", Value::Object(members)) => {
                let Value::Object(properties) = arg else {
                    return fail(at, "`properties` is not an object".into());
                };
                for (name, sub) in properties {
                    if let Some(member) = members.get(name) {
                        let len = at.len();
                        at.push('.');
                        at.push_str(name);
                        walk(sub, member, at)?;
                        at.truncate(len);
                    }
                }
            }
            ("required", Value::Object(members)) => {
                for name in arg.as_array().into_iter().flatten() {
                    let name = name.as_str().unwrap_or_default();
                    if !members.contains_key(name) {
                        return fail(at, format!("the member `{name}` is missing"));
                    }
                }
            }
            ("items", Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    let len = at.len();
                    at.push_str(&format!("[{i}]"));
                    walk(arg, item, at)?;
                    at.truncate(len);
                }
            }
            ("enum", _) => {
                let choices = arg.as_array().map(Vec::as_slice).unwrap_or_default();
                if !choices.contains(value) {
                    return fail(at, format!("{value} is not one of {arg}"));
                }
            }
            ("allOf", _) => {
                let Value::Array(all) = arg else {
                    return fail(at, "`allOf` is not a list".into());
                };
                for sub in all {
                    walk(sub, value, at)?;
                }
            }
            ("anyOf", _) => {
                let Value::Array(any) = arg else {
                    return fail(at, "`anyOf` is not a list".into());
                };
                let mut why = Vec::new();
                for sub in any {
                    match walk(sub, value, &mut at.clone()) {
                        Ok(()) => {
                            why.clear();
                            break;
                        }
                        Err(m) => why.push(m.to_string()),
                    }
                }
                if !why.is_empty() {
                    return fail(at, format!("fits none of its choices: {}", why.join("; ")));
                }
            }
            ("additionalProperties", Value::Object(members)) => {
                if arg == &Value::Bool(false) {
                    let known = keywords.get("properties").and_then(Value::as_object);
                    if let Some(extra) = members
                        .keys()
                        .find(|name| !known.is_some_and(|k| k.contains_key(*name)))
                    {
                        return fail(at, format!("the member `{extra}` is not one of the type's"));
                    }
                }
            }
            ("minimum", Value::Number(n)) => {
                if n.as_f64() < arg.as_f64() {
                    return fail(at, format!("{n} is below the minimum {arg}"));
                }
            }
            ("maximum", Value::Number(n)) => {
                if n.as_f64() > arg.as_f64() {
                    return fail(at, format!("{n} is above the maximum {arg}"));
                }
            }
            ("minItems", Value::Array(items)) => {
                if (items.len() as u64) < arg.as_u64().unwrap_or(0) {
                    return fail(at, format!("{} item(s), fewer than {arg}", items.len()));
                }
            }
            ("maxItems", Value::Array(items)) => {
                if (items.len() as u64) > arg.as_u64().unwrap_or(u64::MAX) {
                    return fail(at, format!("{} item(s), more than {arg}", items.len()));
                }
            }
            // A keyword of the subset that does not apply to this kind of value.
            (keyword, _) if KEYWORDS.contains(&keyword) => {}
            (other, _) => return fail(at, format!("the schema keyword `{other}` is not checked")),
        }
    }
    Ok(())
}

/// Whether `value` is of the JSON Schema type `name`: as Python's `jsonschema` decides, an
/// integer is any number with no fraction (`2.0` too), and a boolean is not a number.
fn is_type(value: &Value, name: &str) -> bool {
    match (name, value) {
        ("null", Value::Null)
        | ("boolean", Value::Bool(_))
        | ("number", Value::Number(_))
        | ("string", Value::String(_))
        | ("array", Value::Array(_))
        | ("object", Value::Object(_)) => true,
        ("integer", Value::Number(n)) => {
            n.is_i64() || n.is_u64() || n.as_f64().is_some_and(|f| f.fract() == 0.0)
        }
        _ => false,
    }
}

fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn why(schema: Value, value: Value) -> Option<String> {
        check(&schema, &value).err().map(|m| m.to_string())
    }

    #[test]
    fn types_are_decided_as_python_jsonschema_decides_them() {
        let integer = json!({"type": "integer"});
        assert_eq!(why(integer.clone(), json!(3)), None);
        assert_eq!(why(integer.clone(), json!(-3)), None);
        assert_eq!(why(integer.clone(), json!(2.0)), None);
        assert_eq!(
            why(integer, json!(2.5)),
            Some("at $: expected integer, found a number".into())
        );
        assert_eq!(
            why(json!({"type": "number"}), json!(true)),
            Some("at $: expected number, found a boolean".into())
        );
        let nullable = json!({"type": ["string", "null"]});
        assert_eq!(why(nullable.clone(), Value::Null), None);
        assert_eq!(
            why(nullable, json!(1)),
            Some("at $: expected string or null, found a number".into())
        );
    }

    #[test]
    fn a_mismatch_is_named_by_its_path() {
        let schema = json!({
            "type": "object",
            "properties": {"nodes": {"type": "array", "items": {
                "type": "object",
                "properties": {"id": {"type": "integer", "minimum": 0}},
                "required": ["id"],
            }}},
            "required": ["nodes"],
        });
        assert_eq!(why(schema.clone(), json!({"nodes": [{"id": 0}]})), None);
        assert_eq!(
            why(schema.clone(), json!({"nodes": [{"id": 0}, {"id": -1}]})),
            Some("at $.nodes[1].id: -1 is below the minimum 0".into())
        );
        assert_eq!(
            why(schema.clone(), json!({"nodes": [{}]})),
            Some("at $.nodes[0]: the member `id` is missing".into())
        );
        assert_eq!(
            why(schema, json!({})),
            Some("at $: the member `nodes` is missing".into())
        );
    }

    #[test]
    fn object_keywords_ignore_other_types_and_extra_members_are_allowed() {
        let schema = json!({"type": ["object", "null"], "properties": {"a": {"type": "string"}},
                            "required": ["a"]});
        assert_eq!(why(schema.clone(), Value::Null), None);
        assert_eq!(why(schema, json!({"a": "x", "b": 1})), None);
    }

    #[test]
    fn enums_bounds_and_lengths() {
        let status = json!({"enum": ["running", "success", null]});
        assert_eq!(why(status.clone(), Value::Null), None);
        assert_eq!(
            why(status, json!("idle")),
            Some(r#"at $: "idle" is not one of ["running","success",null]"#.into())
        );
        let pair = json!({"type": "array", "minItems": 2, "maxItems": 2});
        assert_eq!(why(pair.clone(), json!([1, 2])), None);
        assert_eq!(
            why(pair, json!([1])),
            Some("at $: 1 item(s), fewer than 2".into())
        );
        assert_eq!(
            why(json!({"maximum": 65535}), json!(65536)),
            Some("at $: 65536 is above the maximum 65535".into())
        );
    }

    #[test]
    fn all_of_takes_every_one() {
        let schema = json!({"type": "object", "properties": {"a": {"type": "integer"}},
                            "allOf": [{"properties": {"b": {"type": ["string", "null"]}}}]});
        assert_eq!(why(schema.clone(), json!({"a": 1, "b": null})), None);
        assert_eq!(
            why(schema, json!({"a": 1, "b": 2})),
            Some("at $.b: expected string or null, found a number".into())
        );
    }

    #[test]
    fn a_keyword_outside_the_subset_never_passes() {
        assert_eq!(
            why(json!({"pattern": "^a"}), json!("b")),
            Some("at $: the schema keyword `pattern` is not checked".into())
        );
    }
}
