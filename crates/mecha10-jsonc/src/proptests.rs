//! Properties over generated documents: what serde_json writes we read back exactly, with
//! a correct span for every value, and no input makes the parser panic.

use proptest::prelude::*;
use serde_json::{Map, Number, Value};

use crate::{Document, ErrorKind, JsonPath};

fn arb_number() -> impl Strategy<Value = Number> {
    prop_oneof![
        any::<u64>().prop_map(Number::from),
        any::<i64>().prop_map(Number::from),
        any::<f64>().prop_filter_map("finite", Number::from_f64),
        (-1000i32..1000, -20i32..20).prop_filter_map("finite", |(m, e)| Number::from_f64(
            f64::from(m) * 10f64.powi(e)
        )),
    ]
}

fn arb_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        arb_number().prop_map(Value::Number),
        any::<String>().prop_map(Value::String),
        "[a-z/@\"\\\\ ]{0,8}".prop_map(Value::String),
    ];
    leaf.prop_recursive(6, 64, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(Value::Array),
            prop::collection::vec((any::<String>(), inner), 0..8)
                .prop_map(|members| Value::Object(members.into_iter().collect::<Map<_, _>>())),
        ]
    })
}

/// Every path in `value`, depth first, with the value there.
fn paths(value: &Value, path: JsonPath, out: &mut Vec<(JsonPath, Value)>) {
    out.push((path.clone(), value.clone()));
    match value {
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                paths(item, path.clone().index(i), out);
            }
        }
        Value::Object(members) => {
            for (key, member) in members {
                paths(member, path.clone().key(key.clone()), out);
            }
        }
        _ => {}
    }
}

/// Checks that `text` parses to `value`, and that the span of every value in it is
/// text that reads back as that value (and its key as that key).
fn check_round_trip(text: &str, value: &Value) -> Result<(), TestCaseError> {
    let doc = match Document::parse("gen.json", text) {
        Ok(doc) => doc,
        Err(e) => return Err(TestCaseError::fail(format!("{e:#}\n{text}"))),
    };
    prop_assert_eq!(doc.value(), value);
    let through_serde: Value = doc
        .deserialize()
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(&through_serde, value);
    let mut all = Vec::new();
    paths(value, JsonPath::root(), &mut all);
    for (path, sub) in all {
        let span = doc.span(&path);
        prop_assert!(span.is_some(), "no span for {}", path);
        let span = span.unwrap_or_else(|| unreachable!());
        let sub_text = &text[span.value.clone()];
        let reparsed = Document::parse("sub.json", sub_text)
            .map(Document::into_value)
            .ok();
        prop_assert_eq!(reparsed.as_ref(), Some(&sub), "{} at {}", sub_text, path);
        if let Some(crate::Segment::Key(key)) = path.last() {
            let key_text = span.key.clone().map(|k| &text[k]);
            let parsed_key = key_text.and_then(|k| serde_json::from_str::<String>(k).ok());
            prop_assert_eq!(parsed_key.as_ref(), Some(key), "key of {}", path);
        }
    }
    Ok(())
}

/// Writes `value` as JSON with comments, whitespace and trailing commas drawn from
/// `choices` between every pair of tokens.
fn write_with_trivia(value: &Value, choices: &mut impl Iterator<Item = u8>, out: &mut String) {
    fn trivia(choices: &mut impl Iterator<Item = u8>, out: &mut String) {
        const TRIVIA: &[&str] = &[
            "",
            "",
            " ",
            "\n",
            "\t",
            "\r\n",
            "// note, with \"quotes\" and /* */\n",
            "/* c */",
            "/* multi\n line * / */",
            "/**/",
        ];
        let pick = usize::from(choices.next().unwrap_or(0));
        out.push_str(TRIVIA[pick % TRIVIA.len()]);
    }
    let trailing_comma =
        |choices: &mut dyn Iterator<Item = u8>| choices.next().unwrap_or(0) % 3 == 0;
    match value {
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                trivia(choices, out);
                write_with_trivia(item, choices, out);
                trivia(choices, out);
                if i + 1 < items.len() || trailing_comma(choices) {
                    out.push(',');
                }
            }
            trivia(choices, out);
            out.push(']');
        }
        Value::Object(members) => {
            out.push('{');
            for (i, (key, member)) in members.iter().enumerate() {
                trivia(choices, out);
                out.push_str(&Value::String(key.clone()).to_string());
                trivia(choices, out);
                out.push(':');
                trivia(choices, out);
                write_with_trivia(member, choices, out);
                trivia(choices, out);
                if i + 1 < members.len() || trailing_comma(choices) {
                    out.push(',');
                }
            }
            trivia(choices, out);
            out.push('}');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

/// Text built from JSON-ish fragments, far likelier than random characters to reach
/// deep into the parser's error paths.
fn arb_jsonish() -> impl Strategy<Value = String> {
    const TOKENS: &[&str] = &[
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        "\"",
        "\"k\"",
        "\"a\\\"b\"",
        "\\",
        "\\u",
        "\\ud83d",
        "\\ude00",
        "d83d",
        "0",
        "1",
        "-",
        ".",
        "e",
        "E+",
        "12.5e-3",
        "true",
        "false",
        "null",
        "nul",
        "//",
        "/*",
        "*/",
        "\n",
        " ",
        "\t",
        "é",
        "😀",
        "\u{0}",
        "\u{feff}",
        "'",
        "x",
    ];
    prop::collection::vec(prop::sample::select(TOKENS), 0..40).prop_map(|tokens| tokens.concat())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn reads_back_what_serde_json_writes(value in arb_value()) {
        check_round_trip(&serde_json::to_string(&value).unwrap_or_default(), &value)?;
        check_round_trip(&serde_json::to_string_pretty(&value).unwrap_or_default(), &value)?;
    }

    #[test]
    fn comments_and_trailing_commas_change_nothing(value in arb_value(), choices in prop::collection::vec(any::<u8>(), 0..512)) {
        let mut text = String::new();
        let mut choices = choices.into_iter().cycle();
        write_with_trivia(&value, &mut choices, &mut text);
        check_round_trip(&text, &value)?;
    }

    #[test]
    fn never_panics_on_arbitrary_text(text in any::<String>()) {
        if let Err(e) = Document::parse("fuzz.json", text) {
            let _ = e.render();
        }
    }

    #[test]
    fn agrees_with_serde_json_and_never_panics_on_jsonish_text(text in arb_jsonish()) {
        let ours = Document::parse("fuzz.json", text.as_str());
        match &ours {
            Ok(doc) => {
                let _: Value = doc.deserialize().map_err(|e| TestCaseError::fail(e.to_string()))?;
            }
            Err(e) => {
                let rendered = e.render();
                prop_assert!(rendered.starts_with("fuzz.json:"), "{}", rendered);
                prop_assert!(e.line_column().is_some());
            }
        }
        // What serde_json accepts we accept too, with the same value, except for
        // duplicate keys, which we refuse on purpose.
        if let Ok(expected) = serde_json::from_str::<Value>(&text) {
            match ours {
                Ok(doc) => prop_assert!(same_value(doc.value(), &expected), "{:?}: {:?} vs {:?}", text, doc.value(), expected),
                Err(e) => prop_assert!(matches!(e.kind(), ErrorKind::DuplicateKey { .. }), "{:#}\n{:?}", e, text),
            }
        }
    }
}

proptest! {
    #[test]
    fn reads_number_literals_like_serde_json(text in "-?(0|[1-9][0-9]{0,21})(\\.[0-9]{1,17})?([eE][+-]?[0-9]{1,3})?") {
        let ours = Document::parse("n.json", text.as_str()).map(Document::into_value);
        match serde_json::from_str::<Value>(&text) {
            Ok(expected) => {
                let ours = ours.map_err(|e| TestCaseError::fail(format!("{e:#}")))?;
                prop_assert_eq!(ours.is_u64(), expected.is_u64());
                prop_assert_eq!(ours.is_i64(), expected.is_i64());
                match (ours.as_f64(), expected.as_f64()) {
                    // serde_json without its `float_roundtrip` feature may be an ulp or so
                    // off; ours is the correctly rounded value that feature would give.
                    (Some(a), Some(b)) if ours.is_f64() => {
                        prop_assert!(a == b || ((a - b) / b).abs() < 1e-15, "{} vs {} for {}", a, b, text);
                    }
                    _ => prop_assert_eq!(ours, expected),
                }
            }
            Err(_) => prop_assert!(ours.is_err(), "{}", text),
        }
    }

    #[test]
    fn reads_string_literals_like_serde_json(parts in prop::collection::vec(prop::sample::select(&[
        "a", " ", "é", "😀", "\\n", "\\\"", "\\\\", "\\/", "\\b", "\\f", "\\r", "\\t", "\\u0041", "\\u00E9",
        "\\ud83d\\ude00", "\\ud83d", "\\ude00", "\\u12", "\\x", "/*", "//", "\t",
    ][..]), 0..12)) {
        let text = format!("\"{}\"", parts.concat());
        let ours = Document::parse("s.json", text.as_str()).map(Document::into_value);
        match serde_json::from_str::<Value>(&text) {
            Ok(expected) => prop_assert_eq!(ours.ok(), Some(expected)),
            Err(_) => prop_assert!(ours.is_err(), "{}", text),
        }
    }
}

/// Equal values, floats within one unit in the last place: serde_json's default float parser
/// is not correctly rounded (`12.5e-30` gives 1.2500000000000001e-29), ours (std's) is.
fn same_value(ours: &Value, theirs: &Value) -> bool {
    match (ours, theirs) {
        (Value::Number(a), Value::Number(b)) if a.is_f64() || b.is_f64() => {
            match (a.as_f64(), b.as_f64()) {
                (Some(x), Some(y)) => x == y || x.to_bits().abs_diff(y.to_bits()) <= 1,
                _ => false,
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same_value(x, y))
        }
        (Value::Object(a), Value::Object(b)) => {
            a.len() == b.len()
                && a.iter()
                    .all(|(k, v)| b.get(k).is_some_and(|w| same_value(v, w)))
        }
        _ => ours == theirs,
    }
}

/// Adds `new` to every array and a fresh member to every object of `value`, one at a time,
/// through the text edits, and checks each result against the same change made to the value.
fn check_edits(text: &str, value: &Value, new: &Value) -> Result<(), TestCaseError> {
    let doc =
        Document::parse("gen.json", text).map_err(|e| TestCaseError::fail(format!("{e:#}")))?;
    let mut all = Vec::new();
    paths(value, JsonPath::root(), &mut all);
    for (path, sub) in all {
        let (edited, expected_sub) = match &sub {
            Value::Array(items) => {
                let mut items = items.clone();
                items.push(new.clone());
                (doc.with_array_element(&path, new), Value::Array(items))
            }
            Value::Object(members) => {
                let key = (0..)
                    .map(|i| format!("k{i}"))
                    .find(|k| !members.contains_key(k))
                    .unwrap_or_default();
                let mut members = members.clone();
                members.insert(key.clone(), new.clone());
                (doc.with_member(&path, &key, new), Value::Object(members))
            }
            _ => continue,
        };
        let edited = edited.map_err(|e| TestCaseError::fail(format!("{e:#}\n{text}")))?;
        let again = Document::parse("gen.json", edited.as_str())
            .map_err(|e| TestCaseError::fail(format!("{e:#}\n{edited}")))?;
        let mut expected = value.clone();
        if let Some(slot) = pointer_mut(&mut expected, &path) {
            *slot = expected_sub;
        }
        prop_assert_eq!(
            again.value(),
            &expected,
            "{} at {} gave\n{}",
            text,
            path,
            edited
        );
    }
    Ok(())
}

fn pointer_mut<'a>(value: &'a mut Value, path: &JsonPath) -> Option<&'a mut Value> {
    path.segments()
        .iter()
        .try_fold(value, |v, segment| match segment {
            crate::Segment::Key(k) => v.as_object_mut()?.get_mut(k),
            crate::Segment::Index(i) => v.as_array_mut()?.get_mut(*i),
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn edits_add_exactly_the_new_value_whatever_the_layout(
        value in arb_value(),
        new in arb_value(),
        choices in prop::collection::vec(any::<u8>(), 0..512),
        pretty in any::<bool>(),
    ) {
        let mut text = String::new();
        if pretty {
            text = serde_json::to_string_pretty(&value).unwrap_or_default();
        } else {
            let mut choices = choices.into_iter().cycle();
            write_with_trivia(&value, &mut choices, &mut text);
        }
        check_edits(&text, &value, &new)?;
    }
}
