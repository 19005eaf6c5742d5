//! [`Error`]: what went wrong, where, and how to fix it.

use std::fmt::{self, Write as _};
use std::ops::Range;

use crate::document::{Document, LineIndex};
use crate::path::JsonPath;

/// The result type of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What kind of mistake an [`Error`] reports; its `Display` is the error's message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file could not be read.
    #[error("cannot read the file: {0}")]
    Io(#[source] std::io::Error),
    /// The text is not JSON with comments.
    #[error("{message}")]
    Syntax {
        /// What was expected and what was found.
        message: String,
    },
    /// An object has the same key twice.
    #[error("duplicate key `{key}`; it is already defined at {first_line}:{first_column}")]
    DuplicateKey {
        /// The repeated key.
        key: String,
        /// Line (1-based) of the first definition.
        first_line: usize,
        /// Column (1-based, in characters) of the first definition.
        first_column: usize,
    },
    /// Arrays and objects are nested deeper than the parser allows.
    #[error("too deeply nested: more than {limit} levels of arrays and objects")]
    TooDeep {
        /// The greatest nesting accepted, [`MAX_DEPTH`](crate::MAX_DEPTH).
        limit: usize,
    },
    /// A value has the wrong type, such as a string where a number belongs.
    #[error("expected {expected}, found {found}")]
    InvalidType {
        /// The type the field takes, in words ("a number").
        expected: String,
        /// The value that is there, in words ("a string \"2\"").
        found: String,
    },
    /// A required field is absent.
    #[error("missing field `{field}`")]
    MissingField {
        /// The absent field.
        field: String,
    },
    /// An object has a field that the type does not know.
    #[error("unknown field `{field}`{}", did_you_mean(.suggestion))]
    UnknownField {
        /// The field as written.
        field: String,
        /// The known field closest to it, if one is close.
        suggestion: Option<String>,
        /// Every known field.
        expected: Vec<String>,
    },
    /// A name that should pick one of a fixed set of variants picks none.
    #[error("unknown variant `{variant}`{}", did_you_mean(.suggestion))]
    UnknownVariant {
        /// The name as written.
        variant: String,
        /// The known variant closest to it, if one is close.
        suggestion: Option<String>,
        /// Every known variant.
        expected: Vec<String>,
    },
    /// A value breaks a rule of its field: out of range, wrong length, or a check of the
    /// caller's own ([`Error::at`]).
    #[error("{message}")]
    Invalid {
        /// What rule the value breaks.
        message: String,
    },
}

fn did_you_mean(suggestion: &Option<String>) -> String {
    match suggestion {
        Some(name) => format!("; did you mean `{name}`?"),
        None => String::new(),
    }
}

/// A mistake in a document, located by file, line:column and JSON path.
///
/// `Display` writes the one-line headline `<file>:<line>:<col>: <path>: <message>`,
/// leaving out what is not known. The alternate form `{:#}`, like [`Error::render`], adds
/// the offending source line with a caret under the mistake and the hint:
///
/// ```text
/// configs/nodes/@mecha10/speaker/config.json:3:22: dev.interval_secs: expected a number, found a string "2"
///   |
/// 3 |     "interval_secs": "2",
///   |                      ^^^
///   = hint: write it without quotes: 2
/// ```
pub struct Error {
    // Boxed: errors travel through many `Result`s and the details are large.
    inner: Box<Inner>,
}

#[derive(Debug)]
struct Inner {
    kind: ErrorKind,
    file: String,
    path: Option<JsonPath>,
    location: Option<(usize, usize)>,
    hint: Option<String>,
    snippet: Option<Snippet>,
}

/// The source line an error points into, copied so the error outlives its document.
#[derive(Debug)]
struct Snippet {
    line: usize,
    text: String,
    caret_start: usize,
    caret_len: usize,
}

impl Error {
    /// An error about the value at `path` in `doc`, pointing at that value.
    ///
    /// This is how other crates report a value that parses but breaks one of their rules.
    /// If `path` is not in the document, the error points at its nearest ancestor that is.
    ///
    /// ```
    /// use mecha10_jsonc::{Document, Error, JsonPath};
    ///
    /// let doc = Document::parse("robot.json", "{\"speed\": -1}").unwrap();
    /// let path = JsonPath::root().key("speed");
    /// let error = Error::at(&doc, &path, "speed must not be negative", Some("use 0 to stand still".into()));
    /// assert_eq!(error.to_string(), "robot.json:1:11: speed: speed must not be negative");
    /// ```
    pub fn at(
        doc: &Document,
        path: &JsonPath,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> Error {
        let kind = ErrorKind::Invalid {
            message: message.into(),
        };
        Error::located(kind, doc, Some(path.clone()), doc.value_range(path), hint)
    }

    /// Like [`Error::at`], but pointing at the key of the member at `path` (its value when
    /// it has no key), for mistakes in the name rather than the value.
    pub fn at_key(
        doc: &Document,
        path: &JsonPath,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> Error {
        let kind = ErrorKind::Invalid {
            message: message.into(),
        };
        Error::located(kind, doc, Some(path.clone()), doc.key_range(path), hint)
    }

    /// An error pointing at the byte range `range` of `doc`'s text, for a mistake inside a
    /// value (say, one bad character of a topic name).
    ///
    /// A range that is out of bounds or not on character boundaries is narrowed to one
    /// that is.
    pub fn at_range(
        doc: &Document,
        path: Option<&JsonPath>,
        range: Range<usize>,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> Error {
        let kind = ErrorKind::Invalid {
            message: message.into(),
        };
        Error::located(kind, doc, path.cloned(), range, hint)
    }

    /// An error about a file as a whole, with no line or path.
    pub fn in_file(
        file: impl Into<String>,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> Error {
        let kind = ErrorKind::Invalid {
            message: message.into(),
        };
        Error::unlocated(kind, file.into(), hint)
    }

    /// The same error, its file named relative to `root` when it lies under it (a file
    /// read by its absolute path is shown as the user knows it, `behaviors/x.json`).
    #[must_use]
    pub fn relative_to(mut self, root: &std::path::Path) -> Error {
        if let Ok(relative) = std::path::Path::new(&self.inner.file).strip_prefix(root) {
            self.inner.file = relative.display().to_string();
        }
        self
    }

    /// This error with `hint` in place of any hint it had.
    #[must_use]
    pub fn with_hint(mut self, hint: impl Into<String>) -> Error {
        self.inner.hint = Some(hint.into());
        self
    }

    pub(crate) fn unlocated(kind: ErrorKind, file: String, hint: Option<String>) -> Error {
        Error {
            inner: Box::new(Inner {
                kind,
                file,
                path: None,
                location: None,
                hint,
                snippet: None,
            }),
        }
    }

    pub(crate) fn located(
        kind: ErrorKind,
        doc: &Document,
        path: Option<JsonPath>,
        range: Range<usize>,
        hint: Option<String>,
    ) -> Error {
        Error::in_source(kind, doc.name(), doc.text(), doc.lines(), path, range, hint)
    }

    pub(crate) fn in_source(
        kind: ErrorKind,
        file: &str,
        text: &str,
        lines: &LineIndex,
        path: Option<JsonPath>,
        range: Range<usize>,
        hint: Option<String>,
    ) -> Error {
        let start = floor_char_boundary(text, range.start);
        let end = floor_char_boundary(text, range.end.max(start));
        let (line, column) = lines.line_column(text, start);
        let line_range = lines.line_range(text, line);
        let line_text = text[line_range.clone()].trim_end_matches(['\n', '\r']);
        let caret_end = end.min(line_range.start + line_text.len());
        let caret_len = text
            .get(start..caret_end)
            .map_or(0, |s| s.chars().count())
            .max(1);
        Error {
            inner: Box::new(Inner {
                kind,
                file: file.to_owned(),
                path,
                location: Some((line, column)),
                hint,
                snippet: Some(Snippet {
                    line,
                    text: line_text.to_owned(),
                    caret_start: column - 1,
                    caret_len,
                }),
            }),
        }
    }

    /// What kind of mistake this is.
    pub fn kind(&self) -> &ErrorKind {
        &self.inner.kind
    }

    /// The file's display name.
    pub fn file(&self) -> &str {
        &self.inner.file
    }

    /// The JSON path of the offending value, when the mistake is in one.
    pub fn path(&self) -> Option<&JsonPath> {
        self.inner.path.as_ref()
    }

    /// Line and column (both 1-based, the column in characters), when known.
    pub fn line_column(&self) -> Option<(usize, usize)> {
        self.inner.location
    }

    /// The message alone, without file, location or path.
    pub fn message(&self) -> String {
        self.inner.kind.to_string()
    }

    /// How to fix it, when there is advice to give.
    pub fn hint(&self) -> Option<&str> {
        self.inner.hint.as_deref()
    }

    /// The headline, the source line with a caret under the mistake, and the hint, as
    /// shown at the top of [`Error`]. Lines are separated by `\n`, with no final newline.
    pub fn render(&self) -> String {
        let mut out = self.to_string();
        let inner = &self.inner;
        let gutter = inner
            .snippet
            .as_ref()
            .map_or(1, |s| s.line.to_string().len());
        let pad = " ".repeat(gutter);
        if let Some(snippet) = &inner.snippet {
            // Tabs are kept in the padding so the caret lines up however tabs are shown.
            let indent: String = snippet
                .text
                .chars()
                .take(snippet.caret_start)
                .map(|c| if c == '\t' { '\t' } else { ' ' })
                .collect();
            let _ = write!(out, "\n{pad} |");
            let _ = write!(out, "\n{} | {}", snippet.line, snippet.text);
            if snippet.text.is_empty() {
                out.pop();
            }
            let _ = write!(out, "\n{pad} | {indent}{}", "^".repeat(snippet.caret_len));
        }
        if let Some(hint) = &inner.hint {
            let _ = write!(out, "\n{pad} = hint: {hint}");
        }
        out
    }
}

/// The largest char boundary of `text` at or before `offset`.
fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if f.alternate() {
            return f.write_str(&self.render());
        }
        let inner = &self.inner;
        f.write_str(&inner.file)?;
        if let Some((line, column)) = inner.location {
            write!(f, ":{line}:{column}")?;
        }
        if let Some(path) = &inner.path {
            write!(f, ": {path}")?;
        }
        write!(f, ": {}", inner.kind)
    }
}

impl fmt::Debug for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The rendered form is what a failing test should show.
        write!(f, "{:#}", self)
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.inner.kind)
    }
}

#[cfg(test)]
mod tests;
