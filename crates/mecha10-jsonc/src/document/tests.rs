use serde_json::json;

use super::*;

fn temp_file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("mecha10-jsonc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn reads_a_file_and_names_it_by_its_path() {
    let path = temp_file("ok.json", b"{\"a\": [1, 2] // two\n}");
    let doc = Document::read(&path).unwrap();
    assert_eq!(doc.name(), path.display().to_string());
    assert_eq!(doc.value(), &json!({"a": [1, 2]}));
    assert_eq!(doc.text(), "{\"a\": [1, 2] // two\n}");

    let path = temp_file("bad.json", b"{\"a\": 1,\n \"a\": 2}");
    let e = Document::read(&path).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}:2:2: duplicate key `a`; it is already defined at 1:2",
            path.display()
        )
    );
}

#[test]
fn reports_invalid_utf8_where_it_starts() {
    let path = temp_file("latin1.json", b"{\n  \"name\": \"caf\xe9\"\n}");
    let e = Document::read(&path).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}:2:15: the file is not valid UTF-8 (byte 0xe9)",
            path.display()
        )
    );
    assert_eq!(e.hint(), Some("save the file as UTF-8"));
}

#[test]
fn maps_offsets_to_lines_and_character_columns() {
    let text = "{\r\n  \"é\": 1,\n\t\"b\": [true]\n}";
    let doc = Document::parse("t.json", text).unwrap();
    assert_eq!(doc.line_column(0), (1, 1));
    assert_eq!(doc.line_column(1), (1, 2));
    assert_eq!(doc.line_column(2), (1, 3));
    assert_eq!(doc.line_column(3), (2, 1));
    assert_eq!(doc.location(&JsonPath::root().key("é")), Some((2, 8)));
    assert_eq!(
        doc.location(&JsonPath::root().key("b").index(0)),
        Some((3, 8))
    );
    // Inside a multi-byte character and past the end: clamped, not a panic.
    let inside = text.find('é').unwrap() + 1;
    assert_eq!(doc.line_column(inside), (2, 4));
    assert_eq!(doc.line_column(10_000), (4, 2));
    assert_eq!(doc.location(&JsonPath::root().key("nope")), None);
}

#[test]
fn gets_values_by_path() {
    let doc = Document::parse("t.json", r#"{"a": [{"b": null}], "c": 1}"#).unwrap();
    assert_eq!(
        doc.get(&JsonPath::root().key("a").index(0).key("b")),
        Some(&json!(null))
    );
    assert_eq!(doc.get(&JsonPath::root().key("c").index(0)), None);
    assert_eq!(doc.get(&JsonPath::root().key("a").key("b")), None);
    assert_eq!(doc.get(&JsonPath::root()), Some(doc.value()));
}
