use std::collections::{BTreeMap, HashMap};

use serde::Deserialize;
use serde_json::json;

use crate::{Document, Error, ErrorKind, JsonPath};

#[derive(Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Dev {
    interval_secs: f64,
    #[serde(default)]
    topics: Topics,
    #[serde(default)]
    voice: Option<String>,
}

#[derive(Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Topics {
    publishes: Vec<Topic>,
    #[serde(default)]
    subscribes: Vec<Topic>,
}

#[derive(Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Topic {
    output: String,
    #[serde(default = "default_rate")]
    rate_hz: u32,
}

fn default_rate() -> u32 {
    10
}

#[derive(Debug, Deserialize, PartialEq)]
enum Mode {
    Idle,
    Patrol { speed: f64 },
    Follow(String),
    Waypoints(f64, f64),
}

#[derive(Debug, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
enum Color {
    Red,
    Green,
    Blue,
}

fn doc(text: &str) -> Document {
    match Document::parse("config.json", text) {
        Ok(doc) => doc,
        Err(e) => panic!("{e:#}"),
    }
}

fn fail<T: serde::de::DeserializeOwned + std::fmt::Debug>(text: &str, path: &JsonPath) -> Error {
    match doc(text).deserialize_at::<T>(path) {
        Ok(value) => panic!("deserialized: {value:?}"),
        Err(e) => e,
    }
}

fn dev() -> JsonPath {
    JsonPath::root().key("dev")
}

#[test]
fn deserializes_the_value_at_a_path() {
    let text = r#"{
        "dev": {
            "interval_secs": 2, // integers are fine for f64
            "topics": {"publishes": [{"output": "/speech"}, {"output": "/log", "rate_hz": 1}]},
        },
        "prod": {"interval_secs": 3.5}
    }"#;
    let d = doc(text);
    let parsed: Dev = d.deserialize_at(&dev()).unwrap();
    assert_eq!(parsed.interval_secs, 2.0);
    assert_eq!(parsed.voice, None);
    assert_eq!(
        parsed.topics.publishes[0],
        Topic {
            output: "/speech".into(),
            rate_hz: 10
        }
    );
    assert_eq!(parsed.topics.publishes[1].rate_hz, 1);
    assert!(parsed.topics.subscribes.is_empty());
    let prod: Dev = d.deserialize_at(&JsonPath::root().key("prod")).unwrap();
    assert_eq!(prod.topics, Topics::default());
    let rate: u32 = d
        .deserialize_at(&dev().key("topics").key("publishes").index(1).key("rate_hz"))
        .unwrap();
    assert_eq!(rate, 1);
    let all: serde_json::Value = d.deserialize().unwrap();
    assert_eq!(&all, d.value());
}

#[test]
fn reports_a_wrong_type_at_the_value() {
    let text = "{\n  \"dev\": {\n    \"interval_secs\": \"2\",\n  }\n}";
    let e = fail::<Dev>(text, &dev());
    assert_eq!(
        e.to_string(),
        "config.json:3:22: dev.interval_secs: expected a number, found a string \"2\""
    );
    assert_eq!(e.path(), Some(&dev().key("interval_secs")));
    assert_eq!(e.line_column(), Some((3, 22)));
    assert_eq!(e.hint(), Some("write it without quotes: 2"));
    assert!(matches!(e.kind(), ErrorKind::InvalidType { .. }));
}

#[test]
fn words_for_other_wrong_types() {
    let cases: &[(&str, &str, Option<&str>)] = &[
        (
            r#"{"interval_secs": true}"#,
            "expected a number, found `true`",
            None,
        ),
        (
            r#"{"interval_secs": null}"#,
            "expected a number, found null",
            None,
        ),
        (
            r#"{"interval_secs": [1]}"#,
            "expected a number, found an array",
            None,
        ),
        (
            r#"{"interval_secs": 1, "voice": 7}"#,
            "expected a string, found the number 7",
            Some("put it in quotes: \"7\""),
        ),
        (
            r#"{"interval_secs": 1, "topics": {"publishes": {"output": "/x"}}}"#,
            "expected an array, found an object",
            None,
        ),
        (
            r#"{"interval_secs": 1, "topics": 5}"#,
            "expected an object, found the number 5",
            None,
        ),
    ];
    for (text, message, hint) in cases {
        let e = fail::<Dev>(text, &JsonPath::root());
        assert_eq!(&e.message(), message, "{text}");
        assert_eq!(e.hint(), *hint, "{text}");
    }
}

#[test]
fn words_for_integers() {
    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Motor {
        id: u8,
        offset: i8,
        ticks: Option<u64>,
    }
    let e = fail::<Motor>(r#"{"id": 300, "offset": 0}"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:8: id: expected a number from 0 to 255, found the number 300"
    );
    let e = fail::<Motor>(r#"{"id": 1, "offset": -129}"#, &JsonPath::root());
    assert_eq!(
        e.message(),
        "expected a number from -128 to 127, found the number -129"
    );
    let e = fail::<Motor>(r#"{"id": 1.5, "offset": 0}"#, &JsonPath::root());
    assert_eq!(e.message(), "expected a number, found the number 1.5");
    assert_eq!(e.hint(), Some("this field takes a whole number"));
    let e = fail::<Motor>(r#"{"id": "7", "offset": 0}"#, &JsonPath::root());
    assert_eq!(e.hint(), Some("write it without quotes: 7"));
    let e = fail::<Motor>(r#"{"id": 1, "offset": 0, "ticks": -5}"#, &JsonPath::root());
    assert_eq!(e.to_string(), "config.json:1:33: ticks: expected a number from 0 to 18446744073709551615, found the number -5");
}

#[test]
fn reports_a_missing_field_at_the_enclosing_object() {
    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Behavior {
        behavior_name: String,
    }
    let text = "{\n  \"root\": {\n    \"children\": [{}, {\"x\": 1}]\n  }\n}";
    let path = JsonPath::root().key("root").key("children").index(1);
    let e = fail::<Behavior>(text, &path);
    assert_eq!(
        e.to_string(),
        "config.json:3:22: root.children[1]: missing field `behavior_name`"
    );
    assert_eq!(e.hint(), Some("add \"behavior_name\": ... to this object"));
    assert!(matches!(e.kind(), ErrorKind::MissingField { field } if field == "behavior_name"));
}

#[test]
fn reports_a_missing_path_at_its_deepest_existing_part() {
    let d = doc(r#"{"a": {"b": [1]}}"#);
    let e = d
        .deserialize_at::<u8>(&JsonPath::root().key("a").key("c"))
        .unwrap_err();
    assert_eq!(e.to_string(), "config.json:1:7: a: missing field `c`");
    let e = d
        .deserialize_at::<u8>(&JsonPath::root().key("a").key("b").index(3))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "config.json:1:13: a.b: expected an array of at least 4 elements, found 1"
    );
    let e = d
        .deserialize_at::<u8>(&JsonPath::root().key("a").key("b").key("x"))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "config.json:1:13: a.b: expected an object, found an array"
    );
}

#[test]
fn reports_an_unknown_field_at_the_key_with_a_suggestion() {
    let text = "{\"dev\": {\n  \"interval_sec\": 2\n}}";
    let e = fail::<Dev>(text, &dev());
    assert_eq!(
        e.to_string(),
        "config.json:2:3: dev.interval_sec: unknown field `interval_sec`; did you mean `interval_secs`?"
    );
    assert_eq!(e.hint(), None);
    assert!(matches!(
        e.kind(),
        ErrorKind::UnknownField { suggestion: Some(s), expected, .. } if s == "interval_secs" && expected.len() == 3
    ));
    assert_eq!(
        e.render(),
        "config.json:2:3: dev.interval_sec: unknown field `interval_sec`; did you mean `interval_secs`?\n  |\n2 |   \"interval_sec\": 2\n  |   ^^^^^^^^^^^^^^"
    );
}

#[test]
fn lists_the_known_fields_when_none_is_close() {
    let e = fail::<Dev>(
        r#"{"interval_secs": 1, "colour": "red"}"#,
        &JsonPath::root(),
    );
    assert_eq!(e.message(), "unknown field `colour`");
    assert_eq!(
        e.hint(),
        Some("the fields are `interval_secs`, `topics` or `voice`")
    );
}

#[test]
fn tracks_paths_through_nested_arrays_and_maps() {
    let text = r#"{"dev": {"interval_secs": 1, "topics": {"publishes": [
        {"output": "/a"},
        {"output": 5}
    ]}}}"#;
    let e = fail::<Dev>(text, &dev());
    assert_eq!(
        e.to_string(),
        "config.json:3:20: dev.topics.publishes[1].output: expected a string, found the number 5"
    );
    let e = fail::<Dev>(
        r#"{"dev": {"interval_secs": 1, "topics": {"publishes": [{"output": "/a", "rte_hz": 2}]}}}"#,
        &dev(),
    );
    assert_eq!(
        e.path().map(ToString::to_string).as_deref(),
        Some("dev.topics.publishes[0].rte_hz")
    );
    assert_eq!(
        e.message(),
        "unknown field `rte_hz`; did you mean `rate_hz`?"
    );

    let text = r#"{"nodes": {"@mecha10/speaker": {"rate": 1}, "@mecha10/motor": {"rate": "x"}}}"#;
    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Node {
        rate: u32,
    }
    let e = fail::<HashMap<String, Node>>(text, &JsonPath::root().key("nodes"));
    assert_eq!(
        e.to_string(),
        r#"config.json:1:72: nodes["@mecha10/motor"].rate: expected a number, found a string "x""#
    );
    let e = fail::<BTreeMap<u16, u8>>(r#"{"1": 2, "70000": 3}"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:10: [\"70000\"]: expected a number from 0 to 65535, found the number 70000"
    );
    let ok: BTreeMap<u16, bool> = doc(r#"{"1": true, "2": false}"#).deserialize().unwrap();
    assert_eq!(ok.len(), 2);
    let e = fail::<Vec<Vec<u8>>>("[[1], [2, \"3\"]]", &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:11: [1][1]: expected a number, found a string \"3\""
    );
}

#[test]
fn reports_unknown_variants_with_a_suggestion() {
    let e = fail::<Color>(r#"{"c": "bleu"}"#, &JsonPath::root().key("c"));
    assert_eq!(
        e.to_string(),
        "config.json:1:7: c: unknown variant `bleu`; did you mean `blue`?"
    );
    assert_eq!(e.hint(), None);
    let e = fail::<Color>(r#"{"c": "purple"}"#, &JsonPath::root().key("c"));
    assert_eq!(e.message(), "unknown variant `purple`");
    assert_eq!(e.hint(), Some("expected one of `red`, `green` or `blue`"));
    let e = fail::<Mode>(
        r#"{"m": {"Patrl": {"speed": 1}}}"#,
        &JsonPath::root().key("m"),
    );
    assert_eq!(
        e.to_string(),
        "config.json:1:8: m.Patrl: unknown variant `Patrl`; did you mean `Patrol`?"
    );
    let e = fail::<Color>(r#"{"c": 3}"#, &JsonPath::root().key("c"));
    assert_eq!(
        e.message(),
        "expected one of `red`, `green` or `blue`, found the number 3"
    );
}

#[test]
fn deserializes_every_shape_of_enum() {
    let d = doc(r#"["Idle", {"Patrol": {"speed": 1.5}}, {"Follow": "me"}, {"Waypoints": [1, 2]}]"#);
    let modes: Vec<Mode> = d.deserialize().unwrap();
    assert_eq!(
        modes,
        [
            Mode::Idle,
            Mode::Patrol { speed: 1.5 },
            Mode::Follow("me".into()),
            Mode::Waypoints(1.0, 2.0)
        ]
    );
    let e = fail::<Vec<Mode>>(r#"[{"Patrol": {"speed": "fast"}}]"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:23: [0].Patrol.speed: expected a number, found a string \"fast\""
    );
    let e = fail::<Mode>(r#""Follow""#, &JsonPath::root());
    assert_eq!(
        e.message(),
        "expected a variant with a value, like {\"Variant\": ...}, found a bare variant name"
    );
    let e = fail::<Mode>(r#"{"Idle": 1}"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:10: Idle: variant `Idle` takes no value; write it as the string \"Idle\""
    );
    let e = fail::<Mode>(r#"{"Waypoints": [1]}"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:15: Waypoints: expected an array of 2 elements, found 1 element"
    );
}

#[test]
fn handles_options_defaults_tuples_and_internally_tagged_enums() {
    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(tag = "type")]
    enum Node {
        Sequence { children: Vec<String> },
        Wait { secs: f64 },
    }
    let nodes: Vec<Node> =
        doc(r#"[{"type": "Wait", "secs": 1}, {"type": "Sequence", "children": []}]"#)
            .deserialize()
            .unwrap();
    assert_eq!(nodes[0], Node::Wait { secs: 1.0 });
    let e = fail::<Vec<Node>>(r#"[{"type": "Wiat", "secs": 1}]"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:11: [0].type: unknown variant `Wiat`; did you mean `Wait`?"
    );

    let e = fail::<Vec<Node>>(r#"[{"type": "Wait", "secs": "x"}]"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:27: [0].secs: expected a number, found a string \"x\""
    );
    assert_eq!(e.hint(), None);
    pair_and_friends();
}

#[test]
fn narrows_errors_inside_buffered_values_when_unambiguous() {
    #[derive(Debug, Deserialize)]
    #[serde(tag = "type", deny_unknown_fields)]
    #[allow(dead_code)]
    enum Node {
        Sequence { children: Vec<Node> },
        Wait { secs: f64 },
        Threshold { threshold: u8 },
    }
    let text = r#"{"root": {"type": "Sequence", "children": [
        {"type": "Wait", "secs": 1},
        {"type": "Threshold", "threshold": 300}
    ]}}"#;
    let e = fail::<Node>(text, &JsonPath::root().key("root"));
    assert_eq!(
        e.to_string(),
        "config.json:3:44: root.children[1].threshold: expected a number from 0 to 255, found the number 300"
    );
    let text = r#"{"type": "Sequence", "children": [{"type": "Wiat", "secs": 1}]}"#;
    let e = fail::<Node>(text, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:44: children[0].type: unknown variant `Wiat`; did you mean `Wait`?"
    );
    let text = r#"{"type": "Sequence", "children": [{"type": "Wait", "sec": 1}]}"#;
    let e = fail::<Node>(text, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:52: children[0].sec: unknown field `sec`; did you mean `secs`?"
    );
    // Two equal candidates: stay with the object rather than guess.
    let text = r#"{"type": "Sequence", "children": [{"type": "Wait", "secs": "x"}, {"type": "Wait", "secs": "x"}]}"#;
    let e = fail::<Node>(text, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:1: (root): expected a number, found a string \"x\""
    );
}

fn pair_and_friends() {
    let pair: Option<(u8, String)> = doc("[1, \"a\"]").deserialize().unwrap();
    assert_eq!(pair, Some((1, "a".into())));
    let none: Option<(u8, String)> = doc("null").deserialize().unwrap();
    assert_eq!(none, None);
    let e = fail::<(u8, u8)>("[1, 2, 3]", &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:1: (root): expected an array of 2 elements, found 3 elements"
    );
    let e = fail::<[u8; 3]>("[1]", &JsonPath::root());
    assert_eq!(
        e.message(),
        "expected an array of 3 elements, found 1 element"
    );
    let c: char = doc("\"x\"").deserialize().unwrap();
    assert_eq!(c, 'x');
    let e = fail::<char>("\"xy\"", &JsonPath::root());
    assert_eq!(
        e.message(),
        "expected a single character, found a string \"xy\""
    );
    let u: () = doc("null").deserialize().unwrap();
    assert_eq!(u, ());
}

#[test]
fn passes_custom_messages_through() {
    #[derive(Debug, Deserialize)]
    #[serde(try_from = "String")]
    struct TopicPath(#[allow(dead_code)] String);
    impl TryFrom<String> for TopicPath {
        type Error = String;
        fn try_from(s: String) -> Result<Self, String> {
            if s.starts_with('/') {
                Ok(TopicPath(s))
            } else {
                Err(format!("topic `{s}` must start with `/`"))
            }
        }
    }
    let e = fail::<Vec<TopicPath>>(r#"["/ok", "bad"]"#, &JsonPath::root());
    assert_eq!(
        e.to_string(),
        "config.json:1:9: [1]: topic `bad` must start with `/`"
    );
    assert!(matches!(e.kind(), ErrorKind::Invalid { .. }));
}

#[test]
fn renders_the_documented_example_literally() {
    let text = "{\n  \"dev\": {\n    \"interval_secs\": \"2\",\n  }\n}\n";
    let d = Document::parse("configs/nodes/@mecha10/speaker/config.json", text).unwrap();
    let e = d.deserialize_at::<Dev>(&dev()).unwrap_err();
    let expected = r#"configs/nodes/@mecha10/speaker/config.json:3:22: dev.interval_secs: expected a number, found a string "2"
  |
3 |     "interval_secs": "2",
  |                      ^^^
  = hint: write it without quotes: 2"#;
    assert_eq!(e.render(), expected);
    assert_eq!(format!("{e:#}"), expected);
    assert_eq!(d.value()["dev"], json!({"interval_secs": "2"}));
}
