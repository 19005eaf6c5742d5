//! Any text must parse or fail with a located error, never panic. Whatever parses must
//! deserialize back to the same value, and deserializing it into typed configs, at every
//! path it has, must succeed or fail with an error whose headline and caret snippet render
//! without panicking. Errors at byte ranges the input chooses (which may fall inside a
//! multi-byte character, or past the end) must render too.
#![no_main]

use std::collections::BTreeMap;

use libfuzzer_sys::fuzz_target;
use mecha10_jsonc::{Document, Error, JsonPath, Segment};
use serde::Deserialize;

/// Shaped like a node's config file: environment sections, rates, topics, a mode.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct NodeConfig {
    dev: Section,
    #[serde(default)]
    production: Option<Section>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct Section {
    interval_secs: f64,
    #[serde(default)]
    tick_rate_hz: Option<u32>,
    #[serde(default)]
    topics: Vec<String>,
    #[serde(default)]
    mode: Option<Mode>,
    #[serde(default)]
    limits: BTreeMap<String, i8>,
    #[serde(default)]
    origin: Option<(f32, f32, f32)>,
    #[serde(default)]
    separator: Option<char>,
}

#[derive(Deserialize, Debug)]
#[serde(rename_all = "snake_case")]
#[allow(dead_code)]
enum Mode {
    Idle,
    Follow(String),
    Waypoints(f64, f64),
    Patrol { loops: u16, speed: f64 },
}

#[derive(Deserialize, Debug)]
#[serde(tag = "type", rename_all = "snake_case")]
#[allow(dead_code)]
enum Tagged {
    Move { linear: f64, angular: f64 },
    Stop,
}

/// Renders `error` both ways; neither may panic, and the headline starts the rendering.
fn check_error(error: &Error) {
    let headline = error.to_string();
    let rendered = format!("{error:#}");
    assert!(
        rendered.starts_with(&headline),
        "{rendered:?} does not start with {headline:?}"
    );
    assert_eq!(rendered, error.render());
    let _ = error.message();
}

fn try_type<T: serde::de::DeserializeOwned>(doc: &Document, path: &JsonPath) {
    if let Err(error) = doc.deserialize_at::<T>(path) {
        check_error(&error);
    }
}

/// Every path in `value`, up to `limit` of them, depth first.
fn paths(value: &serde_json::Value, path: JsonPath, out: &mut Vec<JsonPath>, limit: usize) {
    if out.len() >= limit {
        return;
    }
    out.push(path.clone());
    match value {
        serde_json::Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                paths(item, path.clone().index(i), out, limit);
            }
        }
        serde_json::Value::Object(members) => {
            for (key, member) in members {
                paths(member, path.clone().key(key.as_str()), out, limit);
            }
        }
        _ => {}
    }
}

fuzz_target!(|data: &[u8]| {
    // Lossy decoding turns every input into some UTF-8 text, so no run is wasted.
    let text = String::from_utf8_lossy(data);
    let doc = match Document::parse("fuzz.json", text.as_ref()) {
        Ok(doc) => doc,
        Err(error) => {
            check_error(&error);
            return;
        }
    };
    let value: serde_json::Value = match doc.deserialize() {
        Ok(value) => value,
        Err(e) => panic!("parsed but did not deserialize: {e:#}"),
    };
    assert_eq!(&value, doc.value());

    let mut all = Vec::new();
    paths(doc.value(), JsonPath::root(), &mut all, 64);
    for path in &all {
        let span = doc.span(path).expect("every value has a span");
        assert!(span.value.start <= span.value.end && span.value.end <= doc.text().len());
        let _ = doc.location(path);
        try_type::<NodeConfig>(&doc, path);
        try_type::<Section>(&doc, path);
        try_type::<Mode>(&doc, path);
        try_type::<Tagged>(&doc, path);
        check_error(&Error::at(&doc, path, "fuzz rule", Some("hint".into())));
        check_error(&Error::at_key(&doc, path, "fuzz rule", None));
    }
    // A path that leads nowhere is reported at its deepest existing ancestor.
    if let Some(last) = all.last() {
        let missing = last.clone().key("\u{e9}missing").index(3);
        try_type::<u8>(&doc, &missing);
        let mut parent = last.clone();
        parent.push(Segment::Index(usize::MAX));
        check_error(&Error::at(&doc, &parent, "fuzz rule", None));
    }

    // Ranges from the input's first bytes, anywhere in (or past) the text.
    let len = doc.text().len();
    let at = |i: usize| data.get(i).map_or(0, |&b| usize::from(b)) * (len + 2) / 255;
    for (start, end) in [
        (at(0), at(1)),
        (at(1), at(0)),
        (len, len + 7),
        (at(2), at(2) + 1),
    ] {
        check_error(&Error::at_range(&doc, None, start..end, "fuzz range", None));
        let _ = doc.line_column(start);
    }
});
