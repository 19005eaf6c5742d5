//! The Rust source that links custom node crates into a binary.
//!
//! `#[derive(Node)]` registers each node with `mecha10_core`'s registry, so a binary needs no
//! knowledge of a node's symbols or types: only that its crate is linked. An unused
//! dependency is not linked, hence one `extern crate` per crate; the crates' names are listed
//! too, so that the binary takes its nodes from those crates only (not, say, the framework's
//! own, which register the same way).

use std::fmt::Write as _;

/// The name of the constant [`link_source`] defines: the linked crates' names.
pub const LINKED_CRATES: &str = "LINKED_CRATES";

/// `extern crate` for each of `libs` (library crate names), and
/// `pub const LINKED_CRATES: &[&str]` naming them.
pub fn link_source<S: AsRef<str>>(libs: &[S]) -> String {
    let mut out = String::new();
    for lib in libs {
        let _ = writeln!(out, "extern crate {};", lib.as_ref());
    }
    let _ = write!(
        out,
        "\n/// The crates linked for their nodes; the binary runs the nodes they register.\n\
         pub const {LINKED_CRATES}: &[&str] = &["
    );
    for (i, lib) in libs.iter().enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        let _ = write!(out, "{sep}{:?}", lib.as_ref());
    }
    out.push_str("];\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_crate_is_linked_and_named() {
        assert_eq!(
            link_source(&["a_node", "b_node"]),
            "extern crate a_node;\nextern crate b_node;\n\n\
             /// The crates linked for their nodes; the binary runs the nodes they register.\n\
             pub const LINKED_CRATES: &[&str] = &[\"a_node\", \"b_node\"];\n"
        );
        assert!(link_source::<&str>(&[]).ends_with("pub const LINKED_CRATES: &[&str] = &[];\n"));
    }
}
