//! Any text must parse or fail with a located error, never panic; and whatever parses
//! must deserialize back to the same value through the path-tracking deserializer.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mecha10_jsonc::Document;

fuzz_target!(|data: &[u8]| {
    // Lossy decoding turns every input into some UTF-8 text, so no run is wasted.
    let text = String::from_utf8_lossy(data);
    match Document::parse("fuzz.json", text.as_ref()) {
        Ok(doc) => {
            let value: serde_json::Value = match doc.deserialize() {
                Ok(value) => value,
                Err(e) => panic!("parsed but did not deserialize: {e:#}"),
            };
            assert_eq!(&value, doc.value());
        }
        Err(e) => {
            let _ = e.render();
        }
    }
});
