//! The project's `Cargo.toml` with a node crate added to its workspace: in `members`, and in
//! `default-members` when the manifest has a root `[package]`, since a plain `cargo build`
//! there then builds only the default members (the root package alone when they are not
//! given). Edited with `toml_edit`, so the user's comments and layout stay.

use toml_edit::{Array, DocumentMut, Item, Table, Value};

/// What adding a crate to the workspace did.
#[derive(Debug, Default, PartialEq, Eq)]
pub(super) struct ManifestEdit {
    /// The manifest's new text, when it changed.
    pub(super) text: Option<String>,
    /// One line per change, e.g. ``added `nodes/scout` to `[workspace] members` ``.
    pub(super) changed: Vec<String>,
}

/// `manifest` (the text of the project's `Cargo.toml`) with `member` (`nodes/<name>`) in its
/// workspace. Err is why the manifest cannot take it.
pub(super) fn with_member(manifest: &str, member: &str) -> Result<ManifestEdit, String> {
    let mut doc: DocumentMut = manifest
        .parse()
        .map_err(|e| format!("it is not valid TOML: {e}"))?;
    let root_package = doc.get("package").is_some_and(Item::is_table);
    let workspace = doc
        .entry("workspace")
        .or_insert_with(|| Item::Table(Table::new()))
        .as_table_mut()
        .ok_or("its `workspace` is not a table")?;
    let mut changed = Vec::new();
    let members = array(workspace, "members")?;
    let listed: Vec<String> = strings(members);
    if !listed.iter().any(|m| covers(m, member)) {
        push(members, member);
        changed.push(format!("added `{member}` to `[workspace] members`"));
    }
    // A virtual manifest builds every member already; one with a root package only the
    // default members, so the node goes there too (and the root package stays in).
    if root_package || workspace.contains_key("default-members") {
        let seeded = !workspace.contains_key("default-members");
        let defaults = array(workspace, "default-members")?;
        if seeded {
            push(defaults, ".");
            // Members a glob names are left to the user: cargo takes default members as paths.
            for m in listed.iter().filter(|m| !m.contains('*')) {
                push(defaults, m);
            }
        }
        if !strings(defaults).iter().any(|m| same_path(m, member)) {
            push(defaults, member);
            changed.push(format!(
                "added `{member}` to `[workspace] default-members` (what `cargo build` builds)"
            ));
        }
    }
    Ok(ManifestEdit {
        text: (!changed.is_empty()).then(|| doc.to_string()),
        changed,
    })
}

/// The array `key` of `table`, made empty when it is not there.
fn array<'t>(table: &'t mut Table, key: &str) -> Result<&'t mut Array, String> {
    table
        .entry(key)
        .or_insert_with(|| Item::Value(Value::Array(Array::new())))
        .as_array_mut()
        .ok_or_else(|| format!("its `[workspace] {key}` is not a list"))
}

fn strings(array: &Array) -> Vec<String> {
    array
        .iter()
        .filter_map(|v| v.as_str().map(str::to_string))
        .collect()
}

/// Appends `text`, laid out like the elements before it: on a line of its own in a list
/// written one item per line (what followed the last element, a comment say, stays with it),
/// after a space otherwise.
fn push(array: &mut Array, text: &str) {
    let trailing_comma = array.trailing_comma();
    let trailing = raw(array.trailing());
    let Some(last) = array.iter_mut().last() else {
        array.push(text);
        return;
    };
    let before = last.decor().prefix().map(raw).unwrap_or_default();
    let Some((_, indent)) = before.rsplit_once('\n') else {
        let mut value = Value::from(text);
        value.decor_mut().set_prefix(" ");
        array.push_formatted(value);
        return;
    };
    let indent = if indent.trim().is_empty() { indent } else { "" }.to_string();
    let after_last = if trailing_comma {
        trailing
    } else {
        let suffix = last.decor().suffix().map(raw).unwrap_or_default();
        last.decor_mut().set_suffix("");
        suffix
    };
    let (kept, closing) = match after_last.rsplit_once('\n') {
        Some((kept, closing)) => (format!("{kept}\n"), format!("\n{closing}")),
        None => (format!("{after_last}\n"), "\n".to_string()),
    };
    let mut value = Value::from(text);
    value.decor_mut().set_prefix(format!("{kept}{indent}"));
    if trailing_comma {
        array.set_trailing(closing);
    } else {
        value.decor_mut().set_suffix(closing);
    }
    array.push_formatted(value);
}

fn raw(text: &toml_edit::RawString) -> String {
    text.as_str().unwrap_or_default().to_string()
}

/// Whether workspace member entry `entry` names `member`: the same path, or a `dir/*` glob
/// over its directory.
fn covers(entry: &str, member: &str) -> bool {
    if same_path(entry, member) {
        return true;
    }
    let (Some(dir), Some((parent, _))) = (entry.strip_suffix("/*"), member.rsplit_once('/')) else {
        return false;
    };
    same_path(dir, parent)
}

fn same_path(a: &str, b: &str) -> bool {
    let clean = |p: &str| p.trim_start_matches("./").trim_end_matches('/').to_string();
    clean(a) == clean(b)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// The project's Cargo.toml as `mecha10 init` writes it.
    fn template() -> String {
        include_str!("../../../../templates/project/Cargo.toml")
            .replace("{{project_name}}", "robot")
            .replace(
                "{{patch_table}}",
                &mecha10_runtime::patch_table(Path::new("/fw")),
            )
            .replace(
                "{{profiles}}",
                &mecha10_runtime::profile_tables(
                    Path::new(env!("CARGO_MANIFEST_DIR"))
                        .join("../..")
                        .as_path(),
                ),
            )
    }

    fn parsed(text: &str) -> toml_edit::DocumentMut {
        text.parse().expect("valid TOML")
    }

    fn list(doc: &toml_edit::DocumentMut, key: &str) -> Vec<String> {
        strings(doc["workspace"][key].as_array().expect("a list"))
    }

    #[test]
    fn the_template_gains_the_node_in_both_lists_and_keeps_its_comments() {
        let template = template();
        let edit = with_member(&template, "nodes/scout").unwrap();
        let text = edit.text.expect("changed");
        for line in template.lines().filter(|l| l.starts_with('#')) {
            assert!(text.contains(line), "lost {line:?}:\n{text}");
        }
        let doc = parsed(&text);
        assert_eq!(list(&doc, "members"), ["nodes/scout"]);
        assert_eq!(list(&doc, "default-members"), [".", "nodes/scout"]);
        assert_eq!(text.matches("[workspace]").count(), 1, "{text}");
        assert_eq!(edit.changed.len(), 2);
        // A second node goes after the first.
        let again = with_member(&text, "nodes/rover-arm").unwrap().text.unwrap();
        assert_eq!(
            list(&parsed(&again), "default-members"),
            [".", "nodes/scout", "nodes/rover-arm"]
        );
        assert!(again.contains("members = [\"nodes/scout\", \"nodes/rover-arm\"]"));
    }

    #[test]
    fn a_member_already_there_changes_nothing() {
        let text = with_member(&template(), "nodes/scout")
            .unwrap()
            .text
            .unwrap();
        assert_eq!(
            with_member(&text, "nodes/scout").unwrap(),
            ManifestEdit::default()
        );
        let globbed = "[workspace]\nmembers = [\"nodes/*\"]\n";
        assert_eq!(
            with_member(globbed, "nodes/scout").unwrap(),
            ManifestEdit::default(),
            "a virtual manifest whose glob covers the node"
        );
    }

    #[test]
    fn default_members_are_seeded_with_the_root_package_and_the_members_there() {
        let old = "[package]\nname = \"robot\"\n\n[workspace]\nmembers = [\n    \"nodes/a\", # first\n]\n";
        let text = with_member(old, "nodes/b").unwrap().text.unwrap();
        assert!(
            text.contains("members = [\n    \"nodes/a\", # first\n    \"nodes/b\",\n]"),
            "{text}"
        );
        assert_eq!(
            list(&parsed(&text), "default-members"),
            [".", "nodes/a", "nodes/b"]
        );
        let bare = "[workspace]\nmembers = [\n  \"nodes/a\"\n]\n";
        let text = with_member(bare, "nodes/b").unwrap().text.unwrap();
        assert!(
            text.contains("members = [\n  \"nodes/a\",\n  \"nodes/b\"\n]"),
            "{text}"
        );
        assert!(
            !text.contains("default-members"),
            "a virtual manifest builds every member: {text}"
        );
    }

    #[test]
    fn a_manifest_without_a_workspace_gets_one() {
        let text = with_member("[package]\nname = \"robot\"\n", "nodes/scout")
            .unwrap()
            .text
            .unwrap();
        let doc = parsed(&text);
        assert_eq!(list(&doc, "members"), ["nodes/scout"]);
        assert_eq!(list(&doc, "default-members"), [".", "nodes/scout"]);
        assert_eq!(doc["package"]["name"].as_str(), Some("robot"));
    }

    #[test]
    fn a_broken_manifest_is_refused_with_why() {
        assert!(with_member("[package\n", "nodes/scout")
            .unwrap_err()
            .starts_with("it is not valid TOML"));
        assert_eq!(
            with_member("[workspace]\nmembers = \"nodes/a\"\n", "nodes/scout").unwrap_err(),
            "its `[workspace] members` is not a list"
        );
    }
}
