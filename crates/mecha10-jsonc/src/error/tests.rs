use std::error::Error as _;

use super::*;

fn doc(text: &str) -> Document {
    match Document::parse("robot.json", text) {
        Ok(doc) => doc,
        Err(e) => panic!("{e:#}"),
    }
}

#[test]
fn headline_leaves_out_what_is_unknown() {
    let e = Error::in_file("robot.json", "no nodes are defined", None);
    assert_eq!(e.to_string(), "robot.json: no nodes are defined");
    assert_eq!(e.render(), "robot.json: no nodes are defined");
    let e = e.with_hint("add one under \"nodes\"");
    assert_eq!(
        e.render(),
        "robot.json: no nodes are defined\n  = hint: add one under \"nodes\""
    );
    assert_eq!(e.line_column(), None);
    assert_eq!(e.path(), None);
    assert_eq!(e.file(), "robot.json");
}

#[test]
fn syntax_errors_render_without_a_path() {
    let e = Document::parse("robot.json", "{\n  \"a\": 1\n  \"b\": 2\n}").unwrap_err();
    assert_eq!(
        format!("{e:#}"),
        r#"robot.json:3:3: expected `,` or `}` after an object member, found `"`
  |
3 |   "b": 2
  |   ^
  = hint: is a `,` missing at the end of line 2?"#
    );
}

#[test]
fn callers_can_locate_their_own_errors() {
    let text = "{\n  \"nodes\": {\n    \"@mecha10/speakr\": {\"rate\": -1}\n  }\n}";
    let d = doc(text);
    let node = JsonPath::root().key("nodes").key("@mecha10/speakr");
    let e = Error::at_key(
        &d,
        &node,
        "unknown node type `@mecha10/speakr`; did you mean `@mecha10/speaker`?",
        None,
    );
    assert_eq!(
        e.render(),
        r#"robot.json:3:5: nodes["@mecha10/speakr"]: unknown node type `@mecha10/speakr`; did you mean `@mecha10/speaker`?
  |
3 |     "@mecha10/speakr": {"rate": -1}
  |     ^^^^^^^^^^^^^^^^^"#
    );
    let e = Error::at(
        &d,
        &node.clone().key("rate"),
        "must be positive",
        Some("try 10".into()),
    );
    assert_eq!(
        e.render(),
        r#"robot.json:3:33: nodes["@mecha10/speakr"].rate: must be positive
  |
3 |     "@mecha10/speakr": {"rate": -1}
  |                                 ^^
  = hint: try 10"#
    );
    assert!(matches!(e.kind(), ErrorKind::Invalid { message } if message == "must be positive"));
    // A path that is not there points at its nearest existing ancestor.
    let e = Error::at(
        &d,
        &node.clone().key("missing"),
        "needs a `missing` field",
        None,
    );
    assert_eq!(e.line_column(), Some((3, 24)));
    let e = Error::at_range(&d, Some(&node), 10..15, "bad", None);
    assert_eq!(
        e.to_string(),
        "robot.json:2:9: nodes[\"@mecha10/speakr\"]: bad"
    );
    // Out of bounds or inside a character: narrowed, never a panic.
    let e = Error::at_range(&d, None, 1000..2000, "past the end", None);
    assert_eq!(e.line_column(), Some((5, 2)));
}

#[test]
fn carets_stop_at_the_end_of_the_line_for_multi_line_values() {
    let text = "{\n  \"dev\": {\n    \"x\": 1\n  }\n}";
    let d = doc(text);
    let e = Error::at(&d, &JsonPath::root().key("dev"), "is wrong", None);
    assert_eq!(
        e.render(),
        "robot.json:2:10: dev: is wrong\n  |\n2 |   \"dev\": {\n  |          ^"
    );
}

#[test]
fn wide_gutters_tabs_and_unicode_line_up() {
    let mut text = String::from("{\n");
    for i in 0..11 {
        text.push_str(&format!("  \"k{i}\": {i},\n"));
    }
    text.push_str("\t\"名前\": \"é\"\n}");
    let d = doc(&text);
    let e = Error::at(&d, &JsonPath::root().key("名前"), "bad name", None);
    assert_eq!(
        e.render(),
        "robot.json:13:8: [\"名前\"]: bad name\n   |\n13 | \t\"名前\": \"é\"\n   | \t      ^^^"
    );
}

#[test]
fn end_of_file_errors_point_after_the_last_content() {
    let e = Document::parse("robot.json", "{\n  \"a\": 1\n\n").unwrap_err();
    assert_eq!(
        e.render(),
        "robot.json:2:9: unexpected end of file; an object opened at 1:1 is not closed\n  |\n2 |   \"a\": 1\n  |         ^\n  = hint: close it with `}`"
    );
    let e = Document::parse("robot.json", "").unwrap_err();
    assert_eq!(
        e.render(),
        "robot.json:1:1: the file has no JSON value; it is empty or holds only comments\n  |\n1 |\n  | ^"
    );
}

#[test]
fn io_errors_name_the_file_and_keep_their_source() {
    let e = Document::read(std::path::Path::new("/nonexistent/mecha10/config.json")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/mecha10/config.json: cannot read the file: "),
        "{e}"
    );
    assert!(matches!(e.kind(), ErrorKind::Io(_)));
    assert!(e.source().is_some());
}

#[test]
fn errors_are_small_and_shareable_across_threads() {
    fn assert_send_sync<T: Send + Sync + 'static>() {}
    assert_send_sync::<Error>();
    assert_eq!(std::mem::size_of::<Error>(), std::mem::size_of::<usize>());
}
