//! Changing `mecha10.json` for the user (`mecha10 add`): edits of the file's text, through
//! the same [`Project`] and [`Document`] that `dev` and `build` read it with, so comments and
//! layout survive and the result is checked by the same rules before it is written.

use std::path::Path;

use mecha10_jsonc::{Document, JsonPath};
use serde_json::Value;

use crate::error::{Error, Result};
use crate::project::Project;
use mecha10_project::{CustomNode, PROJECT_FILE};

/// What adding a node to the project file did, or found already done.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FileEdit {
    /// The file's new text, when it changed.
    pub text: Option<String>,
    /// One line per change, e.g. ``added `@mecha10/camera` to mode `dev` ``.
    pub changed: Vec<String>,
    /// One line per thing that was already so.
    pub unchanged: Vec<String>,
}

impl Project {
    /// `mecha10.json` with framework node `node` (`@mecha10/<name>`) listed in
    /// `nodes.framework` and in each of `modes`. Modes must exist; nothing already there is
    /// added twice. The new text is read back as a project before it is returned.
    pub fn with_framework_node(&self, node: &str, modes: &[String]) -> Result<FileEdit> {
        self.with_node(NodeList::Framework, node.into(), node, modes)
    }

    /// `mecha10.json` with custom node `node` listed in `nodes.custom` (enabled) and in each
    /// of `modes` (`mecha10 new node`). Modes must exist; a node of that name already in
    /// `nodes.custom` is left as it is. The new text is read back as a project before it is
    /// returned.
    pub fn with_custom_node(&self, node: &CustomNode, modes: &[String]) -> Result<FileEdit> {
        let entry = serde_json::json!({
            "name": node.name,
            "path": node.path.to_string_lossy(),
            "enabled": node.enabled,
        });
        self.with_node(NodeList::Custom, entry, &node.name, modes)
    }

    /// Lists `entry` (called `name`) under `nodes.<list>` and `name` in each of `modes`.
    fn with_node(
        &self,
        list: NodeList,
        entry: Value,
        name: &str,
        modes: &[String],
    ) -> Result<FileEdit> {
        for mode in modes {
            if !self.config.lifecycle.modes.contains_key(mode) {
                return Err(Error::Plan {
                    message: format!("no mode `{mode}` in {PROJECT_FILE}"),
                    hint: Some(self.modes_hint(mode)),
                });
            }
        }
        let mut edit = FileEdit::default();
        let mut document = self.document.clone();
        let nodes = JsonPath::root().key("nodes");
        let key = list.key();
        let registry = nodes.clone().key(key);
        let text = match (document.get(&nodes), document.get(&registry)) {
            (None, _) => Some(document.with_member(
                &JsonPath::root(),
                "nodes",
                &serde_json::json!({ key: [entry] }),
            )?),
            (Some(_), None) => {
                Some(document.with_member(&nodes, key, &Value::from(vec![entry]))?)
            }
            (Some(_), Some(items)) if list.lists(items, name) => None,
            (Some(_), Some(_)) => Some(document.with_array_element(&registry, &entry)?),
        };
        record(
            &mut document,
            &mut edit,
            text,
            format!("`{name}` in `nodes.{key}`"),
        )?;
        for mode in modes {
            let mode_path = JsonPath::root().key("lifecycle").key("modes").key(mode);
            let mode_nodes = mode_path.clone().key("nodes");
            let text = match document.get(&mode_nodes) {
                None => {
                    Some(document.with_member(&mode_path, "nodes", &Value::from(vec![name]))?)
                }
                Some(l) if contains(l, name) => None,
                Some(_) => Some(document.with_array_element(&mode_nodes, &name.into())?),
            };
            record(
                &mut document,
                &mut edit,
                text,
                format!("`{name}` in mode `{mode}`"),
            )?;
        }
        if edit.text.is_some() {
            // The same rules `dev` and `build` apply, on the text about to be written.
            Project::from_document(&self.root, document)?;
        }
        Ok(edit)
    }

    /// Writes `text` as this project's `mecha10.json`, replacing it atomically (a crash
    /// mid-write leaves the old file, never half a file).
    pub fn write_project_file(&self, text: &str) -> Result<()> {
        write_atomically(&self.root.join(PROJECT_FILE), text)
    }
}

/// The two lists of `nodes`: framework nodes by name, custom nodes as `{name, path, enabled}`.
#[derive(Debug, Clone, Copy)]
enum NodeList {
    Framework,
    Custom,
}

impl NodeList {
    fn key(self) -> &'static str {
        match self {
            NodeList::Framework => "framework",
            NodeList::Custom => "custom",
        }
    }

    /// Whether `items` lists the node `name` already.
    fn lists(self, items: &Value, name: &str) -> bool {
        match self {
            NodeList::Framework => contains(items, name),
            NodeList::Custom => items.as_array().is_some_and(|items| {
                items
                    .iter()
                    .any(|v| v.get("name").and_then(Value::as_str) == Some(name))
            }),
        }
    }
}

fn contains(list: &Value, node: &str) -> bool {
    list.as_array()
        .is_some_and(|items| items.iter().any(|v| v.as_str() == Some(node)))
}

fn record(
    document: &mut Document,
    edit: &mut FileEdit,
    text: Option<String>,
    what: String,
) -> Result<()> {
    match text {
        Some(text) => {
            *document = Document::parse(document.name().to_string(), text.as_str())?;
            edit.changed.push(format!("added {what}"));
            edit.text = Some(text);
        }
        None => edit.unchanged.push(format!("{what} already")),
    }
    Ok(())
}

/// Writes `text` to `path` through a temporary file beside it and a rename.
pub fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let io = |context: String| move |source| Error::Io { context, source };
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io(format!("cannot create {}", dir.display())))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temp = dir.join(format!(".{name}.mecha10-tmp"));
    std::fs::write(&temp, text).map_err(io(format!("cannot write {}", temp.display())))?;
    std::fs::rename(&temp, path).map_err(io(format!("cannot replace {}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"{
  // my robot
  "name": "robot",
  "lifecycle": {
    "modes": {
      "dev": { "nodes": ["@mecha10/speaker"] }, // the usual
      "bare": {}
    },
    "default_mode": "dev"
  }
}
"#;

    fn project(text: &str) -> (tempfile::TempDir, Project) {
        let dir = tempfile::tempdir().expect("temp dir");
        std::fs::write(dir.path().join(PROJECT_FILE), text).expect("write");
        let project = Project::load(dir.path()).expect("loads");
        (dir, project)
    }

    #[test]
    fn adds_to_the_registry_and_the_modes_keeping_comments() {
        let (_dir, p) = project(FILE);
        let modes = ["dev".to_string(), "bare".to_string()];
        let edit = p.with_framework_node("@mecha10/camera", &modes).unwrap();
        let text = edit.text.expect("changed");
        assert!(
            text.contains("// my robot") && text.contains("// the usual"),
            "{text}"
        );
        assert!(
            text.contains(
                r#""dev": { "nodes": ["@mecha10/speaker", "@mecha10/camera"] }, // the usual"#
            ),
            "{text}"
        );
        assert_eq!(edit.changed.len(), 3, "{:?}", edit.changed);
        let doc = Document::parse("m.json", text.as_str()).unwrap();
        assert_eq!(
            doc.get(&JsonPath::root().key("nodes")),
            Some(&serde_json::json!({"framework": ["@mecha10/camera"]}))
        );
        assert_eq!(
            doc.get(&JsonPath::root().key("lifecycle").key("modes").key("bare")),
            Some(&serde_json::json!({"nodes": ["@mecha10/camera"]}))
        );
    }

    #[test]
    fn adding_again_changes_nothing() {
        let (dir, p) = project(FILE);
        let modes = ["dev".to_string()];
        let text = p
            .with_framework_node("@mecha10/camera", &modes)
            .unwrap()
            .text
            .unwrap();
        p.write_project_file(&text).unwrap();
        let again = Project::load(dir.path()).unwrap();
        let edit = again
            .with_framework_node("@mecha10/camera", &modes)
            .unwrap();
        assert_eq!(edit.text, None);
        assert!(edit.changed.is_empty());
        assert_eq!(edit.unchanged.len(), 2);
    }

    fn scout() -> CustomNode {
        CustomNode {
            name: "scout".into(),
            path: "nodes/scout".into(),
            enabled: true,
        }
    }

    #[test]
    fn a_custom_node_goes_into_nodes_custom_and_the_modes_keeping_comments() {
        let text = FILE.replace(
            "  \"lifecycle\"",
            "  \"nodes\": {\n    \"custom\": [] // ours\n  },\n  \"lifecycle\"",
        );
        let (dir, p) = project(&text);
        let edit = p.with_custom_node(&scout(), &["dev".to_string()]).unwrap();
        let text = edit.text.expect("changed");
        assert!(
            text.contains("// my robot") && text.contains("// ours"),
            "{text}"
        );
        assert_eq!(
            edit.changed,
            [
                "added `scout` in `nodes.custom`",
                "added `scout` in mode `dev`"
            ]
        );
        p.write_project_file(&text).unwrap();
        let again = Project::load(dir.path()).unwrap();
        assert_eq!(
            again.enabled_custom_nodes()[0].path,
            Path::new("nodes/scout")
        );
        assert_eq!(
            again.config.lifecycle.modes["dev"].nodes,
            ["@mecha10/speaker", "scout"]
        );
        // Listed once, however often it is asked for.
        let edit = again
            .with_custom_node(&scout(), &["dev".to_string()])
            .unwrap();
        assert_eq!(edit.text, None);
    }

    #[test]
    fn a_custom_node_makes_the_nodes_section_when_there_is_none() {
        let (_dir, p) = project(FILE);
        let edit = p.with_custom_node(&scout(), &[]).unwrap();
        let doc = Document::parse("m.json", edit.text.expect("changed").as_str()).unwrap();
        assert_eq!(
            doc.get(&JsonPath::root().key("nodes")),
            Some(&serde_json::json!({
                "custom": [{ "name": "scout", "path": "nodes/scout", "enabled": true }]
            }))
        );
        assert_eq!(edit.changed, ["added `scout` in `nodes.custom`"]);
    }

    #[test]
    fn an_unknown_mode_is_an_error_with_a_suggestion() {
        let (_dir, p) = project(FILE);
        let err = p
            .with_framework_node("@mecha10/camera", &["deb".to_string()])
            .unwrap_err();
        match err {
            Error::Plan { message, hint } => {
                assert_eq!(message, "no mode `deb` in mecha10.json");
                assert_eq!(hint.as_deref(), Some("did you mean `dev`?"));
            }
            other => panic!("{other}"),
        }
    }
}
