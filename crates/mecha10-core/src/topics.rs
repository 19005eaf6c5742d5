//! A node's topic table: which semantic names it publishes and subscribes, and where they go.

use std::fmt;

use mecha10_messaging::{Durability, Qos, Reliability, TopicPath};
use serde::de::value::MapAccessDeserializer;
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
///
/// An entry's topic may also be an object that sets the entry's quality of service (see
/// [`QosOverride`]):
///
/// ```json
/// "subscribes": [{ "cmd_vel": { "topic": "/motor/cmd_vel", "reliability": "reliable", "depth": 10 } }]
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TopicsConfig {
    /// Semantic name → topic, for topics the node publishes.
    pub publishes: Vec<(String, TopicPath)>,
    /// Semantic name → topic, for topics the node subscribes to.
    pub subscribes: Vec<(String, TopicPath)>,
    /// Semantic name → topic, for entries outside `publishes`/`subscribes`.
    pub named: Vec<(String, TopicPath)>,
    /// Semantic name → the QoS its entry sets, for entries written as objects; `named`
    /// entries' apply to both directions.
    pub qos: Vec<(QosSide, String, QosOverride)>,
}

/// Which list of a [`TopicsConfig`] an entry's QoS came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosSide {
    /// `publishes`.
    Publishes,
    /// `subscribes`.
    Subscribes,
    /// Outside both: either direction.
    Named,
}

/// What a `topics` entry says about its quality of service; every field unset keeps the
/// default (the node's, or [`default_qos`]'s for the topic).
///
/// | field | values | |
/// |---|---|---|
/// | `reliability` | `best_effort`, `reliable` | see [`Reliability`] |
/// | `durability` | `volatile`, `transient_local` | see [`Durability`] |
/// | `depth` | 1 to 100000 | the queue, or a `transient_local` publisher's history |
/// | `max_block_secs` | 0 to 604800 | how long a reliable publisher waits for room |
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct QosOverride {
    /// `reliability`, if set.
    pub reliability: Option<Reliability>,
    /// `durability`, if set.
    pub durability: Option<Durability>,
    /// `depth`, if set.
    pub depth: Option<usize>,
    /// `max_block_secs`, if set.
    pub max_block: Option<std::time::Duration>,
}

impl QosOverride {
    /// `base` with this entry's fields over it.
    pub fn apply(&self, base: Qos) -> Qos {
        Qos {
            reliability: self.reliability.unwrap_or(base.reliability),
            durability: self.durability.unwrap_or(base.durability),
            depth: self.depth.unwrap_or(base.depth),
            max_block: self.max_block.unwrap_or(base.max_block),
        }
    }

    fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

/// The QoS a topic gets when no entry sets one, after ROS 2's profiles:
///
/// - status topics (`/behavior/status`, any `.../status`): reliable and `transient_local`
///   with a queue of 10, so a late subscriber gets the last ten;
/// - discrete commands (`/behavior/control`, `/teleop/estop`, `/ai/command`) and a replay's
///   `/clock`, whose every moment counts: reliable, with a queue of 10;
/// - everything else, sensor streams and velocity setpoints (`/motor/cmd_vel`,
///   `/teleop/cmd`): best effort with a queue of 64, dropping the oldest.
///
/// Velocity setpoints differ from ROS 2, where `cmd_vel` is reliable: our `reliable` is
/// lossless (DDS's `KEEP_ALL`), so a lagging consumer would hold the planner back and then
/// act on stale setpoints. ROS 2's reliable `KEEP_LAST` overwrites the oldest instead, which
/// is our best effort.
pub fn default_qos(topic: &TopicPath) -> Qos {
    let last = topic.as_str().rsplit('/').next().unwrap_or_default();
    if last == "status" {
        Qos::reliable().transient_local(10)
    } else if matches!(
        topic.as_str(),
        "/behavior/control" | "/teleop/estop" | "/ai/command" | "/clock"
    ) {
        Qos::reliable()
    } else {
        Qos::default()
    }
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
            qos: Vec::new(),
        }
    }

    /// The QoS publications of `semantic` on `topic` get: [`default_qos`] of the topic, with
    /// what its entry sets over it.
    pub fn publish_qos(&self, semantic: &str, topic: &TopicPath) -> Qos {
        self.entry_qos(QosSide::Publishes, semantic)
            .apply(default_qos(topic))
    }

    /// The QoS a subscription of `semantic` on `topic` gets, as [`publish_qos`](Self::publish_qos).
    pub fn subscribe_qos(&self, semantic: &str, topic: &TopicPath) -> Qos {
        self.entry_qos(QosSide::Subscribes, semantic)
            .apply(default_qos(topic))
    }

    /// The QoS publications on `topic` get, whichever name the code used: the first
    /// `publishes` or flat entry naming the topic decides, else [`default_qos`].
    pub fn publish_qos_on(&self, topic: &TopicPath) -> Qos {
        self.entry_qos_on(QosSide::Publishes, topic)
            .apply(default_qos(topic))
    }

    /// What the entry that names `topic` on `side` (`publishes` or `subscribes`, then the flat
    /// entries) sets about its QoS; nothing when no entry names it.
    pub fn entry_qos_on(&self, side: QosSide, topic: &TopicPath) -> QosOverride {
        let list = match side {
            QosSide::Publishes => &self.publishes,
            QosSide::Subscribes => &self.subscribes,
            QosSide::Named => &self.named,
        };
        named_for(list.iter().chain(&self.named), topic)
            .map(|semantic| self.entry_qos(side, semantic))
            .unwrap_or_default()
    }

    /// What the entry of `semantic` on `side` (then a flat entry of that name) sets about
    /// its QoS.
    pub fn entry_qos(&self, side: QosSide, semantic: &str) -> QosOverride {
        let find = |wanted: QosSide| {
            self.qos
                .iter()
                .find(|(s, n, _)| *s == wanted && n == semantic)
                .map(|(_, _, q)| *q)
        };
        find(side)
            .or_else(|| find(QosSide::Named))
            .unwrap_or_default()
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

fn named_for<'a>(
    mut entries: impl Iterator<Item = &'a (String, TopicPath)>,
    topic: &TopicPath,
) -> Option<&'a str> {
    entries.find(|(_, p)| p == topic).map(|(n, _)| n.as_str())
}

fn find<'a>(list: &'a [(String, TopicPath)], semantic: &str) -> Option<&'a TopicPath> {
    list.iter().find(|(n, _)| n == semantic).map(|(_, p)| p)
}

impl Serialize for TopicsConfig {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        struct List<'a>(&'a TopicsConfig, QosSide, &'a [(String, TopicPath)]);
        impl Serialize for List<'_> {
            fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                let List(table, side, list) = *self;
                serializer.collect_seq(list.iter().map(|(name, path)| {
                    std::collections::BTreeMap::from([(
                        name.as_str(),
                        EntryOut(path, table.qos_exactly(side, name)),
                    )])
                }))
            }
        }
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry(
            "publishes",
            &List(self, QosSide::Publishes, &self.publishes),
        )?;
        map.serialize_entry(
            "subscribes",
            &List(self, QosSide::Subscribes, &self.subscribes),
        )?;
        for (name, path) in &self.named {
            map.serialize_entry(
                name,
                &EntryOut(path, self.qos_exactly(QosSide::Named, name)),
            )?;
        }
        map.end()
    }
}

impl TopicsConfig {
    fn qos_exactly(&self, side: QosSide, semantic: &str) -> QosOverride {
        self.qos
            .iter()
            .find(|(s, n, _)| *s == side && n == semantic)
            .map(|(_, _, q)| *q)
            .unwrap_or_default()
    }
}

/// An entry's topic as written back: the path alone, or the object form when it sets QoS.
struct EntryOut<'a>(&'a TopicPath, QosOverride);

impl Serialize for EntryOut<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let EntryOut(path, qos) = self;
        if qos.is_empty() {
            return serializer.serialize_str(path.as_str());
        }
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("topic", path.as_str())?;
        if let Some(r) = qos.reliability {
            map.serialize_entry("reliability", &r)?;
        }
        if let Some(d) = qos.durability {
            map.serialize_entry("durability", &d)?;
        }
        if let Some(depth) = qos.depth {
            map.serialize_entry("depth", &depth)?;
        }
        if let Some(block) = qos.max_block {
            map.serialize_entry("max_block_secs", &block.as_secs_f64())?;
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

/// An entry's topic: `"/path"`, or `{"topic": "/path", "reliability": ..., ...}`.
struct Entry(TopicPath, QosOverride);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EntryObject {
    topic: Path,
    #[serde(default)]
    reliability: Option<Reliability>,
    #[serde(default)]
    durability: Option<Durability>,
    #[serde(default)]
    depth: Option<crate::bounded::QueueDepth>,
    #[serde(default)]
    max_block_secs: Option<crate::bounded::Seconds>,
}

impl<'de> Deserialize<'de> for Entry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct EntryVisitor;
        impl<'de> Visitor<'de> for EntryVisitor {
            type Value = Entry;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(r#"a topic path, or an object `{"topic": "/path", "reliability": "reliable", ...}`"#)
            }
            fn visit_str<E: de::Error>(self, text: &str) -> Result<Entry, E> {
                TopicPath::new(text)
                    .map(|p| Entry(p, QosOverride::default()))
                    .map_err(E::custom)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Entry, A::Error> {
                let o = EntryObject::deserialize(MapAccessDeserializer::new(map))?;
                Ok(Entry(
                    o.topic.0,
                    QosOverride {
                        reliability: o.reliability,
                        durability: o.durability,
                        depth: o.depth.map(|d| d.get()),
                        max_block: o.max_block_secs.map(|s| s.duration()),
                    },
                ))
            }
        }
        d.deserialize_any(EntryVisitor)
    }
}

/// `[{"name": "/path"}, ...]` or `{"name": "/path", ...}`; a path may be an entry object.
struct EntryList(Vec<(String, Entry)>);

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
                while let Some((name, entry)) = map.next_entry::<String, Entry>()? {
                    out.push((name, entry));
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
                let mut add = |side: QosSide, name: String, Entry(path, qos): Entry| {
                    if !qos.is_empty() {
                        topics.qos.push((side, name.clone(), qos));
                    }
                    match side {
                        QosSide::Publishes => topics.publishes.push((name, path)),
                        QosSide::Subscribes => topics.subscribes.push((name, path)),
                        QosSide::Named => topics.named.push((name, path)),
                    }
                };
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "publishes" => {
                            for (name, entry) in map.next_value::<EntryList>()?.0 {
                                add(QosSide::Publishes, name, entry);
                            }
                        }
                        "subscribes" => {
                            for (name, entry) in map.next_value::<EntryList>()?.0 {
                                add(QosSide::Subscribes, name, entry);
                            }
                        }
                        _ => {
                            let entry: Entry = map.next_value()?;
                            add(QosSide::Named, key, entry);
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

    fn topic(s: &str) -> TopicPath {
        TopicPath::new(s).unwrap()
    }

    #[test]
    fn an_entry_object_sets_qos_over_the_topics_default() {
        let t: TopicsConfig = serde_json::from_value(json!({
            "publishes": [{ "scan": { "topic": "/scan", "reliability": "reliable", "depth": 3 } }],
            "subscribes": [
                { "cmd_vel": { "topic": "/motor/cmd_vel", "reliability": "best_effort" } },
                { "odom": "/odom" }
            ],
            "map": { "topic": "/map", "durability": "transient_local", "max_block_secs": 0.5 }
        }))
        .unwrap();
        assert_eq!(t.publish_path("scan"), Some(&topic("/scan")));
        let scan = t.publish_qos("scan", &topic("/scan"));
        assert_eq!((scan.reliability, scan.depth), (Reliability::Reliable, 3));
        let cmd = t.subscribe_qos("cmd_vel", &topic("/motor/cmd_vel"));
        assert_eq!((cmd.reliability, cmd.depth), (Reliability::BestEffort, 64));
        assert_eq!(t.subscribe_qos("odom", &topic("/odom")), Qos::default());
        assert_eq!(
            t.publish_qos_on(&topic("/scan")),
            scan,
            "found by its topic"
        );
        let map = t.subscribe_qos("map", &topic("/map"));
        assert_eq!(map.durability, Durability::TransientLocal);
        assert_eq!(map.max_block, std::time::Duration::from_millis(500));
        assert_eq!(
            t.publish_qos("map", &topic("/map")),
            map,
            "named: both directions"
        );
    }

    #[test]
    fn defaults_status_and_discrete_commands_reliable_streams_best_effort() {
        for (path, reliability, durability) in [
            (
                "/motor/cmd_vel",
                Reliability::BestEffort,
                Durability::Volatile,
            ),
            ("/teleop/cmd", Reliability::BestEffort, Durability::Volatile),
            (
                "/behavior/control",
                Reliability::Reliable,
                Durability::Volatile,
            ),
            ("/teleop/estop", Reliability::Reliable, Durability::Volatile),
            ("/ai/command", Reliability::Reliable, Durability::Volatile),
            (
                "/behavior/status",
                Reliability::Reliable,
                Durability::TransientLocal,
            ),
            (
                "/motor/status",
                Reliability::Reliable,
                Durability::TransientLocal,
            ),
            ("/camera/rgb", Reliability::BestEffort, Durability::Volatile),
            ("/odom", Reliability::BestEffort, Durability::Volatile),
            (
                "/vision/classification",
                Reliability::BestEffort,
                Durability::Volatile,
            ),
        ] {
            let q = default_qos(&topic(path));
            assert_eq!(
                (q.reliability, q.durability),
                (reliability, durability),
                "{path}"
            );
        }
    }

    #[test]
    fn a_bad_qos_field_is_a_located_error_naming_it() {
        let cases = [
            (
                r#"{"publishes": [{"o": {"topic": "/o", "reliability": "always"}}]}"#,
                "= hint: expected one of `best_effort` or `reliable`",
            ),
            (
                r#"{"publishes": [{"o": {"topic": "/o", "depth": 2.5}}]}"#,
                "expected a whole number of messages from 1 to 100000, found the number 2.5",
            ),
            (
                r#"{"publishes": [{"o": {"topic": "/o", "depth": 0}}]}"#,
                "expected a whole number of messages from 1 to 100000, found the number 0",
            ),
            (
                r#"{"publishes": [{"o": {"topic": "/o", "durabilty": "volatile"}}]}"#,
                "unknown field `durabilty`",
            ),
            (
                r#"{"publishes": [{"o": {"reliability": "reliable"}}]}"#,
                "missing field `topic`",
            ),
        ];
        for (text, expected) in cases {
            let doc = mecha10_jsonc::Document::parse("node.json", text).unwrap();
            let err = doc
                .deserialize_at::<TopicsConfig>(&mecha10_jsonc::JsonPath::root())
                .unwrap_err();
            let err = format!("{err:#}");
            assert!(err.starts_with("node.json:1:"), "{err}");
            assert!(err.contains(expected), "{err}");
        }
    }

    #[test]
    fn serializes_back_to_the_same_table() {
        let t: TopicsConfig = serde_json::from_value(json!({
            "publishes": [{ "output": "/o" }, { "status": { "topic": "/s", "depth": 2, "max_block_secs": 1 } }],
            "subscribes": [{ "input": { "topic": "/i", "reliability": "reliable" } }],
            "cmd": "/c",
            "map": { "topic": "/map", "durability": "transient_local" }
        }))
        .unwrap();
        let back: TopicsConfig = serde_json::from_value(serde_json::to_value(&t).unwrap()).unwrap();
        assert_eq!(back, t);
    }
}

impl TopicsConfig {
    /// This table with `defaults`' entries for the names it leaves out: what a node runs on
    /// when its config's `topics` names only the entries it changes.
    ///
    /// A `publishes` default is added when [`publish_path`](Self::publish_path) finds no entry
    /// of its name (in `publishes` or the flat entries), a `subscribes` default when
    /// [`subscribe_path`](Self::subscribe_path) finds none; an added entry keeps the QoS its
    /// default sets. The table's own entries, and their order, are kept.
    ///
    /// ```
    /// use mecha10_core::TopicsConfig;
    ///
    /// let defaults = TopicsConfig::new(
    ///     &[("output", "/vision/classification"), ("status", "/vision/classifier/status")],
    ///     &[("input", "/camera/rgb")],
    /// );
    /// let file = TopicsConfig::new(&[("output", "/front/labels")], &[]);
    /// let table = file.with_defaults(&defaults);
    /// assert_eq!(table.publish_path("output").unwrap().as_str(), "/front/labels");
    /// assert_eq!(table.publish_path("status").unwrap().as_str(), "/vision/classifier/status");
    /// assert_eq!(table.subscribe_path("input").unwrap().as_str(), "/camera/rgb");
    /// ```
    #[must_use]
    pub fn with_defaults(mut self, defaults: &TopicsConfig) -> TopicsConfig {
        let mut added = Vec::new();
        for (name, path) in &defaults.publishes {
            if self.publish_path(name).is_none() {
                added.push((QosSide::Publishes, name.clone(), path.clone()));
            }
        }
        for (name, path) in &defaults.subscribes {
            if self.subscribe_path(name).is_none() {
                added.push((QosSide::Subscribes, name.clone(), path.clone()));
            }
        }
        for (side, name, path) in added {
            let qos = defaults.qos_exactly(side, &name);
            if !qos.is_empty() {
                self.qos.push((side, name.clone(), qos));
            }
            match side {
                QosSide::Publishes => self.publishes.push((name, path)),
                _ => self.subscribes.push((name, path)),
            }
        }
        self
    }
}

#[cfg(test)]
mod with_defaults_tests {
    use super::*;
    use serde_json::json;

    fn table(value: serde_json::Value) -> TopicsConfig {
        serde_json::from_value(value).unwrap()
    }

    #[test]
    fn the_files_entries_win_and_the_defaults_fill_in_with_their_qos() {
        let defaults = table(json!({
            "publishes": [{ "output": "/o" }, { "status": { "topic": "/s", "depth": 3 } }],
            "subscribes": [{ "input": "/i" }, { "control": "/c" }]
        }));
        let merged = table(json!({
            "publishes": [{ "output": { "topic": "/mine", "reliability": "reliable" } }],
            "subscribes": [{ "input": "/mine/in" }]
        }))
        .with_defaults(&defaults);
        assert_eq!(
            merged,
            table(json!({
                "publishes": [
                    { "output": { "topic": "/mine", "reliability": "reliable" } },
                    { "status": { "topic": "/s", "depth": 3 } }
                ],
                "subscribes": [{ "input": "/mine/in" }, { "control": "/c" }]
            }))
        );
    }

    #[test]
    fn a_flat_entry_stands_for_its_name_in_both_directions() {
        let defaults = table(json!({
            "publishes": [{ "response_out": "/ai/response" }, { "cmd_vel": "/motor/cmd_vel" }],
            "subscribes": [{ "command_in": "/ai/command" }]
        }));
        let merged =
            table(json!({ "command_in": "/robot2/command", "response_out": "/robot2/response" }))
                .with_defaults(&defaults);
        assert!(merged.subscribes.is_empty(), "{merged:?}");
        assert_eq!(merged.publishes.len(), 1);
        assert_eq!(
            merged.publish_path("cmd_vel").unwrap().as_str(),
            "/motor/cmd_vel"
        );
        assert_eq!(
            merged.subscribe_path("command_in").unwrap().as_str(),
            "/robot2/command"
        );
    }

    #[test]
    fn an_empty_table_becomes_the_defaults() {
        let defaults = TopicsConfig::new(&[("output", "/chatter")], &[("input", "/in")]);
        assert_eq!(TopicsConfig::default().with_defaults(&defaults), defaults);
    }
}
