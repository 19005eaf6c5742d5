//! The malformed-behavior corpus: every `tests/malformed/<case>.json` must fail to load
//! with exactly the message in `<case>.expected` (what a user sees: each error's headline
//! `file:line:col: json.path: message`, the offending line with a caret, and the hint).
//!
//! Regenerate the expectations after a deliberate wording change with
//! `MECHA10_BLESS=1 cargo test -p mecha10-behavior-runtime --test malformed`, then read
//! the diff.

use std::path::{Path, PathBuf};

use mecha10_behavior_runtime::{
    register_builtin_actions, validate_file, BehaviorLoader, NodeRegistry,
};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/malformed")
}

fn registry() -> NodeRegistry {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    registry
}

fn cases() -> Vec<PathBuf> {
    let mut cases: Vec<PathBuf> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    cases.sort();
    cases
}

/// The error text with the corpus directory taken out of file names.
fn message_for(case: &Path) -> String {
    let loader = BehaviorLoader::new(registry());
    let error = match loader.load_tree_from_file(case) {
        Ok(_) => return "loaded without error".to_owned(),
        Err(e) => e,
    };
    let dir = format!("{}/", corpus().display());
    format!("{error}\n").replace(&dir, "")
}

#[test]
fn every_malformed_behavior_fails_with_its_expected_message() {
    let cases = cases();
    assert!(
        cases.len() >= 30,
        "the corpus has only {} cases",
        cases.len()
    );
    let bless = std::env::var_os("MECHA10_BLESS").is_some();
    let mut mismatches = Vec::new();
    for case in &cases {
        let actual = message_for(case);
        let expected_path = case.with_extension("expected");
        if bless {
            std::fs::write(&expected_path, &actual).unwrap();
            continue;
        }
        let expected = std::fs::read_to_string(&expected_path)
            .unwrap_or_else(|_| panic!("{} has no .expected file", case.display()));
        if actual != expected {
            mismatches.push(format!(
                "--- {}\nexpected:\n{expected}\nactual:\n{actual}",
                case.file_name().unwrap().to_string_lossy()
            ));
        }
    }
    assert!(
        mismatches.is_empty(),
        "{} mismatches:\n{}",
        mismatches.len(),
        mismatches.join("\n")
    );
}

#[test]
fn validate_file_reports_every_mistake_of_a_file_not_just_the_first() {
    let errors = validate_file(corpus().join("many_errors_at_once.json"), &registry());
    let paths: Vec<String> = errors
        .iter()
        .map(|e| e.path().map(|p| p.to_string()).unwrap_or_default())
        .collect();
    assert_eq!(
        paths,
        [
            "root.children[0].config.duration_secs",
            "root.children[1].type",
            "root.children[2].config.speed",
            "root.children[3].policy.require_n",
        ]
    );
    for e in &errors {
        assert!(e.line_column().is_some(), "{e}");
    }
}

#[test]
fn subtree_files_of_the_corpus_that_are_valid_load() {
    let loader = BehaviorLoader::new(registry());
    assert!(loader
        .validate_file(corpus().join("subtrees/avoid_obstacles.json"))
        .is_empty());
}
