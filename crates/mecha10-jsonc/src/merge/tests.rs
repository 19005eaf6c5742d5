use serde::Deserialize;
use serde_json::json;

use super::*;

const BASE: &str = r#"{
  "name": "rover",
  "limits": {"speed": 0.5, "turn": 1.5},
  "mount": [0.25, 0.0, 0.15],
  "cameras": [
    {"name": "front", "fov": 60, "size": [320, 240]},
    {"name": "back", "fov": 90, "size": [160, 120]}
  ]
}"#;

fn doc(name: &str, text: &str) -> Document {
    Document::parse(name, text).unwrap()
}

fn cameras_by_name(path: &JsonPath) -> Arrays {
    if *path == JsonPath::root().key("cameras") {
        Arrays::MatchBy {
            key: "name",
            noun: "camera",
        }
    } else {
        Arrays::Replace
    }
}

fn merged(local: &str) -> Result<Value> {
    let base = doc("base.json", BASE);
    let local = doc("local.json", local);
    Ok(Merged::new(&base)
        .over(&local, cameras_by_name)?
        .value()
        .clone())
}

#[test]
fn objects_merge_at_every_depth_and_other_values_replace() {
    let value = merged(r#"{"limits": {"speed": 1.0}, "mount": [0, 0, 1], "extra": null}"#).unwrap();
    assert_eq!(value["limits"], json!({"speed": 1.0, "turn": 1.5}));
    assert_eq!(value["mount"], json!([0, 0, 1]));
    assert_eq!(value["extra"], Value::Null);
    assert_eq!(value["name"], json!("rover"));
    let value = merged(r#"{"limits": 5}"#).unwrap();
    assert_eq!(value["limits"], json!(5));
}

#[test]
fn match_by_merges_named_and_positional_elements_and_adds_new_names() {
    let value = merged(
        r#"{"cameras": [
            {"name": "back", "fov": 120},
            {"size": [640, 480]},
            {"name": "top", "fov": 30}
        ]}"#,
    )
    .unwrap();
    assert_eq!(
        value["cameras"],
        json!([
            {"name": "front", "fov": 60, "size": [320, 240]},
            {"name": "back", "fov": 120, "size": [640, 480]},
            {"name": "top", "fov": 30, "size": [320, 240]}
        ])
    );
}

#[test]
fn an_unnamed_element_past_the_end_is_refused_where_it_is_written() {
    let error = merged("{\"cameras\": [{}, {}, {\"fov\": 10}]}").unwrap_err();
    assert_eq!(
        error.to_string(),
        "local.json:1:22: cameras[2]: a new camera needs a `name`"
    );
    assert_eq!(
        error.hint(),
        Some("name an existing camera, such as \"front\", to change it")
    );
}

#[test]
fn a_new_element_with_nothing_below_stands_alone() {
    let base = doc("base.json", r#"{"cameras": []}"#);
    let local = doc("local.json", r#"{"cameras": [{"name": "solo"}]}"#);
    let merged = Merged::new(&base).over(&local, cameras_by_name).unwrap();
    assert_eq!(merged.value()["cameras"], json!([{"name": "solo"}]));
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Robot {
    name: String,
    limits: Limits,
    mount: [f64; 3],
    cameras: Vec<Camera>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Limits {
    speed: f64,
    turn: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Camera {
    name: String,
    fov: f64,
    size: [u32; 2],
}

fn decode_error(local: &str) -> String {
    let base = doc("base.json", BASE);
    let local = doc("local.json", local);
    Merged::new(&base)
        .over(&local, cameras_by_name)
        .unwrap()
        .deserialize::<Robot>()
        .unwrap_err()
        .to_string()
}

#[test]
fn decoding_errors_name_the_overlay_its_line_column_and_its_own_path() {
    // The second camera of the merged list is the overlay's first entry.
    assert_eq!(
        decode_error("{\n  \"cameras\": [\n    {\"name\": \"back\", \"fvo\": 1}\n  ]\n}"),
        "local.json:3:22: cameras[0].fvo: unknown field `fvo`; did you mean `fov`?"
    );
    assert_eq!(
        decode_error("{\"limits\": {\"turn\": \"fast\"}}"),
        "local.json:1:21: limits.turn: expected a number, found a string \"fast\""
    );
    let message = decode_error("{\"limits\": 5}");
    assert!(
        message.starts_with("local.json:1:12: limits: expected"),
        "{message}"
    );
}

#[test]
fn rule_errors_point_at_the_file_that_set_the_value() {
    let base = doc("base.json", BASE);
    let local = doc("local.json", "{\n  \"limits\": {\"turn\": 9}\n}");
    let merged = Merged::new(&base).over(&local, cameras_by_name).unwrap();
    let limits = JsonPath::root().key("limits");
    let (speed, turn) = (limits.clone().key("speed"), limits.key("turn"));
    assert_eq!(
        merged.error_at(&turn, "too fast", None).to_string(),
        "local.json:2:22: limits.turn: too fast"
    );
    assert_eq!(
        merged.error_at(&speed, "too slow", None).to_string(),
        "base.json:3:23: limits.speed: too slow"
    );
    let both = [speed, turn.clone()];
    assert_eq!(merged.latest(&both), Some(&turn));
    assert_eq!(merged.latest(&[]), None);
}

#[test]
fn source_follows_matched_elements_to_their_place_in_each_file() {
    let base = doc("base.json", BASE);
    let local = doc("local.json", r#"{"cameras": [{"name": "back", "fov": 1}]}"#);
    let merged = Merged::new(&base).over(&local, cameras_by_name).unwrap();
    let back = JsonPath::root().key("cameras").index(1);
    let (file, path) = merged.source(&back.clone().key("fov"));
    assert_eq!(
        (file.name(), path.to_string()),
        ("local.json", "cameras[0].fov".into())
    );
    let (file, path) = merged.source(&back.clone().key("size"));
    assert_eq!(
        (file.name(), path.to_string()),
        ("base.json", "cameras[1].size".into())
    );
    let (file, path) = merged.source(&back.key("lens").key("f"));
    assert_eq!(
        (file.name(), path.to_string()),
        ("local.json", "cameras[0].lens.f".into())
    );
}

#[test]
fn match_by_refuses_two_elements_of_one_name_in_the_same_file() {
    let err = merged(
        r#"{"cameras": [
            {"name": "top", "fov": 30},
            {"name": "top", "fov": 40}
        ]}"#,
    )
    .unwrap_err();
    let text = err.to_string();
    assert!(
        text.starts_with("local.json:3:22: cameras[1].name: a second camera named `top` in this file (the first is [0])"),
        "{text}"
    );
    // Naming the base's camera once, beside a new one, is still fine.
    assert!(merged(r#"{"cameras": [{"name": "front"}, {"name": "top"}]}"#).is_ok());
}
