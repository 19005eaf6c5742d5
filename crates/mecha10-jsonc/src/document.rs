//! [`Document`]: a parsed file that remembers where every value came from.

use std::ops::Range;
use std::path::Path;

use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::de::{PathNode, ValueDeserializer};
use crate::error::{Error, ErrorKind, Result};
use crate::parser::{self, SpanNode};
use crate::path::{JsonPath, Segment};

/// Where a value sits in the source text, as byte offsets.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Span {
    /// The member's key including its quotes, for object members; `None` for array
    /// elements and the top-level value.
    pub key: Option<Range<usize>>,
    /// The value, from its first to its last character (quotes and brackets included).
    pub value: Range<usize>,
}

/// A parsed JSON-with-comments file: its name, its text, its value, and the span of
/// every value in it.
///
/// ```
/// use mecha10_jsonc::{Document, JsonPath};
///
/// let text = "{\n  // how often to speak\n  \"interval_secs\": 2,\n}\n";
/// let doc = Document::parse("speaker.json", text)?;
/// let path = JsonPath::root().key("interval_secs");
/// assert_eq!(doc.get(&path), Some(&serde_json::json!(2)));
/// assert_eq!(doc.location(&path), Some((3, 20)));
/// let secs: u64 = doc.deserialize_at(&path)?;
/// assert_eq!(secs, 2);
/// # Ok::<(), mecha10_jsonc::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Document {
    name: String,
    text: String,
    value: Value,
    spans: SpanNode,
    lines: LineIndex,
}

impl Document {
    /// Parses `text`, naming it `name` in errors (a display path such as
    /// `configs/nodes/@mecha10/speaker/config.json`).
    ///
    /// The syntax is JSON (RFC 8259) with these additions, all of which config files
    /// written by hand tend to need:
    /// - `// line` and `/* block */` comments wherever whitespace may be;
    /// - one trailing comma before a closing `]` or `}`, so that members can be moved and
    ///   commented out line by line without fixing up the previous line;
    /// - a UTF-8 byte order mark at the very start, which some editors write.
    ///
    /// An object that has the same key twice is an error, naming both places: JSON leaves
    /// this undefined, and in a hand-written file the second is almost always a mistake.
    /// Nesting deeper than [`MAX_DEPTH`](crate::MAX_DEPTH) is an error rather than a stack
    /// overflow.
    pub fn parse(name: impl Into<String>, text: impl Into<String>) -> Result<Document> {
        let name = name.into();
        let text = text.into();
        let lines = LineIndex::new(&text);
        match parser::parse(&text, &lines) {
            Ok((value, spans)) => Ok(Document {
                name,
                text,
                value,
                spans,
                lines,
            }),
            Err(e) => Err(Error::in_source(
                e.kind, &name, &text, &lines, None, e.range, e.hint,
            )),
        }
    }

    /// Reads and parses the file at `path`, naming it by `path` in errors.
    pub fn read(path: &Path) -> Result<Document> {
        let name = path.display().to_string();
        let bytes = match std::fs::read(path) {
            Ok(bytes) => bytes,
            Err(e) => return Err(Error::unlocated(ErrorKind::Io(e), name, None)),
        };
        match String::from_utf8(bytes) {
            Ok(text) => Document::parse(name, text),
            Err(e) => {
                let valid = e.utf8_error().valid_up_to();
                let bytes = e.into_bytes();
                let prefix = String::from_utf8_lossy(&bytes[..valid]);
                let lines = LineIndex::new(&prefix);
                let message = format!("the file is not valid UTF-8 (byte 0x{:02x})", bytes[valid]);
                let hint = Some("save the file as UTF-8".to_owned());
                Err(Error::in_source(
                    ErrorKind::Syntax { message },
                    &name,
                    &prefix,
                    &lines,
                    None,
                    valid..valid,
                    hint,
                ))
            }
        }
    }

    /// The display name given to [`Document::parse`].
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The source text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The parsed value.
    pub fn value(&self) -> &Value {
        &self.value
    }

    /// The parsed value, taking it out of the document.
    pub fn into_value(self) -> Value {
        self.value
    }

    /// The value at `path`, if there is one.
    pub fn get(&self, path: &JsonPath) -> Option<&Value> {
        path.lookup(&self.value)
    }

    /// Where the value at `path` (and its key, for an object member) is in the text.
    pub fn span(&self, path: &JsonPath) -> Option<Span> {
        self.spans.find(path).map(|node| node.span.clone())
    }

    /// Line and column (1-based; the column counts characters, not bytes) of the value
    /// at `path`.
    pub fn location(&self, path: &JsonPath) -> Option<(usize, usize)> {
        let span = self.span(path)?;
        Some(self.line_column(span.value.start))
    }

    /// Line and column (1-based; the column counts characters) of a byte offset into the
    /// text. An offset inside a character counts as that character; one past the end as
    /// the end.
    pub fn line_column(&self, offset: usize) -> (usize, usize) {
        self.lines.line_column(&self.text, offset)
    }

    /// Deserializes the whole document into `T`; see [`Document::deserialize_at`].
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T> {
        self.deserialize_at(&JsonPath::root())
    }

    /// Deserializes the value at `path` into `T`.
    ///
    /// When that fails, the error names the full path from the document's root of the
    /// field at fault and points at its value; at the key for an unknown field, and at the
    /// enclosing object for a missing one. Unknown fields and variants get a "did you
    /// mean" when a known name is close.
    ///
    /// ```
    /// use mecha10_jsonc::{Document, JsonPath};
    ///
    /// #[derive(serde::Deserialize, Debug)]
    /// #[serde(deny_unknown_fields)]
    /// struct Dev { interval_secs: u64 }
    ///
    /// let doc = Document::parse("speaker.json", r#"{"dev": {"interval_sec": 2}}"#).unwrap();
    /// let error = doc.deserialize_at::<Dev>(&JsonPath::root().key("dev")).unwrap_err();
    /// assert_eq!(
    ///     error.to_string(),
    ///     "speaker.json:1:10: dev.interval_sec: unknown field `interval_sec`; did you mean `interval_secs`?"
    /// );
    /// ```
    pub fn deserialize_at<T: DeserializeOwned>(&self, path: &JsonPath) -> Result<T> {
        let Some(value) = self.get(path) else {
            return Err(self.absent(path));
        };
        let root = PathNode::Root;
        T::deserialize(ValueDeserializer::new(value, &root))
            .map_err(|e| crate::de::located(self, path, e))
    }

    /// The error for a `path` that leads nowhere: reported at the deepest value that exists.
    fn absent(&self, path: &JsonPath) -> Error {
        let mut found = JsonPath::root();
        let mut value = &self.value;
        for segment in path.segments() {
            let next = match segment {
                Segment::Key(key) => value.as_object().map(|o| o.get(key)),
                Segment::Index(index) => value.as_array().map(|a| a.get(*index)),
            };
            let kind = match (next, segment) {
                (Some(Some(child)), _) => {
                    value = child;
                    found.push(segment.clone());
                    continue;
                }
                (Some(None), Segment::Key(key)) => ErrorKind::MissingField { field: key.clone() },
                (Some(None), Segment::Index(index)) => ErrorKind::Invalid {
                    message: format!(
                        "expected an array of at least {} elements, found {}",
                        index + 1,
                        value.as_array().map_or(0, Vec::len)
                    ),
                },
                (None, Segment::Key(_)) => ErrorKind::InvalidType {
                    expected: "an object".to_owned(),
                    found: crate::de::describe_value(value),
                },
                (None, Segment::Index(_)) => ErrorKind::InvalidType {
                    expected: "an array".to_owned(),
                    found: crate::de::describe_value(value),
                },
            };
            let range = self.value_range(&found);
            return Error::located(kind, self, Some(found), range, None);
        }
        // Unreachable when `get` failed, but an error is still the honest answer.
        let range = self.value_range(&found);
        Error::located(
            ErrorKind::Invalid {
                message: "no value here".to_owned(),
            },
            self,
            Some(found),
            range,
            None,
        )
    }

    pub(crate) fn lines(&self) -> &LineIndex {
        &self.lines
    }

    /// The value range of `path`, or of its nearest ancestor in the document.
    pub(crate) fn value_range(&self, path: &JsonPath) -> Range<usize> {
        self.spans.find_nearest(path).span.value.clone()
    }

    /// The key range of `path` if it is an object member, else its value range.
    pub(crate) fn key_range(&self, path: &JsonPath) -> Range<usize> {
        let span = &self.spans.find_nearest(path).span;
        span.key.clone().unwrap_or_else(|| span.value.clone())
    }
}

/// Byte offsets where lines start, to turn offsets into line:column.
#[derive(Debug, Clone)]
pub(crate) struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    pub(crate) fn new(text: &str) -> LineIndex {
        let starts = std::iter::once(0)
            .chain(
                text.bytes()
                    .enumerate()
                    .filter(|&(_, b)| b == b'\n')
                    .map(|(i, _)| i + 1),
            )
            .collect();
        LineIndex { starts }
    }

    /// 1-based line and character column of `offset`, clamped into `text`.
    pub(crate) fn line_column(&self, text: &str, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&start| start <= offset);
        let start = self.starts[line - 1];
        (line, text[start..offset].chars().count() + 1)
    }

    /// The byte range of 1-based `line`, including its line break.
    pub(crate) fn line_range(&self, text: &str, line: usize) -> Range<usize> {
        let start = self.starts[line - 1];
        let end = self.starts.get(line).copied().unwrap_or(text.len());
        start..end
    }
}

#[cfg(test)]
mod tests;
