//! A recursive-descent parser for JSON with comments that records the span of every
//! value it builds.

use std::collections::HashMap;
use std::ops::Range;

use serde_json::{Map, Number, Value};

use crate::document::{LineIndex, Span};
use crate::error::ErrorKind;
use crate::path::{JsonPath, Segment};

/// The deepest nesting of arrays and objects that [`Document::parse`](crate::Document::parse)
/// accepts. Past it, parsing stops with an error instead of risking the stack; no config
/// file comes near it.
pub const MAX_DEPTH: usize = 128;

/// The spans of a value and, for arrays and objects, of everything inside it.
#[derive(Debug, Clone)]
pub(crate) struct SpanNode {
    pub(crate) span: Span,
    children: Children,
}

#[derive(Debug, Clone)]
enum Children {
    Leaf,
    Object(HashMap<String, SpanNode>),
    Array(Vec<SpanNode>),
}

impl SpanNode {
    fn child(&self, segment: &Segment) -> Option<&SpanNode> {
        match (&self.children, segment) {
            (Children::Object(members), Segment::Key(key)) => members.get(key),
            (Children::Array(elements), Segment::Index(index)) => elements.get(*index),
            _ => None,
        }
    }

    pub(crate) fn find(&self, path: &JsonPath) -> Option<&SpanNode> {
        path.segments()
            .iter()
            .try_fold(self, |node, segment| node.child(segment))
    }

    /// The node at `path`, or at the longest prefix of `path` that exists.
    pub(crate) fn find_nearest(&self, path: &JsonPath) -> &SpanNode {
        let mut node = self;
        for segment in path.segments() {
            match node.child(segment) {
                Some(child) => node = child,
                None => break,
            }
        }
        node
    }
}

/// A syntax error before it is given a file name and line:column.
#[derive(Debug)]
pub(crate) struct SyntaxError {
    pub(crate) kind: ErrorKind,
    pub(crate) range: Range<usize>,
    pub(crate) hint: Option<String>,
}

type Parsed<T> = Result<T, SyntaxError>;

/// Parses `text` into its value and the spans of everything in it.
pub(crate) fn parse(text: &str, lines: &LineIndex) -> Parsed<(Value, SpanNode)> {
    let mut parser = Parser {
        text,
        bytes: text.as_bytes(),
        pos: 0,
        lines,
        open: Vec::new(),
    };
    if text.starts_with('\u{feff}') {
        parser.pos = '\u{feff}'.len_utf8();
    }
    parser.skip_trivia()?;
    if parser.at_end() {
        return Err(parser.error_at(
            parser.pos..parser.pos,
            "the file has no JSON value; it is empty or holds only comments".to_owned(),
            None,
        ));
    }
    let parsed = parser.value(None)?;
    parser.skip_trivia()?;
    if !parser.at_end() {
        let (_, len) = parser.found();
        return Err(parser.error_at(
            parser.pos..parser.pos + len,
            "trailing text after the JSON value".to_owned(),
            Some("a file holds a single JSON value; to hold several, put them in an array or an object".to_owned()),
        ));
    }
    Ok(parsed)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Container {
    Object,
    Array,
}

struct Parser<'t> {
    text: &'t str,
    bytes: &'t [u8],
    pos: usize,
    lines: &'t LineIndex,
    /// The arrays and objects being parsed, innermost last, with where each opened.
    open: Vec<(Container, usize)>,
}

impl Parser<'_> {
    fn at_end(&self) -> bool {
        self.pos >= self.bytes.len()
    }

    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.pos).copied()
    }

    fn error_at(&self, range: Range<usize>, message: String, hint: Option<String>) -> SyntaxError {
        SyntaxError {
            kind: ErrorKind::Syntax { message },
            range,
            hint,
        }
    }

    /// A description of the token at the current position, for "found ..." and its length
    /// in bytes.
    fn found(&self) -> (String, usize) {
        let rest = &self.text[self.pos..];
        let Some(c) = rest.chars().next() else {
            return ("end of file".to_owned(), 0);
        };
        if c.is_alphanumeric() || c == '_' {
            let len = rest
                .char_indices()
                .find(|&(_, c)| !(c.is_alphanumeric() || c == '_'))
                .map_or(rest.len(), |(i, _)| i);
            let word = &rest[..len];
            let shown = match word.char_indices().nth(24) {
                Some((cut, _)) => format!("{}…", &word[..cut]),
                None => word.to_owned(),
            };
            (format!("`{shown}`"), len)
        } else if c.is_control() || c.is_whitespace() {
            (
                format!("the character U+{:04X}", u32::from(c)),
                c.len_utf8(),
            )
        } else {
            (format!("`{c}`"), c.len_utf8())
        }
    }

    /// An error "<expected>, found <token>" at the current position.
    fn unexpected(&self, expected: &str, hint: Option<String>) -> SyntaxError {
        if self.at_end() {
            return self.end_of_file();
        }
        let (found, len) = self.found();
        let hint = hint.or_else(|| self.hint_for_token());
        self.error_at(
            self.pos..self.pos + len,
            format!("{expected}, found {found}"),
            hint,
        )
    }

    /// Advice for common non-JSON tokens at the current position.
    fn hint_for_token(&self) -> Option<String> {
        let rest = &self.text[self.pos..];
        let word: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let hint = match word.as_str() {
            "True" | "TRUE" => "JSON booleans are lowercase: `true`",
            "False" | "FALSE" => "JSON booleans are lowercase: `false`",
            "None" | "Null" | "NULL" | "nil" | "undefined" => "write a missing value as `null`",
            "NaN" | "Infinity" | "inf" => "JSON has no NaN or infinity; write a number or `null`",
            "" => match rest.chars().next() {
                Some('\'') => "JSON strings and keys are written in double quotes `\"`",
                Some('/') => "a comment starts with `//` or `/*`",
                Some('+') => "JSON numbers have no leading `+`",
                Some('.') => "a number needs a digit before the point, as in `0.5`",
                _ => return None,
            },
            _ => return None,
        };
        Some(hint.to_owned())
    }

    /// The error for running out of text inside a value.
    fn end_of_file(&self) -> SyntaxError {
        // Point just past the last real content, not at a trailing newline's empty line.
        let end = self.text.trim_end().len();
        match self.open.last() {
            Some(&(container, at)) => {
                let (line, column) = self.lines.line_column(self.text, at);
                let (what, closer) = match container {
                    Container::Object => ("an object", '}'),
                    Container::Array => ("an array", ']'),
                };
                self.error_at(
                    end..end,
                    format!(
                        "unexpected end of file; {what} opened at {line}:{column} is not closed"
                    ),
                    Some(format!("close it with `{closer}`")),
                )
            }
            None => self.error_at(
                end..end,
                "unexpected end of file; expected a value".to_owned(),
                None,
            ),
        }
    }

    /// Skips whitespace and comments.
    fn skip_trivia(&mut self) -> Parsed<()> {
        while let Some(b) = self.peek() {
            match b {
                b' ' | b'\t' | b'\n' | b'\r' => self.pos += 1,
                b'/' if self.bytes.get(self.pos + 1) == Some(&b'/') => {
                    self.pos = self.text[self.pos..]
                        .find('\n')
                        .map_or(self.text.len(), |i| self.pos + i);
                }
                b'/' if self.bytes.get(self.pos + 1) == Some(&b'*') => {
                    let start = self.pos;
                    match self.text[start + 2..].find("*/") {
                        Some(i) => self.pos = start + 2 + i + 2,
                        None => {
                            return Err(self.error_at(
                                start..start + 2,
                                "unterminated block comment".to_owned(),
                                Some("close the comment with `*/`".to_owned()),
                            ))
                        }
                    }
                }
                _ => break,
            }
        }
        Ok(())
    }

    fn value(&mut self, key: Option<Range<usize>>) -> Parsed<(Value, SpanNode)> {
        let start = self.pos;
        let value = match self.peek() {
            Some(b'{') => return self.object(key),
            Some(b'[') => return self.array(key),
            Some(b'"') => Value::String(self.string()?),
            Some(b'-' | b'0'..=b'9') => Value::Number(self.number()?),
            _ => self.literal()?,
        };
        let span = Span {
            key,
            value: start..self.pos,
        };
        Ok((
            value,
            SpanNode {
                span,
                children: Children::Leaf,
            },
        ))
    }

    fn literal(&mut self) -> Parsed<Value> {
        let rest = &self.bytes[self.pos..];
        let len = rest
            .iter()
            .position(|b| !(b.is_ascii_alphanumeric() || *b == b'_'))
            .unwrap_or(rest.len());
        let value = match &rest[..len] {
            b"true" => Value::Bool(true),
            b"false" => Value::Bool(false),
            b"null" => Value::Null,
            _ => return Err(self.unexpected("expected a value", None)),
        };
        self.pos += len;
        Ok(value)
    }

    /// Notes that a container opens at the current position, refusing to go too deep.
    fn enter(&mut self, container: Container) -> Parsed<()> {
        if self.open.len() >= MAX_DEPTH {
            return Err(SyntaxError {
                kind: ErrorKind::TooDeep { limit: MAX_DEPTH },
                range: self.pos..self.pos + 1,
                hint: None,
            });
        }
        self.open.push((container, self.pos));
        self.pos += 1;
        Ok(())
    }

    /// Advice when a separator is missing between two items, the most common slip.
    fn missing_comma_hint(&self, item_end: usize, closer: char) -> Option<String> {
        let next = self.text[self.pos..].chars().next()?;
        let (container, at) = *self.open.last()?;
        if matches!(next, '"' | '{' | '[' | '-' | '0'..='9') || next.is_alphabetic() {
            let between = &self.text[item_end..self.pos];
            if between.contains('\n') {
                let (line, _) = self.lines.line_column(self.text, item_end);
                return Some(format!("is a `,` missing at the end of line {line}?"));
            }
            return Some("is a `,` missing before it?".to_owned());
        }
        if matches!(next, '}' | ']') {
            let (line, column) = self.lines.line_column(self.text, at);
            let what = match container {
                Container::Object => "object",
                Container::Array => "array",
            };
            return Some(format!(
                "the {what} opened at {line}:{column} is closed by `{closer}`"
            ));
        }
        None
    }

    fn object(&mut self, key: Option<Range<usize>>) -> Parsed<(Value, SpanNode)> {
        let start = self.pos;
        self.enter(Container::Object)?;
        let mut map = Map::new();
        let mut members: HashMap<String, SpanNode> = HashMap::new();
        loop {
            self.skip_trivia()?;
            match self.peek() {
                Some(b'}') => break,
                Some(b'"') => {}
                _ => {
                    let hint = self.bare_key_hint();
                    return Err(self.unexpected("expected a string key or `}`", hint));
                }
            }
            let key_start = self.pos;
            let name = self.string()?;
            let key_range = key_start..self.pos;
            self.skip_trivia()?;
            if self.peek() != Some(b':') {
                let hint = (self.peek() == Some(b'='))
                    .then(|| "JSON separates a key from its value with `:`".to_owned());
                return Err(self.unexpected(
                    &format!("expected `:` after the key {}", &self.text[key_range]),
                    hint,
                ));
            }
            self.pos += 1;
            self.skip_trivia()?;
            let (value, node) = self.value(Some(key_range.clone()))?;
            if let Some(first) = members.get(&name) {
                let first_at = first
                    .span
                    .key
                    .as_ref()
                    .map_or(first.span.value.start, |k| k.start);
                let (first_line, first_column) = self.lines.line_column(self.text, first_at);
                return Err(SyntaxError {
                    kind: ErrorKind::DuplicateKey {
                        key: name,
                        first_line,
                        first_column,
                    },
                    range: key_range,
                    hint: Some("remove one of the two".to_owned()),
                });
            }
            map.insert(name.clone(), value);
            members.insert(name, node);
            let member_end = self.pos;
            self.skip_trivia()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b'}') => break,
                _ => {
                    let hint = self.missing_comma_hint(member_end, '}');
                    return Err(self.unexpected("expected `,` or `}` after an object member", hint));
                }
            }
        }
        self.pos += 1;
        self.open.pop();
        let span = Span {
            key,
            value: start..self.pos,
        };
        let children = Children::Object(members);
        Ok((Value::Object(map), SpanNode { span, children }))
    }

    /// Advice for a key written without double quotes.
    fn bare_key_hint(&self) -> Option<String> {
        let rest = &self.text[self.pos..];
        let word: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if word.is_empty() || word.starts_with(|c: char| c.is_ascii_digit()) {
            return None;
        }
        Some(format!("keys are written in double quotes: \"{word}\""))
    }

    fn array(&mut self, key: Option<Range<usize>>) -> Parsed<(Value, SpanNode)> {
        let start = self.pos;
        self.enter(Container::Array)?;
        let mut values = Vec::new();
        let mut elements = Vec::new();
        loop {
            self.skip_trivia()?;
            if self.peek() == Some(b']') {
                break;
            }
            let (value, node) = self.value(None)?;
            values.push(value);
            elements.push(node);
            let element_end = self.pos;
            self.skip_trivia()?;
            match self.peek() {
                Some(b',') => self.pos += 1,
                Some(b']') => break,
                _ => {
                    let hint = self.missing_comma_hint(element_end, ']');
                    return Err(self.unexpected("expected `,` or `]` after an array element", hint));
                }
            }
        }
        self.pos += 1;
        self.open.pop();
        let span = Span {
            key,
            value: start..self.pos,
        };
        let children = Children::Array(elements);
        Ok((Value::Array(values), SpanNode { span, children }))
    }

    /// Parses a string whose opening quote is at the current position.
    fn string(&mut self) -> Parsed<String> {
        let start = self.pos;
        self.pos += 1;
        let mut out = String::new();
        loop {
            let chunk = self.pos;
            while let Some(b) = self.peek() {
                if b == b'"' || b == b'\\' || b < 0x20 {
                    break;
                }
                self.pos += 1;
            }
            // The scan stops only at ASCII bytes or the end, so this is on char boundaries.
            out.push_str(&self.text[chunk..self.pos]);
            match self.peek() {
                Some(b'"') => {
                    self.pos += 1;
                    return Ok(out);
                }
                Some(b'\\') => self.escape(start, &mut out)?,
                Some(b'\n' | b'\r') => {
                    return Err(self.error_at(
                        start..start + 1,
                        "unterminated string".to_owned(),
                        Some("the line ends before the closing `\"`; to put a line break in a string, write `\\n`".to_owned()),
                    ))
                }
                Some(b) => {
                    let escaped = match b {
                        b'\t' => "\\t".to_owned(),
                        _ => format!("\\u{b:04x}"),
                    };
                    return Err(self.error_at(
                        self.pos..self.pos + 1,
                        format!("control character U+{b:04X} in a string"),
                        Some(format!("write it as `{escaped}`")),
                    ));
                }
                None => {
                    return Err(self.error_at(
                        start..start + 1,
                        "unterminated string".to_owned(),
                        Some("the file ends before the closing `\"`".to_owned()),
                    ))
                }
            }
        }
    }

    /// Parses the escape at the current position (a backslash) into `out`.
    fn escape(&mut self, string_start: usize, out: &mut String) -> Parsed<()> {
        let start = self.pos;
        self.pos += 1;
        let decoded = match self.peek() {
            Some(b'"') => '"',
            Some(b'\\') => '\\',
            Some(b'/') => '/',
            Some(b'b') => '\u{8}',
            Some(b'f') => '\u{c}',
            Some(b'n') => '\n',
            Some(b'r') => '\r',
            Some(b't') => '\t',
            Some(b'u') => {
                self.pos += 1;
                let c = self.unicode_escape(start)?;
                out.push(c);
                return Ok(());
            }
            Some(_) => {
                let c = self.text[self.pos..].chars().next().unwrap_or('\\');
                return Err(self.error_at(
                    start..self.pos + c.len_utf8(),
                    format!("invalid escape `\\{c}` in a string"),
                    Some(
                        "the escapes are \\\" \\\\ \\/ \\b \\f \\n \\r \\t and \\uXXXX; write a backslash as \\\\"
                            .to_owned(),
                    ),
                ));
            }
            None => {
                return Err(self.error_at(
                    string_start..string_start + 1,
                    "unterminated string".to_owned(),
                    Some("the file ends before the closing `\"`".to_owned()),
                ))
            }
        };
        self.pos += 1;
        out.push(decoded);
        Ok(())
    }

    /// Decodes `XXXX` (and a following `\uXXXX` for a surrogate pair) after `\u`; `start`
    /// is the backslash.
    fn unicode_escape(&mut self, start: usize) -> Parsed<char> {
        let high = self.hex4(start)?;
        let code = if (0xD800..0xDC00).contains(&high) {
            let low_start = self.pos;
            if !self.text[self.pos..].starts_with("\\u") {
                return Err(self.lone_surrogate(start..self.pos, high));
            }
            self.pos += 2;
            let low = self.hex4(low_start)?;
            if !(0xDC00..0xE000).contains(&low) {
                return Err(self.lone_surrogate(start..low_start, high));
            }
            0x10000 + ((high - 0xD800) << 10) + (low - 0xDC00)
        } else if (0xDC00..0xE000).contains(&high) {
            return Err(self.lone_surrogate(start..self.pos, high));
        } else {
            high
        };
        // Surrogates were handled above, so every code here is a char.
        char::from_u32(code).ok_or_else(|| self.lone_surrogate(start..self.pos, code))
    }

    fn lone_surrogate(&self, range: Range<usize>, code: u32) -> SyntaxError {
        self.error_at(
            range,
            format!("invalid unicode escape: `\\u{code:04x}` is half of a surrogate pair"),
            Some(
                "a character above U+FFFF is written as a pair such as `\\ud83d\\ude00`".to_owned(),
            ),
        )
    }

    fn hex4(&mut self, start: usize) -> Parsed<u32> {
        let digits = self.bytes.get(self.pos..self.pos + 4);
        let code = digits
            .filter(|d| d.iter().all(u8::is_ascii_hexdigit))
            .and_then(|d| std::str::from_utf8(d).ok())
            .and_then(|d| u32::from_str_radix(d, 16).ok());
        match code {
            Some(code) => {
                self.pos += 4;
                Ok(code)
            }
            None => {
                let mut end = (self.pos + 4).min(self.text.len());
                while !self.text.is_char_boundary(end) {
                    end -= 1;
                }
                Err(self.error_at(
                    start..end,
                    "invalid unicode escape: `\\u` must be followed by four hex digits".to_owned(),
                    None,
                ))
            }
        }
    }

    fn skip_digits(&mut self) {
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.pos += 1;
        }
    }

    /// Parses a number the way serde_json does: an integer literal becomes `u64` or `i64`
    /// when it fits (and `f64` otherwise), anything with a fraction or exponent `f64`.
    fn number(&mut self) -> Parsed<Number> {
        let start = self.pos;
        let negative = self.peek() == Some(b'-');
        if negative {
            self.pos += 1;
        }
        match self.peek() {
            Some(b'0') => {
                self.pos += 1;
                if matches!(self.peek(), Some(b'0'..=b'9')) {
                    self.skip_digits();
                    return Err(self.error_at(
                        start..self.pos,
                        "invalid number: leading zeros are not allowed".to_owned(),
                        Some("write it without the leading zeros".to_owned()),
                    ));
                }
            }
            Some(b'1'..=b'9') => self.skip_digits(),
            _ => return Err(self.unexpected("invalid number: expected a digit after `-`", None)),
        }
        let mut integer = true;
        if self.peek() == Some(b'.') {
            integer = false;
            self.pos += 1;
            if !matches!(self.peek(), Some(b'0'..=b'9')) {
                return Err(self.unexpected(
                    "invalid number: expected a digit after the decimal point",
                    None,
                ));
            }
            self.skip_digits();
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            integer = false;
            self.pos += 1;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.pos += 1;
            }
            if !matches!(self.peek(), Some(b'0'..=b'9')) {
                return Err(
                    self.unexpected("invalid number: expected a digit in the exponent", None)
                );
            }
            self.skip_digits();
        }
        let literal = &self.text[start..self.pos];
        if self
            .peek()
            .is_some_and(|b| b.is_ascii_alphabetic() || b == b'_')
        {
            let rest = &self.bytes[self.pos..];
            let suffix = rest
                .iter()
                .position(|b| !(b.is_ascii_alphanumeric() || *b == b'_'))
                .unwrap_or(rest.len());
            let end = self.pos + suffix;
            return Err(self.error_at(
                start..end,
                format!("invalid number `{}`", &self.text[start..end]),
                Some(format!("a number has no unit or suffix; write `{literal}`")),
            ));
        }
        if integer {
            if negative {
                match literal.parse::<i64>() {
                    // serde_json reads `-0` as the float -0.0, keeping its sign.
                    Ok(0) => return Ok(float_number(-0.0)),
                    Ok(n) => return Ok(Number::from(n)),
                    Err(_) => {}
                }
            } else if let Ok(n) = literal.parse::<u64>() {
                return Ok(Number::from(n));
            }
        }
        match literal.parse::<f64>() {
            Ok(f) if f.is_finite() => Ok(float_number(f)),
            _ => Err(self.error_at(
                start..self.pos,
                "number out of range".to_owned(),
                Some("numbers are limited to about ±1.8e308".to_owned()),
            )),
        }
    }
}

/// A finite float as a [`Number`].
fn float_number(f: f64) -> Number {
    // Only NaN and the infinities have no Number, and callers pass finite values.
    Number::from_f64(f).unwrap_or_else(|| Number::from(0))
}

#[cfg(test)]
mod tests;
