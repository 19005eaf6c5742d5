//! Any text given to the loader yields a tree or errors, never a panic or a hang.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mecha10_behavior_runtime::{register_builtin_actions, BehaviorLoader, NodeRegistry};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    // Subtrees resolve inside an empty directory, so the fuzzer cannot reach real files.
    let loader = BehaviorLoader::new(registry).behaviors_dir("/nonexistent-mecha10-fuzz");
    if let Err(error) = loader.load_from_str("fuzz.json", text) {
        // Rendering walks every error's location and snippet: it must not panic either.
        let _ = error.to_string();
    }
});
