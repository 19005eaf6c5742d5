//! Topic paths (`/motor/cmd_vel`) and the patterns that subscribe to several of them.

use std::fmt;
use std::sync::Arc;

use crate::error::{Error, Result};

/// The name of a topic: `/` followed by one or more `/`-separated segments of ASCII letters,
/// digits, `_`, `-` and `.`.
///
/// Cheap to clone (one reference count).
#[derive(Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TopicPath(Arc<str>);

impl TopicPath {
    /// Checks `path` and wraps it.
    pub fn new(path: &str) -> Result<Self> {
        validate(path, false)?;
        Ok(Self(Arc::from(path)))
    }

    /// The path as written, e.g. `/motor/cmd_vel`.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The key expression this topic has on zenoh: `mecha10/motor/cmd_vel`.
    pub fn key_expr(&self) -> String {
        format!("{KEY_PREFIX}{}", &self.0)
    }

    /// The topic a zenoh key expression names, if it is one of ours.
    pub fn from_key_expr(key: &str) -> Option<Self> {
        let path = key.strip_prefix(KEY_PREFIX)?;
        Self::new(path).ok()
    }
}

/// Every topic's key expression on zenoh starts with this, so Mecha10 traffic can share a
/// zenoh network with other applications.
pub(crate) const KEY_PREFIX: &str = "mecha10";

impl fmt::Display for TopicPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl fmt::Debug for TopicPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "TopicPath({})", &self.0)
    }
}

impl std::str::FromStr for TopicPath {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::new(s)
    }
}

/// A topic or a set of topics: segments may be `*` (any one segment) or `**` (any number of
/// segments, including none), as in zenoh key expressions. `/**` matches every topic.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct TopicPattern {
    text: Arc<str>,
    wildcard: bool,
}

impl TopicPattern {
    /// Checks `pattern` and wraps it.
    pub fn new(pattern: &str) -> Result<Self> {
        validate(pattern, true)?;
        let wildcard = pattern.split('/').any(|s| s == "*" || s == "**");
        Ok(Self {
            text: Arc::from(pattern),
            wildcard,
        })
    }

    /// The pattern as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Whether the pattern names exactly one topic.
    pub fn exact(&self) -> Option<TopicPath> {
        (!self.wildcard).then(|| TopicPath(self.text.clone()))
    }

    /// The key expression of the pattern on zenoh.
    pub fn key_expr(&self) -> String {
        format!("{KEY_PREFIX}{}", &self.text)
    }

    /// Whether `topic` is one of the topics the pattern names.
    pub fn matches(&self, topic: &TopicPath) -> bool {
        let pattern: Vec<&str> = self.text[1..].split('/').collect();
        let path: Vec<&str> = topic.0[1..].split('/').collect();
        matches_segments(&pattern, &path)
    }
}

impl From<TopicPath> for TopicPattern {
    fn from(path: TopicPath) -> Self {
        Self {
            text: path.0,
            wildcard: false,
        }
    }
}

impl fmt::Display for TopicPattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl fmt::Debug for TopicPattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "TopicPattern({})", &self.text)
    }
}

fn matches_segments(pattern: &[&str], path: &[&str]) -> bool {
    match pattern.split_first() {
        None => path.is_empty(),
        Some((&"**", rest)) => (0..=path.len()).any(|skip| matches_segments(rest, &path[skip..])),
        Some((&segment, rest)) => match path.split_first() {
            Some((first, path_rest)) => {
                (segment == "*" || segment == *first) && matches_segments(rest, path_rest)
            }
            None => false,
        },
    }
}

fn validate(path: &str, allow_wildcards: bool) -> Result<()> {
    let invalid = |why: &str| Error::InvalidTopic {
        topic: path.to_string(),
        reason: why.to_string(),
    };
    let rest = path
        .strip_prefix('/')
        .ok_or_else(|| invalid("a topic path starts with `/`, e.g. `/motor/cmd_vel`"))?;
    if rest.is_empty() {
        return Err(invalid("a topic path needs at least one segment after `/`"));
    }
    for segment in rest.split('/') {
        if segment.is_empty() {
            return Err(invalid("empty segment (`//` or a trailing `/`)"));
        }
        if allow_wildcards && (segment == "*" || segment == "**") {
            continue;
        }
        if let Some(bad) = segment
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')))
        {
            return Err(invalid(&format!(
                "character `{bad}` is not allowed; use letters, digits, `_`, `-` and `.`"
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_ordinary_paths() {
        for p in [
            "/odom",
            "/motor/cmd_vel",
            "/vision/object/detections",
            "/a-b/c_d/e.f",
        ] {
            assert_eq!(TopicPath::new(p).unwrap().as_str(), p);
        }
    }

    #[test]
    fn rejects_bad_paths_with_a_reason() {
        for (p, why) in [
            ("odom", "starts with `/`"),
            ("/", "at least one segment"),
            ("/a//b", "empty segment"),
            ("/a/", "empty segment"),
            ("/a b", "character ` `"),
            ("/a/*", "character `*`"),
        ] {
            let err = TopicPath::new(p).unwrap_err().to_string();
            assert!(err.contains(why), "{p}: {err}");
        }
    }

    #[test]
    fn key_expr_round_trips() {
        let t = TopicPath::new("/motor/cmd_vel").unwrap();
        assert_eq!(t.key_expr(), "mecha10/motor/cmd_vel");
        assert_eq!(TopicPath::from_key_expr(&t.key_expr()), Some(t));
        assert_eq!(TopicPath::from_key_expr("other/x"), None);
    }

    #[test]
    fn patterns_match_like_zenoh() {
        let t = |s| TopicPath::new(s).unwrap();
        let p = |s| TopicPattern::new(s).unwrap();
        assert!(p("/**").matches(&t("/odom")));
        assert!(p("/**").matches(&t("/a/b/c")));
        assert!(p("/camera/*").matches(&t("/camera/rgb")));
        assert!(!p("/camera/*").matches(&t("/camera/rgb/info")));
        assert!(p("/camera/**").matches(&t("/camera/rgb/info")));
        assert!(p("/a/**/z").matches(&t("/a/z")));
        assert!(p("/a/**/z").matches(&t("/a/b/c/z")));
        assert!(!p("/a/**/z").matches(&t("/a/b/c")));
        assert_eq!(p("/odom").exact(), Some(t("/odom")));
        assert_eq!(p("/odom/*").exact(), None);
    }
}
