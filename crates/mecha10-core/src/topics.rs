//! A node's topic table: which semantic names it publishes and subscribes, and where they go.

use std::fmt;

use mecha10_messaging::TopicPath;
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The `topics` field of a node's config.
///
/// ```json
/// "topics": {
///   "publishes": [{ "output": "/my-node/output" }, { "status": "/status" }],
///   "subscribes": [{ "input": "/some/input" }]
/// }
/// ```
///
/// Each entry maps a semantic name (what the code says: `ctx.publish("output", ..)`) to a topic
/// path (what the wiring says). `publishes`/`subscribes` may also be written as one object
/// (`{"output": "/x", "status": "/s"}`). Any other key names a topic directly
/// (`"command_in": "/ai/command"`), usable for either direction; the node's code decides.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TopicsConfig {
    /// Semantic name → topic, for topics the node publishes.
    pub publishes: Vec<(String, TopicPath)>,
    /// Semantic name → topic, for topics the node subscribes to.
    pub subscribes: Vec<(String, TopicPath)>,
    /// Semantic name → topic, for entries outside `publishes`/`subscribes`.
    pub named: Vec<(String, TopicPath)>,
}

impl TopicsConfig {
    /// A table with the given publishes and subscribes; for defaults in node configs.
    pub fn new(publishes: &[(&str, &str)], subscribes: &[(&str, &str)]) -> Self {
        let convert = |list: &[(&str, &str)]| {
            list.iter()
                .filter_map(|(name, path)| Some((name.to_string(), TopicPath::new(path).ok()?)))
                .collect()
        };
        Self {
            publishes: convert(publishes),
            subscribes: convert(subscribes),
            named: Vec::new(),
        }
    }

    /// The topic a published semantic name goes to.
    pub fn publish_path(&self, semantic: &str) -> Option<&TopicPath> {
        find(&self.publishes, semantic).or_else(|| find(&self.named, semantic))
    }

    /// The topic a subscribed semantic name comes from.
    pub fn subscribe_path(&self, semantic: &str) -> Option<&TopicPath> {
        find(&self.subscribes, semantic).or_else(|| find(&self.named, semantic))
    }

    /// Whether the table is empty.
    pub fn is_empty(&self) -> bool {
        self.publishes.is_empty() && self.subscribes.is_empty() && self.named.is_empty()
    }

    /// Every semantic name of one direction, for error messages.
    pub(crate) fn names(list: &[(String, TopicPath)]) -> String {
        if list.is_empty() {
            return "none".to_string();
        }
        list.iter()
            .map(|(n, p)| format!("`{n}` ({p})"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

fn find<'a>(list: &'a [(String, TopicPath)], semantic: &str) -> Option<&'a TopicPath> {
    list.iter().find(|(n, _)| n == semantic).map(|(_, p)| p)
}

impl Serialize for TopicsConfig {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        struct List<'a>(&'a [(String, TopicPath)]);
        impl Serialize for List<'_> {
            fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.collect_seq(self.0.iter().map(|(name, path)| {
                    std::collections::BTreeMap::from([(name.as_str(), path.as_str())])
                }))
            }
        }
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("publishes", &List(&self.publishes))?;
        map.serialize_entry("subscribes", &List(&self.subscribes))?;
        for (name, path) in &self.named {
            map.serialize_entry(name, path.as_str())?;
        }
        map.end()
    }
}

struct Path(TopicPath);

impl<'de> Deserialize<'de> for Path {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        TopicPath::new(&text).map(Path).map_err(de::Error::custom)
    }
}

/// `[{"name": "/path"}, ...]` or `{"name": "/path", ...}`.
struct EntryList(Vec<(String, TopicPath)>);

impl<'de> Deserialize<'de> for EntryList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ListVisitor;
        impl<'de> Visitor<'de> for ListVisitor {
            type Value = EntryList;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(r#"a list of `{"name": "/topic/path"}` objects"#)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<EntryList, A::Error> {
                let mut out = Vec::new();
                while let Some(EntryList(entries)) = seq.next_element::<EntryList>()? {
                    out.extend(entries);
                }
                Ok(EntryList(out))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<EntryList, A::Error> {
                let mut out = Vec::new();
                while let Some((name, Path(path))) = map.next_entry::<String, Path>()? {
                    out.push((name, path));
                }
                Ok(EntryList(out))
            }
        }
        d.deserialize_any(ListVisitor)
    }
}

impl<'de> Deserialize<'de> for TopicsConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct TopicsVisitor;
        impl<'de> Visitor<'de> for TopicsVisitor {
            type Value = TopicsConfig;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object with `publishes` and `subscribes` lists")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<TopicsConfig, A::Error> {
                let mut topics = TopicsConfig::default();
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "publishes" => topics.publishes.extend(map.next_value::<EntryList>()?.0),
                        "subscribes" => topics.subscribes.extend(map.next_value::<EntryList>()?.0),
                        _ => {
                            let Path(path) = map.next_value()?;
                            topics.named.push((key, path));
                        }
                    }
                }
                Ok(topics)
            }
        }
        d.deserialize_map(TopicsVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn reads_the_spec_form() {
        let t: TopicsConfig = serde_json::from_value(json!({
            "publishes": [{ "output": "/my-node/output" }, { "status": "/status" }],
            "subscribes": [{ "input": "/some/input" }]
        }))
        .unwrap();
        assert_eq!(
            t.publish_path("output").unwrap().as_str(),
            "/my-node/output"
        );
        assert_eq!(t.publish_path("status").unwrap().as_str(), "/status");
        assert_eq!(t.subscribe_path("input").unwrap().as_str(), "/some/input");
        assert!(t.publish_path("input").is_none());
    }

    #[test]
    fn reads_object_lists_and_flat_names() {
        let t: TopicsConfig = serde_json::from_value(json!({
            "publishes": { "output": "/x" },
            "command_in": "/ai/command",
            "response_out": "/ai/response"
        }))
        .unwrap();
        assert_eq!(t.publish_path("output").unwrap().as_str(), "/x");
        assert_eq!(
            t.subscribe_path("command_in").unwrap().as_str(),
            "/ai/command"
        );
        assert_eq!(
            t.publish_path("response_out").unwrap().as_str(),
            "/ai/response"
        );
    }

    #[test]
    fn rejects_a_bad_path_with_its_reason() {
        let err = serde_json::from_value::<TopicsConfig>(json!({
            "publishes": [{ "output": "no-slash" }]
        }))
        .unwrap_err()
        .to_string();
        assert!(err.contains("starts with `/`"), "{err}");
    }

    #[test]
    fn serializes_back_to_the_same_table() {
        let t: TopicsConfig = serde_json::from_value(json!({
            "publishes": [{ "output": "/o" }],
            "subscribes": [{ "input": "/i" }],
            "cmd": "/c"
        }))
        .unwrap();
        let back: TopicsConfig = serde_json::from_value(serde_json::to_value(&t).unwrap()).unwrap();
        assert_eq!(back, t);
    }
}
