//! [`JsonPath`]: where a value sits inside a document.

use std::fmt;

/// One step of a [`JsonPath`]: an object member's key or an array element's index.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Segment {
    /// The member of an object with this key.
    Key(String),
    /// The element of an array at this (0-based) index.
    Index(usize),
}

/// A path from the root of a document to one value, such as `dev.topics.publishes[0]`.
///
/// Keys that are identifiers display after a dot; any other key displays quoted in
/// brackets, as in `["@mecha10/speaker"].config`, so that the path can be read back
/// unambiguously. The empty path displays as `(root)`.
///
/// ```
/// use mecha10_jsonc::JsonPath;
///
/// let path = JsonPath::root().key("dev").key("topics").key("publishes").index(0);
/// assert_eq!(path.to_string(), "dev.topics.publishes[0]");
/// assert_eq!(JsonPath::root().key("@mecha10/speaker").to_string(), r#"["@mecha10/speaker"]"#);
/// assert_eq!(JsonPath::root().to_string(), "(root)");
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JsonPath {
    segments: Vec<Segment>,
}

impl JsonPath {
    /// The path of the document's top-level value.
    pub fn root() -> Self {
        Self::default()
    }

    /// This path extended by the object member `key`.
    #[must_use]
    pub fn key(mut self, key: impl Into<String>) -> Self {
        self.segments.push(Segment::Key(key.into()));
        self
    }

    /// This path extended by the array element at `index`.
    #[must_use]
    pub fn index(mut self, index: usize) -> Self {
        self.segments.push(Segment::Index(index));
        self
    }

    /// Appends one segment in place.
    pub fn push(&mut self, segment: Segment) {
        self.segments.push(segment);
    }

    /// This path followed by all segments of `other`.
    #[must_use]
    pub fn join(&self, other: &JsonPath) -> Self {
        let mut joined = self.clone();
        joined.segments.extend(other.segments.iter().cloned());
        joined
    }

    /// The steps of the path, from the root down.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Whether this is the path of the top-level value.
    pub fn is_root(&self) -> bool {
        self.segments.is_empty()
    }

    /// The path one step up, or `None` for the root.
    pub fn parent(&self) -> Option<JsonPath> {
        let (_, rest) = self.segments.split_last()?;
        Some(JsonPath {
            segments: rest.to_vec(),
        })
    }

    /// The last step, or `None` for the root.
    pub fn last(&self) -> Option<&Segment> {
        self.segments.last()
    }

    /// The value this path leads to under `root`, if there is one.
    pub(crate) fn lookup<'v>(&self, root: &'v serde_json::Value) -> Option<&'v serde_json::Value> {
        self.segments
            .iter()
            .try_fold(root, |value, segment| match segment {
                Segment::Key(key) => value.as_object()?.get(key),
                Segment::Index(index) => value.as_array()?.get(*index),
            })
    }
}

impl FromIterator<Segment> for JsonPath {
    fn from_iter<I: IntoIterator<Item = Segment>>(iter: I) -> Self {
        JsonPath {
            segments: iter.into_iter().collect(),
        }
    }
}

impl From<Vec<Segment>> for JsonPath {
    fn from(segments: Vec<Segment>) -> Self {
        JsonPath { segments }
    }
}

fn is_identifier(key: &str) -> bool {
    let mut chars = key.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl fmt::Display for JsonPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.segments.is_empty() {
            return f.write_str("(root)");
        }
        for (i, segment) in self.segments.iter().enumerate() {
            match segment {
                Segment::Key(key) if is_identifier(key) => {
                    if i > 0 {
                        f.write_str(".")?;
                    }
                    f.write_str(key)?;
                }
                Segment::Key(key) => {
                    // JSON string syntax keeps quotes, backslashes and control characters
                    // in the key unambiguous.
                    let quoted = serde_json::Value::String(key.clone()).to_string();
                    write!(f, "[{quoted}]")?;
                }
                Segment::Index(index) => write!(f, "[{index}]")?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn displays_identifiers_with_dots_and_indices_in_brackets() {
        let path = JsonPath::root()
            .key("root")
            .key("children")
            .index(1)
            .key("config")
            .key("threshold");
        assert_eq!(path.to_string(), "root.children[1].config.threshold");
    }

    #[test]
    fn quotes_keys_that_are_not_identifiers() {
        let path = JsonPath::root()
            .key("nodes")
            .key("@mecha10/speaker")
            .key("max-speed")
            .key("say \"hi\"")
            .key("");
        assert_eq!(
            path.to_string(),
            r#"nodes["@mecha10/speaker"]["max-speed"]["say \"hi\""][""]"#
        );
    }

    #[test]
    fn starts_with_an_index_or_a_quoted_key_without_a_dot() {
        assert_eq!(JsonPath::root().index(3).key("a").to_string(), "[3].a");
        assert_eq!(JsonPath::root().key("1x").to_string(), r#"["1x"]"#);
        assert_eq!(JsonPath::root().key("_x1").to_string(), "_x1");
    }

    #[test]
    fn parent_join_and_last() {
        let path = JsonPath::root().key("a").index(2);
        assert_eq!(path.parent(), Some(JsonPath::root().key("a")));
        assert_eq!(path.last(), Some(&Segment::Index(2)));
        assert_eq!(JsonPath::root().parent(), None);
        let joined = JsonPath::root().key("x").join(&path);
        assert_eq!(joined.to_string(), "x.a[2]");
        assert!(JsonPath::root().is_root());
    }
}
