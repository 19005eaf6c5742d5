//! Topic paths (`/motor/cmd_vel`) and the patterns that subscribe to several of them.

use std::fmt;
use std::sync::Arc;

use crate::error::{Error, Result};

/// The name of a topic: `/` followed by one or more `/`-separated segments of ASCII letters,
/// digits, `_`, `-` and `.`.
///
/// A path is at most [`TopicPath::MAX_LEN`] bytes long (the leading `/` included), has at most
/// [`TopicPath::MAX_SEGMENTS`] segments, and each segment is at most
/// [`TopicPath::MAX_SEGMENT_LEN`] bytes. The limits are far below what zenoh carries (a
/// declaration must fit one 64 KiB batch, and announcements carry the path hex-encoded), so
/// any accepted path works on every transport, and matching a pattern stays cheap.
///
/// Cheap to clone (one reference count).
#[derive(Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TopicPath(Arc<str>);

impl TopicPath {
    /// The longest topic path, in bytes, its leading `/` included.
    pub const MAX_LEN: usize = 255;
    /// The most segments a topic path (or a pattern) has.
    pub const MAX_SEGMENTS: usize = 32;
    /// The longest segment, in bytes.
    pub const MAX_SEGMENT_LEN: usize = 64;

    /// Checks `path` and wraps it.
    pub fn new(path: &str) -> Result<Self> {
        validate(path, false)?;
        Ok(Self(Arc::from(path)))
    }

    /// The path as written, e.g. `/motor/cmd_vel`.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The key expression this topic has on zenoh for programs that are not Mecha10 (a Python
    /// script, the zenoh tools, a bridge): `mecha10/motor/cmd_vel`.
    pub fn key_expr(&self) -> String {
        format!("{KEY_PREFIX}{}", &self.0)
    }

    /// The topic a public zenoh key expression names, if it is one of ours.
    pub fn from_key_expr(key: &str) -> Option<Self> {
        let path = key.strip_prefix(KEY_PREFIX)?;
        Self::new(path).ok()
    }

    /// The key expression Mecha10 processes exchange this topic's messages on:
    /// `m10/@data/motor/cmd_vel`.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn bus_key_expr(&self) -> String {
        format!("{BUS_KEY_PREFIX}{}", &self.0)
    }

    /// The topic a bus key expression names, if it is one.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn from_bus_key_expr(key: &str) -> Option<Self> {
        let path = key.strip_prefix(BUS_KEY_PREFIX)?;
        Self::new(path).ok()
    }
}

/// Every topic's public key expression on zenoh starts with this, so Mecha10 traffic can share
/// a zenoh network with other applications.
pub(crate) const KEY_PREFIX: &str = "mecha10";

/// Mecha10 processes talk among themselves under this prefix, not under [`KEY_PREFIX`]: then a
/// zenoh subscriber on a public key is never a Mecha10 one, and zenoh's matching status on it
/// says whether a program that is not Mecha10 listens. `@data` is a verbatim chunk, which
/// `**` does not match, so a plain subscriber on `**` does not get these copies as well.
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
pub(crate) const BUS_KEY_PREFIX: &str = "m10/@data";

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
///
/// Patterns have the limits of [`TopicPath`], and are written in zenoh's canonical form:
/// `**/**` is just `**`, and `**/*` is written `*/**`.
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

    /// The public key expression of the pattern on zenoh (see [`TopicPath::key_expr`]).
    pub fn key_expr(&self) -> String {
        format!("{KEY_PREFIX}{}", &self.text)
    }

    /// The key expression of the pattern among Mecha10 processes.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn bus_key_expr(&self) -> String {
        format!("{BUS_KEY_PREFIX}{}", &self.text)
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

/// Whether `path` is in the set `pattern` names. Dynamic programming over (pattern, path)
/// prefixes, so that a pattern with many `**` costs at most segments², not an exponential.
fn matches_segments(pattern: &[&str], path: &[&str]) -> bool {
    // `row[j]`: whether the pattern's first `i` segments match the path's first `j`.
    let mut row = vec![false; path.len() + 1];
    row[0] = true;
    for segment in pattern {
        let mut next = vec![false; path.len() + 1];
        if *segment == "**" {
            let mut reached = false;
            for j in 0..=path.len() {
                reached |= row[j];
                next[j] = reached;
            }
        } else {
            for j in 1..=path.len() {
                next[j] = row[j - 1] && (*segment == "*" || *segment == path[j - 1]);
            }
        }
        row = next;
    }
    row[path.len()]
}

/// How much of an over-long path an error message repeats.
const SHOWN_IN_ERRORS: usize = 64;

fn validate(path: &str, allow_wildcards: bool) -> Result<()> {
    let invalid = |why: &str| Error::InvalidTopic {
        topic: shortened(path),
        reason: why.to_string(),
    };
    if path.len() > TopicPath::MAX_LEN {
        return Err(invalid(&format!(
            "a topic path is at most {} bytes long; this one is {} bytes",
            TopicPath::MAX_LEN,
            path.len()
        )));
    }
    let rest = path
        .strip_prefix('/')
        .ok_or_else(|| invalid("a topic path starts with `/`, e.g. `/motor/cmd_vel`"))?;
    if rest.is_empty() {
        return Err(invalid("a topic path needs at least one segment after `/`"));
    }
    let segments = rest.split('/').count();
    if segments > TopicPath::MAX_SEGMENTS {
        return Err(invalid(&format!(
            "a topic path has at most {} segments; this one has {segments}",
            TopicPath::MAX_SEGMENTS
        )));
    }
    let mut previous = "";
    for segment in rest.split('/') {
        if segment.is_empty() {
            return Err(invalid("empty segment (`//` or a trailing `/`)"));
        }
        if segment.len() > TopicPath::MAX_SEGMENT_LEN {
            return Err(invalid(&format!(
                "a segment is at most {} bytes long; `{}` is {} bytes",
                TopicPath::MAX_SEGMENT_LEN,
                shortened(segment),
                segment.len()
            )));
        }
        if allow_wildcards && (segment == "*" || segment == "**") {
            // zenoh accepts only the canonical form of a pattern.
            match (previous, segment) {
                ("**", "**") => return Err(invalid("`**/**` is the same as `**`; write `**`")),
                ("**", "*") => return Err(invalid("`**/*` is written `*/**`")),
                _ => {}
            }
            previous = segment;
            continue;
        }
        previous = segment;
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

/// `text`, cut to its first [`SHOWN_IN_ERRORS`] characters when longer: an error about a
/// 100 000-character path should not repeat it.
fn shortened(text: &str) -> String {
    match text.char_indices().nth(SHOWN_IN_ERRORS) {
        Some((end, _)) => format!("{}…", &text[..end]),
        None => text.to_string(),
    }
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
        assert_eq!(TopicPath::from_key_expr(&t.key_expr()), Some(t.clone()));
        assert_eq!(TopicPath::from_key_expr("other/x"), None);
        assert_eq!(t.bus_key_expr(), "m10/@data/motor/cmd_vel");
        assert_eq!(TopicPath::from_bus_key_expr(&t.bus_key_expr()), Some(t));
        assert_eq!(TopicPath::from_bus_key_expr("mecha10/motor/cmd_vel"), None);
        let p = TopicPattern::new("/camera/**").unwrap();
        assert_eq!(p.key_expr(), "mecha10/camera/**");
        assert_eq!(p.bus_key_expr(), "m10/@data/camera/**");
    }

    #[cfg(feature = "zenoh")]
    #[test]
    fn public_subscribers_never_match_the_bus_keys() {
        use zenoh::key_expr::KeyExpr;
        let bus = KeyExpr::try_from(TopicPath::new("/a/b").unwrap().bus_key_expr()).unwrap();
        for public in ["**", "mecha10/**", "*/**", "m10/**"] {
            let public = KeyExpr::try_from(public).unwrap();
            assert!(!public.intersects(&bus), "{public} matches {bus}");
        }
        let all = KeyExpr::try_from(TopicPattern::new("/**").unwrap().bus_key_expr()).unwrap();
        assert!(all.intersects(&bus));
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

    /// A path of `segments` segments of `len` bytes each.
    fn path_of(segments: usize, len: usize) -> String {
        (0..segments)
            .map(|_| format!("/{}", "a".repeat(len)))
            .collect()
    }

    #[test]
    fn limits_are_inclusive() {
        let over = path_of(4, TopicPath::MAX_SEGMENT_LEN - 1);
        assert_eq!(over.len(), TopicPath::MAX_LEN + 1);
        assert!(TopicPath::new(&over).is_err());
        assert!(TopicPath::new(&over[..TopicPath::MAX_LEN]).is_ok());
        assert!(TopicPath::new(&path_of(TopicPath::MAX_SEGMENTS, 1)).is_ok());
        assert!(TopicPath::new(&path_of(1, TopicPath::MAX_SEGMENT_LEN)).is_ok());
    }

    #[test]
    fn over_the_limits_is_an_error_naming_the_limit_and_the_size() {
        for (path, words) in [
            (
                path_of(8, 63),
                &["at most 255 bytes", "this one is 512 bytes"][..],
            ),
            (
                path_of(33, 1),
                &["at most 32 segments", "this one has 33"][..],
            ),
            (path_of(1, 65), &["at most 64 bytes", "is 65 bytes"][..]),
        ] {
            for err in [
                TopicPath::new(&path).unwrap_err().to_string(),
                TopicPattern::new(&path).unwrap_err().to_string(),
            ] {
                for word in words {
                    assert!(err.contains(word), "{err}");
                }
            }
        }
    }

    #[test]
    fn a_100_000_character_topic_is_rejected_before_zenoh_sees_it() {
        let path = format!("/{}", "x".repeat(100_000));
        let err = TopicPath::new(&path).unwrap_err().to_string();
        assert!(err.contains("this one is 100001 bytes"), "{err}");
        assert!(err.len() < 300, "the error does not repeat the path: {err}");
        let many = "/x".repeat(50_000);
        let err = TopicPattern::new(&many).unwrap_err().to_string();
        assert!(err.contains("at most 255 bytes"), "{err}");
    }

    #[test]
    fn patterns_are_written_in_zenohs_canonical_form() {
        let err = TopicPattern::new("/a/**/**").unwrap_err().to_string();
        assert!(err.contains("write `**`"), "{err}");
        let err = TopicPattern::new("/**/*").unwrap_err().to_string();
        assert!(err.contains("written `*/**`"), "{err}");
        for ok in ["/*/**", "/**/a/**", "/*/*", "/a/**"] {
            assert!(TopicPattern::new(ok).is_ok(), "{ok}");
        }
    }

    #[test]
    fn a_pattern_full_of_double_stars_matches_in_polynomial_time() {
        let pattern: String = "/**/a".repeat(15) + "/b";
        let pattern = TopicPattern::new(&pattern).unwrap();
        let path = TopicPath::new(&"/a".repeat(32)).unwrap();
        // Exponential matching would take hours here.
        assert!(!pattern.matches(&path));
    }

    mod properties {
        use super::super::*;
        use proptest::prelude::*;

        /// Strings that are often topic paths or patterns, near and over the limits.
        fn topicish() -> impl Strategy<Value = String> {
            let segment = prop_oneof![
                4 => "[a-c]{1,3}",
                1 => "[a-zA-Z0-9_.-]{60,70}",
                1 => Just("*".to_string()),
                1 => Just("**".to_string()),
                1 => r"[$#?@ /é\\]{0,3}",
            ];
            prop::collection::vec(segment, 0..40).prop_map(|s| format!("/{}", s.join("/")))
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(2000))]

            #[test]
            fn no_string_makes_topic_path_new_panic(s in any::<String>()) {
                let _ = TopicPath::new(&s);
                let _ = TopicPattern::new(&s);
            }

            #[test]
            fn what_is_accepted_is_within_the_limits(s in topicish()) {
                if TopicPath::new(&s).is_ok() || TopicPattern::new(&s).is_ok() {
                    prop_assert!(s.len() <= TopicPath::MAX_LEN);
                    let segments: Vec<&str> = s[1..].split('/').collect();
                    prop_assert!(segments.len() <= TopicPath::MAX_SEGMENTS);
                    prop_assert!(segments.iter().all(|g| g.len() <= TopicPath::MAX_SEGMENT_LEN));
                }
            }

            #[cfg(feature = "zenoh")]
            #[test]
            fn zenoh_accepts_every_accepted_path_and_pattern_and_matches_alike(
                p in topicish(),
                t in topicish(),
            ) {
                use zenoh::key_expr::KeyExpr;
                if let Ok(topic) = TopicPath::new(&t) {
                    let key = KeyExpr::try_from(topic.key_expr());
                    prop_assert!(key.is_ok(), "{t}: {key:?}");
                }
                if let Ok(pattern) = TopicPattern::new(&p) {
                    let key = KeyExpr::try_from(pattern.key_expr());
                    prop_assert!(key.is_ok(), "{p}: {key:?}");
                    if let (Ok(key), Ok(topic)) = (key, TopicPath::new(&t)) {
                        let topic_key = KeyExpr::try_from(topic.key_expr())
                            .map_err(|e| TestCaseError::fail(e.to_string()))?;
                        prop_assert_eq!(pattern.matches(&topic), key.includes(&topic_key));
                    }
                }
            }
        }

        #[cfg(feature = "zenoh")]
        #[test]
        fn matching_agrees_with_zenoh_on_related_pairs() {
            // Random pairs rarely match; these are built to.
            let mut runner = proptest::test_runner::TestRunner::default();
            let pairs = prop::collection::vec(
                prop_oneof![Just("a"), Just("b"), Just("*"), Just("**")],
                1..8,
            )
            .prop_flat_map(|pattern| {
                let path = prop::collection::vec(prop_oneof![Just("a"), Just("b")], 1..10);
                (Just(pattern), path)
            });
            runner
                .run(&pairs, |(pattern, path)| {
                    use zenoh::key_expr::KeyExpr;
                    let Ok(pattern) = TopicPattern::new(&format!("/{}", pattern.join("/"))) else {
                        return Ok(());
                    };
                    let topic = TopicPath::new(&format!("/{}", path.join("/")))
                        .map_err(|e| TestCaseError::fail(e.to_string()))?;
                    let (Ok(p), Ok(t)) = (
                        KeyExpr::try_from(pattern.key_expr()),
                        KeyExpr::try_from(topic.key_expr()),
                    ) else {
                        return Err(TestCaseError::fail("zenoh rejected an accepted key"));
                    };
                    prop_assert_eq!(
                        pattern.matches(&topic),
                        p.includes(&t),
                        "{} {}",
                        pattern,
                        topic
                    );
                    Ok(())
                })
                .unwrap();
        }
    }
}
