//! `#[derive(Node)]`'s compile errors, pinned: each case in `ui/` must fail to compile with
//! exactly the `.stderr` beside it. After changing a message, rerun with
//! `TRYBUILD=overwrite cargo test -p mecha10-macros --test derive_errors` and read the diff.
//!
//! The cases compile against `mecha10-core` in `target/tests/trybuild`, a build of its own:
//! the first run compiles `mecha10-core`'s dependencies there once.

#[test]
fn derive_node_errors_point_at_the_mistake() {
    let cases = trybuild::TestCases::new();
    cases.compile_fail("tests/ui/*.rs");
}
