//! Any text given to the loader yields a tree or errors, never a panic or a hang; every
//! error renders (headline, source line and caret); a loaded tree can be outlined and
//! snapshotted; and the shape `parse_behavior` reads serializes to text that parses back
//! to the same shape.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mecha10_behavior_runtime::{
    parse_behavior, register_builtin_actions, BehaviorLoader, LoadError, NodeRegistry,
};

fn check_errors(error: &LoadError) {
    // Rendering walks every error's location and snippet: it must not panic either.
    let _ = error.to_string();
    for e in error.errors() {
        let headline = e.to_string();
        let rendered = format!("{e:#}");
        assert!(
            rendered.starts_with(&headline),
            "{rendered:?} does not start with {headline:?}"
        );
    }
}

fuzz_target!(|data: &[u8]| {
    // Lossy decoding turns every input into some UTF-8 text, so no run is wasted.
    let text = String::from_utf8_lossy(data);
    let text = text.as_ref();
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    // Subtrees resolve inside an empty directory, so the fuzzer cannot reach real files.
    let loader = BehaviorLoader::new(registry).behaviors_dir("/nonexistent-mecha10-fuzz");
    match loader.load_tree_from_str("fuzz.json", text) {
        Ok(tree) => {
            let _ = tree.outline();
            let snapshot = tree.snapshot();
            assert_eq!(snapshot.nodes.len(), tree.node_count());
        }
        Err(error) => check_errors(&error),
    }
    match parse_behavior("fuzz.json", text) {
        Ok(spec) => {
            let written = serde_json::to_string_pretty(&spec).expect("a spec serializes");
            match parse_behavior("written.json", &written) {
                Ok(again) => assert_eq!(spec, again, "written as {written}"),
                Err(e) => panic!("the written spec does not parse back: {e}\n{written}"),
            }
        }
        Err(error) => check_errors(&error),
    }
});
