//! The project's crates that register behavior actions, and the source that registers them.
//!
//! The README's "Creating Custom Executors" puts a project's own actions in a library crate
//! with a `pub fn register_custom_behaviors(registry: &mut NodeRegistry)` at its root, which
//! the custom executor calls. The executor is the only code that calls it at run time, but
//! `mecha10 build`, `check`, `behavior validate`, `topology` and `sim run` must know those
//! actions too. They find them here: every crate of the project's workspace (and every custom
//! node's crate) whose library root defines that function is linked into the node host, which
//! calls it (see [`actions_source`]) to check and run behavior files with the project's
//! actions beside the built-in ones.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::config::CustomNode;
use crate::error::Result;
use crate::node_crate::{parse_manifest, read_manifest};

/// The function a crate's library root defines to register its behavior actions, as the
/// README's "Creating Custom Executors" names it.
pub const REGISTER_ACTIONS_FN: &str = "register_custom_behaviors";

/// The name of the function [`actions_source`] defines.
pub const REGISTER_PROJECT_ACTIONS: &str = "register_project_actions";

/// A crate of the project that registers behavior actions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActionCrate {
    /// `[package] name`: what a manifest depends on.
    pub package: String,
    /// The library's crate name, the first part of the path to its function.
    pub lib_name: String,
    /// The crate's directory.
    pub dir: PathBuf,
}

/// The crates of the project in `root` that register behavior actions: the members of the
/// workspace in its `Cargo.toml` (a trailing `*` in a member's last component is expanded)
/// and the crates of `custom` nodes, whose library root (`[lib] path`, else `src/lib.rs`)
/// has `pub fn register_custom_behaviors`. Sorted by package; none when the project has no
/// `Cargo.toml`. A member that does not exist or has no library is skipped: cargo reports
/// those when it builds.
pub fn action_crates(root: &Path, custom: &[&CustomNode]) -> Result<Vec<ActionCrate>> {
    let mut dirs: BTreeSet<PathBuf> = BTreeSet::new();
    let manifest = root.join("Cargo.toml");
    if manifest.is_file() {
        let text = read_manifest(&manifest)?;
        let parsed = parse_manifest(&manifest, &text)?;
        let members = parsed
            .get("workspace")
            .and_then(|w| w.get("members"))
            .and_then(|m| m.as_array())
            .map(|m| m.iter().filter_map(|v| v.as_str()).collect::<Vec<_>>())
            .unwrap_or_default();
        for member in members {
            dirs.extend(expand_member(root, member));
        }
    }
    dirs.extend(custom.iter().map(|node| root.join(&node.path)));
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for dir in dirs {
        let canonical = dir.canonicalize().unwrap_or_else(|_| dir.clone());
        if !seen.insert(canonical) {
            continue;
        }
        if let Some(found) = read_action_crate(&dir)? {
            out.push(found);
        }
    }
    out.sort_by(|a, b| a.package.cmp(&b.package));
    out.dedup_by(|a, b| a.package == b.package);
    Ok(out)
}

/// The directories a workspace `members` entry names: itself, or for `dir/pre*` every
/// directory in `dir` whose name starts with `pre` and that holds a `Cargo.toml`.
fn expand_member(root: &Path, member: &str) -> Vec<PathBuf> {
    let path = Path::new(member);
    let last = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let Some(prefix) = last.strip_suffix('*') else {
        return vec![root.join(path)];
    };
    if prefix.contains(['*', '?', '[']) {
        return Vec::new();
    }
    let parent = root.join(path.parent().unwrap_or(Path::new("")));
    let Ok(entries) = std::fs::read_dir(&parent) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.join("Cargo.toml").is_file()
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
        })
        .collect();
    out.sort();
    out
}

/// The crate in `dir` if its library root defines the registration function.
fn read_action_crate(dir: &Path) -> Result<Option<ActionCrate>> {
    let manifest = dir.join("Cargo.toml");
    if !manifest.is_file() {
        return Ok(None);
    }
    let text = read_manifest(&manifest)?;
    let parsed = parse_manifest(&manifest, &text)?;
    let Some(package) = parsed
        .get("package")
        .and_then(|p| p.get("name"))
        .and_then(|n| n.as_str())
    else {
        return Ok(None);
    };
    let lib = parsed.get("lib");
    let lib_path = lib
        .and_then(|l| l.get("path"))
        .and_then(|p| p.as_str())
        .unwrap_or("src/lib.rs");
    let Ok(source) = std::fs::read_to_string(dir.join(lib_path)) else {
        return Ok(None);
    };
    if !defines_public_fn(&source, REGISTER_ACTIONS_FN) {
        return Ok(None);
    }
    let lib_name = lib
        .and_then(|l| l.get("name"))
        .and_then(|n| n.as_str())
        .map(String::from)
        .unwrap_or_else(|| package.replace('-', "_"));
    Ok(Some(ActionCrate {
        package: package.to_owned(),
        lib_name,
        dir: dir.to_owned(),
    }))
}

/// Whether `source` has `pub fn <name>(` outside comments and string literals: the
/// tokens `pub`, `fn`, `name`, `(` in a row, whatever the whitespace between them.
fn defines_public_fn(source: &str, name: &str) -> bool {
    let tokens = tokens(source);
    tokens
        .windows(4)
        .any(|w| w[0] == "pub" && w[1] == "fn" && w[2] == name && w[3] == "(")
}

/// Identifiers and single punctuation characters of Rust source, without comments and the
/// contents of string and character literals. Enough to find an item's signature; not a
/// lexer.
fn tokens(source: &str) -> Vec<&str> {
    let bytes = source.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                let mut depth = 1;
                i += 2;
                while i < bytes.len() && depth > 0 {
                    if bytes[i] == b'/' && bytes.get(i + 1) == Some(&b'*') {
                        depth += 1;
                        i += 2;
                    } else if bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/') {
                        depth -= 1;
                        i += 2;
                    } else {
                        i += 1;
                    }
                }
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
            }
            // A raw string, `r"..."` or `r#"..."#`: no escapes, ends at `"` and the hashes.
            b'r' if matches!(bytes.get(i + 1), Some(b'"' | b'#'))
                && !bytes[..i]
                    .last()
                    .is_some_and(|b| *b == b'_' || b.is_ascii_alphanumeric()) =>
            {
                let hashes = bytes[i + 1..].iter().take_while(|b| **b == b'#').count();
                if bytes.get(i + 1 + hashes) != Some(&b'"') {
                    out.push(&source[i..i + 1]);
                    i += 1;
                    continue;
                }
                let close: Vec<u8> = std::iter::once(b'"')
                    .chain(std::iter::repeat_n(b'#', hashes))
                    .collect();
                let body = i + 2 + hashes;
                i = bytes[body.min(bytes.len())..]
                    .windows(close.len())
                    .position(|w| w == close.as_slice())
                    .map_or(bytes.len(), |at| body + at + close.len());
            }
            // A character literal (`'"'`, `'\''`); a lifetime's `'` is punctuation.
            b'\'' => {
                let rest = &source[i + 1..];
                let mut chars = rest.char_indices();
                match chars.next() {
                    Some((_, '\\')) if rest.len() >= 2 => {
                        // The backslash and the escaped character, then up to the quote.
                        i += 3 + rest
                            .get(2..)
                            .and_then(|r| r.find('\''))
                            .map_or(rest.len(), |at| at + 1);
                    }
                    Some((_, c)) if rest[c.len_utf8()..].starts_with('\'') => {
                        i += 1 + c.len_utf8() + 1;
                    }
                    _ => {
                        out.push(&source[i..i + 1]);
                        i += 1;
                    }
                }
            }
            _ if c == b'_' || c.is_ascii_alphanumeric() => {
                let start = i;
                while i < bytes.len() && (bytes[i] == b'_' || bytes[i].is_ascii_alphanumeric()) {
                    i += 1;
                }
                out.push(&source[start..i]);
            }
            _ if c.is_ascii_whitespace() || !c.is_ascii() => i += 1,
            _ => {
                out.push(&source[i..i + 1]);
                i += 1;
            }
        }
    }
    out
}

/// `fn register_project_actions(registry: &mut NodeRegistry)`, calling each crate's
/// registration function in turn (`registry_type` is the path the generated code names the
/// registry by).
pub fn actions_source(crates: &[ActionCrate], registry_type: &str) -> String {
    let mut out = String::from(
        "\n/// Registers the behavior actions of the project's crates, in package order.\n",
    );
    let _ = writeln!(
        out,
        "pub fn {REGISTER_PROJECT_ACTIONS}(registry: &mut {registry_type}) {{"
    );
    if crates.is_empty() {
        out.push_str("    let _ = registry;\n");
    }
    for c in crates {
        let _ = writeln!(
            out,
            "    ::{}::{REGISTER_ACTIONS_FN}(registry);",
            c.lib_name
        );
    }
    out.push_str("}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }

    const SPEC_LIB: &str = r#"
use mecha10_behavior_runtime::{BoxedBehavior, NodeRegistry};
use serde_json::Value;
pub fn register_custom_behaviors(registry: &mut NodeRegistry) {
registry.register("my_custom_action", |config: Value| -> anyhow::Result<BoxedBehavior> {
Ok(Box::new(MyCustomActionNode::from_json(config)?))
});
}
"#;

    #[test]
    fn the_spec_crate_is_found_among_the_workspace_members() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(
            &root.join("Cargo.toml"),
            "[package]\nname = \"robot\"\n[workspace]\nmembers = [\n\"nodes/custom-behaviors\",\n\"nodes/my-behavior-executor\",\n]\n",
        );
        write(
            &root.join("nodes/custom-behaviors/Cargo.toml"),
            "[package]\nname = \"custom-behaviors\"\n",
        );
        write(&root.join("nodes/custom-behaviors/src/lib.rs"), SPEC_LIB);
        write(
            &root.join("nodes/my-behavior-executor/Cargo.toml"),
            "[package]\nname = \"my-behavior-executor\"\n",
        );
        write(
            &root.join("nodes/my-behavior-executor/src/lib.rs"),
            "// calls custom_behaviors::register_custom_behaviors(&mut registry);\n\
             fn f() { custom_behaviors::register_custom_behaviors(&mut r); }\n\
             const S: &str = \"pub fn register_custom_behaviors(\";\n",
        );
        let found = action_crates(root, &[]).unwrap();
        assert_eq!(
            found,
            vec![ActionCrate {
                package: "custom-behaviors".into(),
                lib_name: "custom_behaviors".into(),
                dir: root.join("nodes/custom-behaviors"),
            }]
        );
    }

    #[test]
    fn globs_custom_nodes_and_lib_names_are_followed() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        write(
            &root.join("Cargo.toml"),
            "[workspace]\nmembers = [\"nodes/*\", \"missing\"]\n",
        );
        write(
            &root.join("nodes/a/Cargo.toml"),
            "[package]\nname = \"a-pkg\"\n[lib]\nname = \"a_lib\"\npath = \"lib.rs\"\n",
        );
        write(
            &root.join("nodes/a/lib.rs"),
            "pub  fn\n  register_custom_behaviors (r: &mut NodeRegistry) {}",
        );
        write(
            &root.join("elsewhere/b/Cargo.toml"),
            "[package]\nname = \"b\"\n",
        );
        write(
            &root.join("elsewhere/b/src/lib.rs"),
            "pub fn register_custom_behaviors(r: &mut NodeRegistry) {}",
        );
        write(
            &root.join("nodes/c/Cargo.toml"),
            "[package]\nname = \"c\"\n",
        );
        write(
            &root.join("nodes/c/src/lib.rs"),
            "/* pub fn register_custom_behaviors( */ fn register_custom_behaviors() {}",
        );
        let b = CustomNode {
            name: "b".into(),
            path: "elsewhere/b".into(),
            enabled: true,
        };
        let found: Vec<_> = action_crates(root, &[&b])
            .unwrap()
            .into_iter()
            .map(|c| c.lib_name)
            .collect();
        assert_eq!(found, ["a_lib", "b"]);
    }

    #[test]
    fn literals_and_comments_neither_hide_nor_fake_the_function() {
        let name = REGISTER_ACTIONS_FN;
        let found = |src: &str| defines_public_fn(src, name);
        assert!(found("const Q: char = '\"'; fn f<'a>(x: &'a str) {}\npub fn register_custom_behaviors(r: &mut R) {}"));
        assert!(found("const E: char = '\\''; const B: char = '\\\\';\npub fn register_custom_behaviors(r: &mut R) {}"));
        assert!(found(
            "const S: &str = r#\"pub fn x(\"#; pub fn register_custom_behaviors(r: &mut R) {}"
        ));
        assert!(!found(
            "const S: &str = r#\" \" pub fn register_custom_behaviors( \"#;"
        ));
        assert!(!found("/* /* */ pub fn register_custom_behaviors( */"));
        assert!(!found("pub fn register_custom_behaviors_too(r: &mut R) {}"));
        assert!(!found("'"));
    }

    #[test]
    fn no_cargo_toml_means_no_action_crates() {
        let dir = tempfile::tempdir().unwrap();
        assert!(action_crates(dir.path(), &[]).unwrap().is_empty());
    }

    #[test]
    fn the_generated_function_calls_each_crate_in_turn() {
        let crates = [ActionCrate {
            package: "custom-behaviors".into(),
            lib_name: "custom_behaviors".into(),
            dir: PathBuf::from("/p"),
        }];
        let source = actions_source(&crates, "::mecha10_behavior_runtime::NodeRegistry");
        assert!(source.contains(
            "pub fn register_project_actions(registry: &mut ::mecha10_behavior_runtime::NodeRegistry) {\n    ::custom_behaviors::register_custom_behaviors(registry);\n}\n"
        ));
        assert!(actions_source(&[], "R").contains("let _ = registry;"));
    }
}
