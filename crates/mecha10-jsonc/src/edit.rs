//! Editing a [`Document`]'s text in place: one value added to an array or an object, with
//! every other byte (comments, layout, key order, trailing commas) left as the user wrote it.
//!
//! Tools that change a user's file (`mecha10 add`) go through here rather than writing the
//! file again from a parsed copy, which would drop its comments.

use serde_json::Value;

use crate::document::Document;
use crate::error::{Error, Result};
use crate::path::JsonPath;

impl Document {
    /// This document's text with `element` appended to the array at `path`, laid out like
    /// its neighbours: on a line of its own in an array written one element per line, after
    /// a `, ` otherwise. The result is parsed again before it is returned.
    ///
    /// ```
    /// use mecha10_jsonc::{Document, JsonPath};
    ///
    /// let doc = Document::parse("m.json", "{ \"nodes\": [\"a\"] // run these\n}\n")?;
    /// let text = doc.with_array_element(&JsonPath::root().key("nodes"), &"b".into())?;
    /// assert_eq!(text, "{ \"nodes\": [\"a\", \"b\"] // run these\n}\n");
    /// # Ok::<(), mecha10_jsonc::Error>(())
    /// ```
    pub fn with_array_element(&self, path: &JsonPath, element: &Value) -> Result<String> {
        let Some(Value::Array(items)) = self.get(path) else {
            return Err(self.not_a(path, "an array"));
        };
        let last = items
            .len()
            .checked_sub(1)
            .and_then(|i| self.span(&path.clone().index(i)))
            .map(|s| (s.value.start, s.value.end));
        self.with_item(path, last, |indent, unit| render(element, indent, unit))
    }

    /// This document's text with the member `key: value` added at the end of the object at
    /// `path`, laid out like its neighbours. An existing `key` is an error: this adds, it
    /// never replaces. The result is parsed again before it is returned.
    ///
    /// ```
    /// use mecha10_jsonc::{Document, JsonPath};
    ///
    /// let doc = Document::parse("m.json", "{\n  \"name\": \"robot\" // ours\n}\n")?;
    /// let text = doc.with_member(&JsonPath::root(), "version", &"0.1.0".into())?;
    /// assert_eq!(text, "{\n  \"name\": \"robot\", // ours\n  \"version\": \"0.1.0\"\n}\n");
    /// # Ok::<(), mecha10_jsonc::Error>(())
    /// ```
    pub fn with_member(&self, path: &JsonPath, key: &str, value: &Value) -> Result<String> {
        let Some(Value::Object(members)) = self.get(path) else {
            return Err(self.not_a(path, "an object"));
        };
        if members.contains_key(key) {
            return Err(Error::at(
                self,
                &path.clone().key(key),
                format!("`{key}` is here already"),
                None,
            ));
        }
        // The last member in the text, which is not the last in the map's order.
        let last = members
            .keys()
            .filter_map(|k| self.span(&path.clone().key(k)))
            .map(|s| (s.key.map_or(s.value.start, |k| k.start), s.value.end))
            .max_by_key(|&(_, end)| end);
        let quoted = Value::from(key).to_string();
        self.with_item(path, last, |indent, unit| {
            format!("{quoted}: {}", render(value, indent, unit))
        })
    }

    fn not_a(&self, path: &JsonPath, what: &str) -> Error {
        let hint = match self.get(path) {
            None => "the value is not there".to_string(),
            Some(v) => format!("found {}", kind(v)),
        };
        Error::at(self, path, format!("expected {what}"), Some(hint))
    }

    /// Inserts an item rendered by `item(indent, unit)` after the container's last item
    /// (`last`: where it starts and ends) or into the empty container.
    fn with_item(
        &self,
        path: &JsonPath,
        last: Option<(usize, usize)>,
        item: impl Fn(&str, &str) -> String,
    ) -> Result<String> {
        let text = self.text();
        let container = self
            .span(path)
            .ok_or_else(|| self.not_a(path, "a value"))?
            .value;
        let (open, close) = (container.start, container.end - 1);
        let unit = indent_unit(text);
        let outer = line_indent(text, open);
        let mut edits: Vec<(usize, String)> = Vec::new();
        match last {
            None => {
                let inner = &text[open + 1..close];
                // Objects get one member per line; arrays stay on one line unless they are
                // written across lines already.
                let block = inner.contains('\n') || text.as_bytes()[open] == b'{';
                let new = if block {
                    let indent = format!("{outer}{unit}");
                    format!("\n{indent}{}\n{outer}", item(&indent, unit))
                } else {
                    item(outer, unit)
                };
                if inner.trim().is_empty() {
                    return self.reparsed(splice(text, open + 1..close, &new));
                }
                // Only comments inside: the item goes after them.
                edits.push((close, new));
            }
            Some((start, end)) => {
                let after = skip_trivia(text, end);
                let (comma_at, after_comma) = match text.as_bytes().get(after) {
                    Some(b',') => (None, after + 1),
                    _ => (Some(end), end),
                };
                let multi_line = text[open..start].contains('\n');
                if multi_line {
                    let indent = line_indent(text, start);
                    let line_end = text[after_comma..]
                        .find('\n')
                        .map_or(text.len(), |i| after_comma + i);
                    // After what ends the last item's line (a comment), unless the container
                    // closes on that line or a block comment runs past it.
                    let open_block = block_comment_runs_past(text, after_comma, line_end);
                    let at = if close < line_end || open_block {
                        after_comma
                    } else {
                        line_end
                    };
                    let at = text[..at]
                        .trim_end_matches([' ', '\t'])
                        .len()
                        .max(after_comma);
                    edits.push((at, format!("\n{indent}{}", item(indent, unit))));
                } else {
                    edits.push((after_comma, format!(" {}", item(outer, unit))));
                }
                if let Some(at) = comma_at {
                    edits.push((at, ",".to_string()));
                }
            }
        }
        let mut out = text.to_string();
        edits.sort_by_key(|e| std::cmp::Reverse(e.0));
        for (at, insert) in edits {
            out.insert_str(at, &insert);
        }
        self.reparsed(out)
    }

    fn reparsed(&self, text: String) -> Result<String> {
        Document::parse(self.name(), text.as_str())?;
        Ok(text)
    }
}

fn splice(text: &str, range: std::ops::Range<usize>, with: &str) -> String {
    let mut out = String::with_capacity(text.len() + with.len());
    out.push_str(&text[..range.start]);
    out.push_str(with);
    out.push_str(&text[range.end..]);
    out
}

/// `value` as JSON text laid out as a person would write it: scalars, short arrays of
/// scalars (`["a", "b"]`) and short objects of scalars (`{ "output": "/chatter" }`) on one
/// line, everything else one item per line, indented two spaces a level, with a final newline.
///
/// ```
/// let value = serde_json::json!({"dev": {"rate_hz": 5.0, "topics": {"publishes": [{"output": "/x"}]}}});
/// assert_eq!(
///     mecha10_jsonc::to_string_pretty(&value),
///     "{\n  \"dev\": {\n    \"rate_hz\": 5.0,\n    \"topics\": {\n      \"publishes\": [{ \"output\": \"/x\" }]\n    }\n  }\n}\n"
/// );
/// ```
pub fn to_string_pretty(value: &Value) -> String {
    format!("{}\n", render(value, "", "  "))
}

/// `value` as [`to_string_pretty`] lays it out, its lines after the first indented from
/// `indent` in steps of `unit`.
fn render(value: &Value, indent: &str, unit: &str) -> String {
    if let Some(line) = one_line(value) {
        return line;
    }
    let inner = format!("{indent}{unit}");
    match value {
        Value::Array(items) => {
            let lines: Vec<String> = items
                .iter()
                .map(|v| format!("{inner}{}", render(v, &inner, unit)))
                .collect();
            format!("[\n{}\n{indent}]", lines.join(",\n"))
        }
        Value::Object(members) => {
            let lines: Vec<String> = members
                .iter()
                .map(|(k, v)| {
                    let key = Value::from(k.as_str());
                    format!("{inner}{key}: {}", render(v, &inner, unit))
                })
                .collect();
            format!("{{\n{}\n{indent}}}", lines.join(",\n"))
        }
        scalar => scalar.to_string(),
    }
}

/// `value` on one line, if it is a scalar, or short and of scalars (or of one-line objects,
/// for an array).
fn one_line(value: &Value) -> Option<String> {
    const WIDTH: usize = 72;
    let text = match value {
        Value::Array(items) if items.is_empty() => "[]".to_string(),
        Value::Object(members) if members.is_empty() => "{}".to_string(),
        Value::Array(items) => {
            let parts = items
                .iter()
                .map(|v| match v {
                    Value::Array(_) => None,
                    Value::Object(_) => one_line(v),
                    scalar => Some(scalar.to_string()),
                })
                .collect::<Option<Vec<_>>>()?;
            format!("[{}]", parts.join(", "))
        }
        Value::Object(members) => {
            let parts = members
                .iter()
                .map(|(k, v)| match v {
                    Value::Array(_) | Value::Object(_) => None,
                    scalar => Some(format!("{}: {scalar}", Value::from(k.as_str()))),
                })
                .collect::<Option<Vec<_>>>()?;
            format!("{{ {} }}", parts.join(", "))
        }
        scalar => return Some(scalar.to_string()),
    };
    (text.len() <= WIDTH).then_some(text)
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

/// The offset of the first byte at or after `from` that is not whitespace or a comment.
fn skip_trivia(text: &str, mut from: usize) -> usize {
    let bytes = text.as_bytes();
    loop {
        match bytes.get(from..from + 2) {
            Some(b"//") => {
                from = text[from..].find('\n').map_or(text.len(), |i| from + i);
                continue;
            }
            Some(b"/*") => {
                from = text[from + 2..]
                    .find("*/")
                    .map_or(text.len(), |i| from + 2 + i + 2);
                continue;
            }
            _ => {}
        }
        match bytes.get(from) {
            Some(b' ' | b'\t' | b'\n' | b'\r') => from += 1,
            _ => return from,
        }
    }
}

/// Whether, reading trivia from `from`, a block comment opens before `line_end` and closes
/// after it.
fn block_comment_runs_past(text: &str, mut from: usize, line_end: usize) -> bool {
    while from < line_end {
        match text.as_bytes().get(from..from + 2) {
            Some(b"//") => return false,
            Some(b"/*") => match text[from + 2..].find("*/") {
                Some(i) if from + 2 + i + 2 <= line_end => from += 2 + i + 2,
                _ => return true,
            },
            _ => from += 1,
        }
    }
    false
}

/// The spaces and tabs that start the line holding `offset`.
fn line_indent(text: &str, offset: usize) -> &str {
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = &text[start..];
    &line[..line.len() - line.trim_start_matches([' ', '\t']).len()]
}

/// The file's indentation step: the first indented line's leading whitespace, else two
/// spaces.
fn indent_unit(text: &str) -> &str {
    text.lines()
        .map(|l| &l[..l.len() - l.trim_start_matches([' ', '\t']).len()])
        .find(|w| !w.is_empty())
        .unwrap_or("  ")
}

#[cfg(test)]
mod tests;
