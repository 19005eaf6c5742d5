use serde_json::{json, Value};

use crate::{Document, JsonPath};

fn add_element(text: &str, path: &[&str], element: Value) -> String {
    let doc = Document::parse("t.json", text).expect("parses");
    let path = path.iter().fold(JsonPath::root(), |p, k| p.key(*k));
    doc.with_array_element(&path, &element).expect("edits")
}

fn add_member(text: &str, path: &[&str], key: &str, value: Value) -> String {
    let doc = Document::parse("t.json", text).expect("parses");
    let path = path.iter().fold(JsonPath::root(), |p, k| p.key(*k));
    doc.with_member(&path, key, &value).expect("edits")
}

#[test]
fn an_inline_array_grows_inline() {
    assert_eq!(
        add_element("{\"a\": [1, 2]}", &["a"], json!(3)),
        "{\"a\": [1, 2, 3]}"
    );
    assert_eq!(
        add_element("{\"a\": []}", &["a"], json!("x")),
        "{\"a\": [\"x\"]}"
    );
    assert_eq!(
        add_element("{\"a\": [ ]}", &["a"], json!("x")),
        "{\"a\": [\"x\"]}"
    );
}

#[test]
fn an_array_of_lines_gets_a_line_with_the_same_indent() {
    let text = "{\n  \"a\": [\n    \"x\", // first\n    \"y\" // second\n  ]\n}\n";
    assert_eq!(
        add_element(text, &["a"], json!("z")),
        "{\n  \"a\": [\n    \"x\", // first\n    \"y\", // second\n    \"z\"\n  ]\n}\n"
    );
}

#[test]
fn a_trailing_comma_is_kept_and_not_doubled() {
    let text = "{\n  \"a\": [\n    \"x\",\n  ],\n}\n";
    assert_eq!(
        add_element(text, &["a"], json!("y")),
        "{\n  \"a\": [\n    \"x\",\n    \"y\"\n  ],\n}\n"
    );
    assert_eq!(add_element("[1, 2,]", &[], json!(3)), "[1, 2, 3]");
}

#[test]
fn a_member_goes_after_the_last_one_in_the_text() {
    // serde_json's map is sorted; the text's last member is `b`.
    let text = "{\n\t\"z\": 1,\n\t\"b\": {\"c\": 2} /* keep */\n}";
    assert_eq!(
        add_member(text, &[], "m", json!(true)),
        "{\n\t\"z\": 1,\n\t\"b\": {\"c\": 2}, /* keep */\n\t\"m\": true\n}"
    );
}

#[test]
fn an_empty_object_gets_one_member_per_line() {
    let text = "{\n  \"nodes\": {}\n}\n";
    assert_eq!(
        add_member(text, &["nodes"], "framework", json!(["@mecha10/camera"])),
        "{\n  \"nodes\": {\n    \"framework\": [\"@mecha10/camera\"]\n  }\n}\n"
    );
}

#[test]
fn a_long_value_is_pretty_printed_at_the_members_indent() {
    let value = json!({"description": "teleoperated driving with a keyboard", "nodes": ["@mecha10/teleop", "@mecha10/motor"]});
    let out = add_member(
        "{\n  \"modes\": {\n    \"dev\": {}\n  }\n}",
        &["modes"],
        "teleop",
        value.clone(),
    );
    let doc = Document::parse("t.json", out.as_str()).unwrap();
    assert_eq!(
        doc.get(&JsonPath::root().key("modes").key("teleop")),
        Some(&value)
    );
    assert!(
        out.contains("\n    \"teleop\": {\n      \"description\""),
        "{out}"
    );
}

#[test]
fn a_member_on_the_closing_line_stays_before_the_brace() {
    assert_eq!(
        add_member("{\n  \"a\": 1 }", &[], "b", json!(2)),
        "{\n  \"a\": 1,\n  \"b\": 2 }"
    );
}

#[test]
fn a_block_comment_running_past_the_line_is_not_split() {
    let text = "{\n  \"a\": 1 /* one\n  two */\n}";
    let out = add_member(text, &[], "b", json!(2));
    assert_eq!(out, "{\n  \"a\": 1,\n  \"b\": 2 /* one\n  two */\n}");
}

#[test]
fn adding_an_existing_key_or_into_a_scalar_is_an_error() {
    let doc = Document::parse("t.json", "{\"a\": 1}").unwrap();
    let err = doc
        .with_member(&JsonPath::root(), "a", &json!(2))
        .unwrap_err();
    assert!(err.to_string().contains("`a` is here already"), "{err}");
    let err = doc
        .with_array_element(&JsonPath::root().key("a"), &json!(2))
        .unwrap_err();
    assert!(err.to_string().contains("expected an array"), "{err}");
    let err = doc
        .with_array_element(&JsonPath::root().key("b"), &json!(2))
        .unwrap_err();
    assert!(format!("{err:#}").contains("not there"), "{err:#}");
}

#[test]
fn every_edit_of_the_template_project_file_parses_to_the_intended_value() {
    let text = include_str!("../../../../templates/project/mecha10.json");
    let doc = Document::parse("mecha10.json", text).unwrap();
    let path = JsonPath::root()
        .key("lifecycle")
        .key("modes")
        .key("dev")
        .key("nodes");
    let out = doc
        .with_array_element(&path, &json!("@mecha10/camera"))
        .unwrap();
    let again = Document::parse("mecha10.json", out.as_str()).unwrap();
    assert_eq!(
        again.get(&path),
        Some(&json!([
            "@mecha10/listener",
            "@mecha10/speaker",
            "@mecha10/camera"
        ]))
    );
    // Nothing else changed: removing the insertion gives the original back.
    assert_eq!(out.replacen(", \"@mecha10/camera\"", "", 1), text);
}
