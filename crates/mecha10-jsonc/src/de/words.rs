//! Serde's terse messages ("invalid type: string \"2\", expected u64") in plain words,
//! with a hint where the fix is clear.

use serde_json::Value;

use super::{Found, Problem};
use crate::error::ErrorKind;
use crate::suggest::suggest;

/// What kind of value serde's "expected ..." asks for, as far as hints care.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Wants {
    Number,
    Integer,
    Bool,
    String,
    Array,
    Other,
}

const INTEGER_TYPES: &[&str] = &[
    "u8", "u16", "u32", "u64", "u128", "usize", "i8", "i16", "i32", "i64", "i128", "isize",
];

/// Serde's description of an expected type, in words.
fn expected_words(raw: &str) -> (String, Wants) {
    if INTEGER_TYPES.contains(&raw) {
        return ("a number".to_owned(), Wants::Integer);
    }
    let words = match raw {
        "f32" | "f64" => return ("a number".to_owned(), Wants::Number),
        "a boolean" => return ("`true` or `false`".to_owned(), Wants::Bool),
        "a string" | "a borrowed string" | "path string" | "a character" | "a char" => {
            let words = if raw.ends_with("character") || raw.ends_with("char") {
                "a single character"
            } else {
                "a string"
            };
            return (words.to_owned(), Wants::String);
        }
        "a sequence" => return ("an array".to_owned(), Wants::Array),
        "a map" => "an object",
        "unit" => "null",
        "option" => "a value or null",
        "newtype variant" | "tuple variant" => "a variant with a value, like {\"Variant\": ...}",
        "unit variant" => "a variant name",
        "variant identifier" | "field identifier" => "a name",
        _ => {
            // "tuple variant Mode::Waypoints with 2 elements" and the like, from lengths.
            if let Some((_, size)) = raw.rsplit_once(" with ") {
                let size = size
                    .strip_suffix(" elements")
                    .or_else(|| size.strip_suffix(" element"));
                if let Some(Ok(size)) = size.map(str::parse::<usize>) {
                    return (format!("an array of {}", elements(size)), Wants::Array);
                }
            }
            if let Some(size) = raw.strip_prefix("a tuple of size ") {
                return (format!("an array of {size} elements"), Wants::Array);
            }
            if let Some(size) = raw.strip_prefix("an array of length ") {
                return (format!("an array of {size} elements"), Wants::Array);
            }
            if raw.starts_with("tuple struct ") || raw.starts_with("tuple variant ") {
                return ("an array".to_owned(), Wants::Array);
            }
            if raw.starts_with("struct variant ") {
                return ("an object".to_owned(), Wants::Other);
            }
            if raw.starts_with("struct ") {
                return ("an object".to_owned(), Wants::Other);
            }
            return (raw.to_owned(), Wants::Other);
        }
    };
    (words.to_owned(), Wants::Other)
}

fn quoted(s: &str) -> String {
    const LIMIT: usize = 40;
    let shown = match s.char_indices().nth(LIMIT) {
        Some((cut, _)) => format!("{}...", &s[..cut]),
        None => s.to_owned(),
    };
    Value::String(shown).to_string()
}

/// A float as a person writes it: from a million up and below 0.0001 in exponent form
/// (`1e9`, `1e-300`, as Rust prints them, not serde_json's `1e+20`), others as JSON does.
fn float_words(f: f64) -> String {
    if f.is_finite() && f != 0.0 && (f.abs() >= 1e6 || f.abs() < 1e-4) {
        return format!("{f:e}");
    }
    serde_json::Number::from_f64(f).map_or_else(|| f.to_string(), |n| n.to_string())
}

fn found_words(found: &Found) -> String {
    match found {
        Found::Bool(b) => format!("`{b}`"),
        Found::Unsigned(n) => format!("the number {n}"),
        Found::Signed(n) => format!("the number {n}"),
        Found::Float(f) => format!("the number {}", float_words(*f)),
        Found::Char(c) => format!("a string {}", quoted(&c.to_string())),
        Found::Str(s) => format!("a string {}", quoted(s)),
        Found::Null => "null".to_owned(),
        Found::Seq => "an array".to_owned(),
        Found::Map => "an object".to_owned(),
        Found::UnitVariant => "a bare variant name".to_owned(),
        Found::Other(other) => other.clone(),
    }
}

/// `value` as serde would have reported it.
pub(crate) fn found_of(value: &Value) -> Found {
    match value {
        Value::Null => Found::Null,
        Value::Bool(b) => Found::Bool(*b),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => Found::Unsigned(u),
            (None, Some(i)) => Found::Signed(i),
            _ => Found::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::String(s) => Found::Str(s.clone()),
        Value::Array(_) => Found::Seq,
        Value::Object(_) => Found::Map,
    }
}

/// `value` in words: "a string \"2\"", "the number 3", "an object".
pub(crate) fn describe_value(value: &Value) -> String {
    found_words(&found_of(value))
}

fn backticked(names: &[&str]) -> String {
    let names: Vec<String> = names.iter().map(|name| format!("`{name}`")).collect();
    match names.as_slice() {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

/// "one of `A`, `B` or `C`" for an enum's variants.
pub(crate) fn variant_choice(variants: &[&str]) -> String {
    match variants {
        [] => "nothing (this enum has no variants)".to_owned(),
        [one] => format!("`{one}`"),
        _ => format!("one of {}", backticked(variants)),
    }
}

/// The range of an integer type, for "expected a number from 0 to 255".
fn integer_range(name: &str) -> Option<(i128, u128)> {
    let range = match name {
        "u8" => (0, u128::from(u8::MAX)),
        "u16" => (0, u128::from(u16::MAX)),
        "u32" => (0, u128::from(u32::MAX)),
        "u64" | "usize" => (0, u128::from(u64::MAX)),
        "i8" => (i128::from(i8::MIN), 127),
        "i16" => (i128::from(i16::MIN), 32_767),
        "i32" => (i128::from(i32::MIN), 2_147_483_647),
        "i64" | "isize" => (i128::from(i64::MIN), 9_223_372_036_854_775_807),
        _ => return None,
    };
    Some(range)
}

fn elements(n: usize) -> String {
    if n == 1 {
        "1 element".to_owned()
    } else {
        format!("{n} elements")
    }
}

/// A hint for a value of the wrong type, when the fix is plain from the value itself.
fn type_hint(found: &Found, wants: Wants, actual: Option<&Value>) -> Option<String> {
    match (found, wants) {
        (Found::Str(s), Wants::Number) if s.trim().parse::<serde_json::Number>().is_ok() => {
            Some(format!("write it without quotes: {}", s.trim()))
        }
        (Found::Str(s), Wants::Integer)
            if s.trim().parse::<u64>().is_ok() || s.trim().parse::<i64>().is_ok() =>
        {
            Some(format!("write it without quotes: {}", s.trim()))
        }
        (Found::Str(s), Wants::Bool) if s == "true" || s == "false" => {
            Some(format!("write it without quotes: {s}"))
        }
        (Found::Float(_), Wants::Integer) => Some("this field takes a whole number".to_owned()),
        (
            Found::Bool(_) | Found::Unsigned(_) | Found::Signed(_) | Found::Float(_),
            Wants::String,
        ) => {
            let text = actual.map(Value::to_string)?;
            Some(format!("put it in quotes: \"{text}\""))
        }
        (
            Found::Str(_)
            | Found::Unsigned(_)
            | Found::Signed(_)
            | Found::Float(_)
            | Found::Bool(_),
            Wants::Array,
        ) => {
            let text = actual.map(Value::to_string)?;
            (text.len() <= 40)
                .then(|| format!("to give a single element, write it as an array: [{text}]"))
        }
        _ => None,
    }
}

fn names_hint(what: &str, names: &[&str]) -> String {
    match names {
        [] => format!("no {what}s are allowed here"),
        [one] => format!("the only {what} is `{one}`"),
        _ => format!("the {what}s are {}", backticked(names)),
    }
}

/// The error kind and hint for `problem`; `actual` is the value it is about, if known.
pub(crate) fn describe(problem: &Problem, actual: Option<&Value>) -> (ErrorKind, Option<String>) {
    match problem {
        Problem::InvalidType { found, expected } => {
            let (expected, wants) = expected_words(expected);
            let hint = type_hint(found, wants, actual);
            let kind = ErrorKind::InvalidType {
                expected,
                found: found_words(found),
            };
            (kind, hint)
        }
        Problem::InvalidValue { found, expected } => {
            let message = match integer_range(expected) {
                Some((min, max)) => {
                    format!(
                        "expected a number from {min} to {max}, found {}",
                        found_words(found)
                    )
                }
                None => format!(
                    "expected {}, found {}",
                    expected_words(expected).0,
                    found_words(found)
                ),
            };
            (ErrorKind::Invalid { message }, None)
        }
        Problem::InvalidLength { len, expected } => {
            let (expected, _) = expected_words(expected);
            let message = format!("expected {expected}, found {}", elements(*len));
            (ErrorKind::Invalid { message }, None)
        }
        Problem::ExtraElements { len, used } => {
            let message = format!(
                "expected an array of {}, found {}",
                elements(*used),
                elements(*len)
            );
            (ErrorKind::Invalid { message }, None)
        }
        Problem::UnknownField { field, expected } => {
            let suggestion = suggest(field, expected.iter().copied());
            let hint = suggestion.is_none().then(|| names_hint("field", expected));
            let kind = ErrorKind::UnknownField {
                field: field.clone(),
                suggestion: suggestion.map(str::to_owned),
                expected: expected.iter().map(|s| (*s).to_owned()).collect(),
            };
            (kind, hint)
        }
        Problem::UnknownVariant { variant, expected } => {
            let suggestion = suggest(variant, expected.iter().copied());
            let hint = suggestion
                .is_none()
                .then(|| format!("expected {}", variant_choice(expected)));
            let kind = ErrorKind::UnknownVariant {
                variant: variant.clone(),
                suggestion: suggestion.map(str::to_owned),
                expected: expected.iter().map(|s| (*s).to_owned()).collect(),
            };
            (kind, hint)
        }
        Problem::MissingField(field) => {
            let kind = ErrorKind::MissingField {
                field: (*field).to_owned(),
            };
            (kind, Some(format!("add \"{field}\": ... to this object")))
        }
        Problem::DuplicateField(field) => {
            let message = format!("field `{field}` is given more than once");
            (ErrorKind::Invalid { message }, None)
        }
        Problem::Custom(message) => (
            ErrorKind::Invalid {
                message: message.clone(),
            },
            None,
        ),
    }
}
