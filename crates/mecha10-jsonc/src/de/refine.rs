//! Narrowing an error's path when serde buffered the value it failed on.
//!
//! Internally tagged and untagged enums (`#[serde(tag = "type")]`, the usual shape of a
//! behavior tree node) and `#[serde(flatten)]` make serde read a whole object into its
//! own buffer first and deserialize from that, out of our sight: an error from inside
//! is stamped with the buffered object's path. When the error names the offending value
//! (a string `"fast"`, the number 300, an unknown field `rte_hz`) and exactly one value or
//! key under that object matches it, that one is the culprit, so we point at it. When
//! several match, we stay with the object rather than guess.

use serde_json::Value;

use super::{Found, Place, Problem};
use crate::path::JsonPath;

enum Target<'a> {
    Scalar(&'a Found),
    Key(&'a str),
    NameOrKey(&'a str),
}

/// `path` and `place` narrowed to the one value under them that `problem` is about,
/// if there is exactly one.
pub(crate) fn refine(
    value: Option<&Value>,
    path: JsonPath,
    place: Place,
    problem: &Problem,
) -> (JsonPath, Place) {
    let Some(value) = value.filter(|v| v.is_object() || v.is_array()) else {
        return (path, place);
    };
    // A key-stamped error came straight from our own key deserializer: already exact.
    if place == Place::Key {
        return (path, place);
    }
    let target = match problem {
        Problem::InvalidType { found, .. } | Problem::InvalidValue { found, .. }
            if is_scalar(found) =>
        {
            Target::Scalar(found)
        }
        Problem::UnknownField { field, .. } => Target::Key(field),
        Problem::UnknownVariant { variant, .. } => Target::NameOrKey(variant),
        _ => return (path, place),
    };
    let mut hits = Vec::new();
    search(value, &path, &target, &mut hits);
    match <[_; 1]>::try_from(hits) {
        Ok([hit]) => hit,
        Err(_) => (path, place),
    }
}

fn is_scalar(found: &Found) -> bool {
    matches!(
        found,
        Found::Bool(_)
            | Found::Unsigned(_)
            | Found::Signed(_)
            | Found::Float(_)
            | Found::Char(_)
            | Found::Str(_)
            | Found::Null
    )
}

fn matches_value(found: &Found, value: &Value) -> bool {
    match (found, value) {
        (Found::Bool(a), Value::Bool(b)) => a == b,
        (Found::Unsigned(a), Value::Number(n)) => n.as_u64() == Some(*a),
        (Found::Signed(a), Value::Number(n)) => n.is_i64() && n.as_i64() == Some(*a),
        (Found::Float(a), Value::Number(n)) => n.is_f64() && n.as_f64() == Some(*a),
        (Found::Char(c), Value::String(s)) => s.chars().eq(std::iter::once(*c)),
        (Found::Str(a), Value::String(s)) => a == s,
        (Found::Null, Value::Null) => true,
        _ => false,
    }
}

/// Collects up to two matches under `value`; two already mean "ambiguous".
fn search(value: &Value, path: &JsonPath, target: &Target<'_>, hits: &mut Vec<(JsonPath, Place)>) {
    if hits.len() > 1 {
        return;
    }
    let value_matches = match target {
        Target::Scalar(found) => matches_value(found, value),
        Target::NameOrKey(name) => value.as_str() == Some(name),
        Target::Key(_) => false,
    };
    if value_matches {
        hits.push((path.clone(), Place::Value));
    }
    match value {
        Value::Object(members) => {
            for (key, member) in members {
                let key_matches = match target {
                    Target::Scalar(Found::Str(s)) => s == key,
                    Target::Key(name) | Target::NameOrKey(name) => name == key,
                    Target::Scalar(_) => false,
                };
                let member_path = path.clone().key(key.clone());
                if key_matches {
                    hits.push((member_path.clone(), Place::Key));
                }
                search(member, &member_path, target, hits);
            }
        }
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                search(item, &path.clone().index(i), target, hits);
            }
        }
        _ => {}
    }
}
