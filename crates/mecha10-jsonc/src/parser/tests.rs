use serde_json::json;

use crate::{Document, ErrorKind, JsonPath, MAX_DEPTH};

fn value(text: &str) -> serde_json::Value {
    match Document::parse("t.json", text) {
        Ok(doc) => doc.into_value(),
        Err(e) => panic!("{e:#}"),
    }
}

/// The headline of the error `text` fails with, without the file name.
fn error(text: &str) -> String {
    match Document::parse("t.json", text) {
        Ok(doc) => panic!("parsed: {:?}", doc.value()),
        Err(e) => e.to_string().trim_start_matches("t.json:").to_owned(),
    }
}

fn hint(text: &str) -> Option<String> {
    Document::parse("t.json", text)
        .err()?
        .hint()
        .map(str::to_owned)
}

#[test]
fn parses_plain_json() {
    let text = r#"{"a": [1, -2, 3.5, true, false, null, "s"], "b": {}, "c": []}"#;
    assert_eq!(
        value(text),
        serde_json::from_str::<serde_json::Value>(text).unwrap()
    );
}

#[test]
fn accepts_comments_in_every_place_whitespace_may_be() {
    let text = r#"// leading line comment
/* leading block */ { // after the brace
  /* before a key */ "max_linear_speed" /* before colon */ : /* before value */ 1.0, // Faster robot
  "list": [ // after bracket
    1, // after an element
    /* between */ 2 /* before comma */ , 3
    // before the closing bracket
  ], "empty": [ /* only a comment */ ], "obj": { // only comments
  }
  /* before the closing brace */ } // trailing comment
/* trailing block */"#;
    assert_eq!(
        value(text),
        json!({"max_linear_speed": 1.0, "list": [1, 2, 3], "empty": [], "obj": {}})
    );
}

#[test]
fn comment_markers_inside_strings_are_text() {
    let text = r#"{"url": "http://example.com/*x*/", "c": "// not a comment", "d": "/*"}"#;
    assert_eq!(
        value(text),
        json!({"url": "http://example.com/*x*/", "c": "// not a comment", "d": "/*"})
    );
}

#[test]
fn comments_end_at_the_line_end_or_the_closing_marker() {
    assert_eq!(value("[1 // ]\n]"), json!([1]));
    assert_eq!(value("[1 /* ] \n ] */ ]"), json!([1]));
    assert_eq!(value("[1 /**/, /***/ 2]"), json!([1, 2]));
    assert_eq!(value("1 // no newline at the end"), json!(1));
    assert_eq!(value("[1, /* a /* b */ 2]"), json!([1, 2]));
    assert_eq!(value("{\r\n\"a\": 1 // x\r\n}\r\n"), json!({"a": 1}));
}

#[test]
fn accepts_one_trailing_comma() {
    assert_eq!(value("[1, 2,]"), json!([1, 2]));
    assert_eq!(value("{\"a\": 1,}"), json!({"a": 1}));
    assert_eq!(value("{\"a\": [1,], // comment\n}"), json!({"a": [1]}));
    assert_eq!(error("[1,,]"), "1:4: expected a value, found `,`");
    assert_eq!(error("[,]"), "1:2: expected a value, found `,`");
    assert_eq!(error("{,}"), "1:2: expected a string key or `}`, found `,`");
    assert_eq!(
        error("{\"a\": 1,,}"),
        "1:9: expected a string key or `}`, found `,`"
    );
}

#[test]
fn accepts_a_byte_order_mark() {
    assert_eq!(value("\u{feff}{\"a\": 1}"), json!({"a": 1}));
    assert_eq!(
        error("{\"a\": 1}\u{feff}"),
        "1:9: trailing text after the JSON value"
    );
}

#[test]
fn reads_numbers_like_serde_json() {
    for text in [
        "0",
        "-0",
        "1",
        "-1",
        "18446744073709551615",
        "18446744073709551616",
        "-9223372036854775808",
        "-9223372036854775809",
        "1.5",
        "-0.0",
        "1e2",
        "1E+2",
        "1e-2",
        "2.5e-3",
        "1e-400",
        "123456789012345678901234567890",
        "0.1",
        "1.7976931348623157e308",
    ] {
        let expected: serde_json::Value = serde_json::from_str(text).unwrap();
        let ours = value(text);
        assert_eq!(ours, expected, "{text}");
        assert_eq!(ours.is_u64(), expected.is_u64(), "{text}");
        assert_eq!(ours.is_i64(), expected.is_i64(), "{text}");
        assert_eq!(ours.is_f64(), expected.is_f64(), "{text}");
    }
    assert!(value("-0").as_f64().unwrap().is_sign_negative());
    // Correctly rounded, as serde_json's `float_roundtrip` feature is (its default is not).
    assert_eq!(value("302046e44").as_f64(), Some(3.02046e49));
}

#[test]
fn reports_bad_numbers() {
    assert_eq!(
        error("[01]"),
        "1:2: invalid number: leading zeros are not allowed"
    );
    assert_eq!(
        error("[-]"),
        "1:3: invalid number: expected a digit after `-`, found `]`"
    );
    assert_eq!(
        error("[1.]"),
        "1:4: invalid number: expected a digit after the decimal point, found `]`"
    );
    assert_eq!(
        error("[1e]"),
        "1:4: invalid number: expected a digit in the exponent, found `]`"
    );
    assert_eq!(
        error("[1e+"),
        "1:5: unexpected end of file; an array opened at 1:1 is not closed"
    );
    assert_eq!(error("1e400"), "1:1: number out of range");
    assert_eq!(error("{\"t\": 10ms}"), "1:7: invalid number `10ms`");
    assert_eq!(
        hint("{\"t\": 10ms}").as_deref(),
        Some("a number has no unit or suffix; write `10`")
    );
    assert_eq!(error("[+1]"), "1:2: expected a value, found `+`");
    assert_eq!(
        hint("[+1]").as_deref(),
        Some("JSON numbers have no leading `+`")
    );
    assert_eq!(error("[.5]"), "1:2: expected a value, found `.`");
    assert_eq!(
        error("-Infinity"),
        "1:2: invalid number: expected a digit after `-`, found `Infinity`"
    );
}

#[test]
fn decodes_every_escape() {
    let text = r#""\" \\ \/ \b \f \n \r \t \u0041 \u00e9 \u20AC \ud83d\ude00 \u0000""#;
    assert_eq!(
        value(text),
        json!("\" \\ / \u{8} \u{c} \n \r \t A é € 😀 \u{0}")
    );
    assert_eq!(value("\"héllo → 世界\""), json!("héllo → 世界"));
}

#[test]
fn reports_bad_strings() {
    assert_eq!(error("{\"a\": \"abc"), "1:7: unterminated string");
    assert_eq!(error("[\"abc\n\"]"), "1:2: unterminated string");
    assert_eq!(
        hint("[\"abc\n\"]").as_deref(),
        Some("the line ends before the closing `\"`; to put a line break in a string, write `\\n`")
    );
    assert_eq!(
        error(r#"["a\qb"]"#),
        "1:4: invalid escape `\\q` in a string"
    );
    assert_eq!(error("[\"a\\é\"]"), "1:4: invalid escape `\\é` in a string");
    assert_eq!(error("[\"a\\"), "1:2: unterminated string");
    assert_eq!(
        error(r#"["\u12G4"]"#),
        "1:3: invalid unicode escape: `\\u` must be followed by four hex digits"
    );
    assert_eq!(
        error(r#"["\u12"#),
        "1:3: invalid unicode escape: `\\u` must be followed by four hex digits"
    );
    assert_eq!(
        error(r#"["\ud83d"]"#),
        "1:3: invalid unicode escape: `\\ud83d` is half of a surrogate pair"
    );
    assert_eq!(
        error(r#"["\ud83d\u0041"]"#),
        "1:3: invalid unicode escape: `\\ud83d` is half of a surrogate pair"
    );
    assert_eq!(
        error(r#"["\ude00"]"#),
        "1:3: invalid unicode escape: `\\ude00` is half of a surrogate pair"
    );
    assert_eq!(
        error("[\"a\tb\"]"),
        "1:4: control character U+0009 in a string"
    );
    assert_eq!(hint("[\"a\tb\"]").as_deref(), Some("write it as `\\t`"));
}

#[test]
fn reports_structure_errors_at_the_exact_position() {
    assert_eq!(
        error("{\"a\": 1 \"b\": 2}"),
        "1:9: expected `,` or `}` after an object member, found `\"`"
    );
    assert_eq!(
        hint("{\"a\": 1 \"b\": 2}").as_deref(),
        Some("is a `,` missing before it?")
    );
    assert_eq!(
        error("{\n  \"a\": 1\n  \"b\": 2\n}"),
        "3:3: expected `,` or `}` after an object member, found `\"`"
    );
    assert_eq!(
        hint("{\n  \"a\": 1\n  \"b\": 2\n}").as_deref(),
        Some("is a `,` missing at the end of line 2?")
    );
    assert_eq!(
        error("[1 2]"),
        "1:4: expected `,` or `]` after an array element, found `2`"
    );
    assert_eq!(
        error("[1}"),
        "1:3: expected `,` or `]` after an array element, found `}`"
    );
    assert_eq!(
        hint("[1}").as_deref(),
        Some("the array opened at 1:1 is closed by `]`")
    );
    assert_eq!(
        error("{\"a\" 1}"),
        "1:6: expected `:` after the key \"a\", found `1`"
    );
    assert_eq!(
        error("{\"a\" = 1}"),
        "1:6: expected `:` after the key \"a\", found `=`"
    );
    assert_eq!(error("{\"a\": }"), "1:7: expected a value, found `}`");
    assert_eq!(
        error("{a: 1}"),
        "1:2: expected a string key or `}`, found `a`"
    );
    assert_eq!(
        hint("{a: 1}").as_deref(),
        Some("keys are written in double quotes: \"a\"")
    );
    assert_eq!(
        error("{'a': 1}"),
        "1:2: expected a string key or `}`, found `'`"
    );
    assert_eq!(error("[True]"), "1:2: expected a value, found `True`");
    assert_eq!(
        hint("[True]").as_deref(),
        Some("JSON booleans are lowercase: `true`")
    );
    assert_eq!(error("[nul]"), "1:2: expected a value, found `nul`");
    assert_eq!(error("[1] [2]"), "1:5: trailing text after the JSON value");
    assert_eq!(error("{} x"), "1:4: trailing text after the JSON value");
    assert_eq!(
        error("[1 / 2]"),
        "1:4: expected `,` or `]` after an array element, found `/`"
    );
    assert_eq!(
        hint("[/ 1]").as_deref(),
        Some("a comment starts with `//` or `/*`")
    );
    assert_eq!(
        error("[\u{a0}1]"),
        "1:2: expected a value, found the character U+00A0"
    );
}

#[test]
fn reports_the_end_of_the_file() {
    assert_eq!(
        error(""),
        "1:1: the file has no JSON value; it is empty or holds only comments"
    );
    assert_eq!(
        error("  // nothing\n"),
        "2:1: the file has no JSON value; it is empty or holds only comments"
    );
    assert_eq!(
        error("{"),
        "1:2: unexpected end of file; an object opened at 1:1 is not closed"
    );
    assert_eq!(
        error("{\n  \"a\": [1,\n"),
        "2:11: unexpected end of file; an array opened at 2:8 is not closed"
    );
    assert_eq!(
        error("{\"a\": "),
        "1:6: unexpected end of file; an object opened at 1:1 is not closed"
    );
    assert_eq!(
        error("{\"a\""),
        "1:5: unexpected end of file; an object opened at 1:1 is not closed"
    );
    assert_eq!(hint("{\"a\": 1").as_deref(), Some("close it with `}`"));
    assert_eq!(
        error("[1, /* never closed"),
        "1:5: unterminated block comment"
    );
    assert_eq!(error("[tru"), "1:2: expected a value, found `tru`");
}

#[test]
fn rejects_duplicate_keys_naming_both_places() {
    let text = "{\n  \"a\": 1,\n  \"b\": {\"x\": 1},\n  \"a\": 2\n}";
    assert_eq!(
        error(text),
        "4:3: duplicate key `a`; it is already defined at 2:3"
    );
    let Err(e) = Document::parse("t.json", text) else {
        panic!()
    };
    assert!(matches!(
        e.kind(),
        ErrorKind::DuplicateKey { key, first_line: 2, first_column: 3 } if key == "a"
    ));
    assert_eq!(
        error(r#"{"a": {"x": 1, "x": 2}}"#),
        "1:16: duplicate key `x`; it is already defined at 1:8"
    );
    // Same content, different escapes: still the same key.
    assert_eq!(
        error(r#"{"A": 1, "\u0041": 2}"#),
        "1:10: duplicate key `A`; it is already defined at 1:2"
    );
    assert_eq!(
        value(r#"[{"a": 1}, {"a": 2}]"#),
        json!([{"a": 1}, {"a": 2}])
    );
}

#[test]
fn counts_columns_in_characters() {
    assert_eq!(
        error("{\"é世😀\": 1 x}"),
        "1:11: expected `,` or `}` after an object member, found `x`"
    );
    let doc = Document::parse("t.json", "{\"ключ\": \"значение\", \"b\": 2}").unwrap();
    assert_eq!(doc.location(&JsonPath::root().key("b")), Some((1, 27)));
    assert_eq!(doc.location(&JsonPath::root().key("ключ")), Some((1, 10)));
}

#[test]
fn caps_the_nesting_depth() {
    let ok = format!("{}{}", "[".repeat(MAX_DEPTH), "]".repeat(MAX_DEPTH));
    let doc = Document::parse("t.json", ok).unwrap();
    // The deserializer recurses as deep as the parser allows, on a test thread's stack.
    let through_serde: serde_json::Value = doc.deserialize().unwrap();
    assert_eq!(&through_serde, doc.value());
    let objects = format!("{}1{}", "{\"a\": ".repeat(MAX_DEPTH), "}".repeat(MAX_DEPTH));
    let doc = Document::parse("t.json", objects).unwrap();
    let through_serde: serde_json::Value = doc.deserialize().unwrap();
    assert_eq!(&through_serde, doc.value());
    let deep = format!("{}{}", "[".repeat(MAX_DEPTH + 1), "]".repeat(MAX_DEPTH + 1));
    assert_eq!(
        error(&deep),
        "1:129: too deeply nested: more than 128 levels of arrays and objects"
    );
    // Far deeper than any stack could recurse: must fail fast, not overflow.
    let very_deep = "{\"a\":".repeat(100_000);
    assert!(matches!(
        Document::parse("t.json", very_deep).unwrap_err().kind(),
        ErrorKind::TooDeep { limit: 128 }
    ));
}

#[test]
fn records_spans_of_keys_and_values_at_every_depth() {
    let text = "{\"a\": [10, {\"b\": \"x\"}], \"c\": null}";
    let doc = Document::parse("t.json", text).unwrap();
    let slice = |path: &JsonPath| {
        let span = doc.span(path).unwrap();
        (span.key.map(|k| &text[k]), &text[span.value])
    };
    assert_eq!(slice(&JsonPath::root()), (None, text));
    assert_eq!(
        slice(&JsonPath::root().key("a")),
        (Some("\"a\""), "[10, {\"b\": \"x\"}]")
    );
    assert_eq!(slice(&JsonPath::root().key("a").index(0)), (None, "10"));
    assert_eq!(
        slice(&JsonPath::root().key("a").index(1)),
        (None, "{\"b\": \"x\"}")
    );
    assert_eq!(
        slice(&JsonPath::root().key("a").index(1).key("b")),
        (Some("\"b\""), "\"x\"")
    );
    assert_eq!(slice(&JsonPath::root().key("c")), (Some("\"c\""), "null"));
    assert_eq!(doc.span(&JsonPath::root().key("a").index(2)), None);
    assert_eq!(doc.span(&JsonPath::root().key("c").key("d")), None);
    assert_eq!(doc.span(&JsonPath::root().index(0)), None);
}
