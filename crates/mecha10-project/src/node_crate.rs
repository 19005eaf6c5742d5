//! A custom node's crate as cargo knows it: its package and library names.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::config::CustomNode;
use crate::error::{Error, Result};

/// A custom node's crate, read from its `Cargo.toml`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeCrate {
    /// The node, as `mecha10.json` names it.
    pub node: String,
    /// `[package] name`: what a manifest depends on.
    pub package: String,
    /// The library's crate name (`[lib] name`, else the package's with `_` for `-`): what
    /// code links with `extern crate`, and the first part of its module paths.
    pub lib_name: String,
    /// The crate's directory.
    pub dir: PathBuf,
}

impl NodeCrate {
    /// Reads the crate of custom node `node` of the project in `root`.
    pub fn read(root: &Path, node: &CustomNode) -> Result<NodeCrate> {
        let dir = root.join(&node.path);
        let manifest = dir.join("Cargo.toml");
        let text = std::fs::read_to_string(&manifest).map_err(|e| Error::NodeCrate {
            message: format!(
                "custom node `{}`: cannot read {}: {e}",
                node.name,
                manifest.strip_prefix(root).unwrap_or(&manifest).display()
            ),
            hint: Some(
                "`nodes.custom[].path` in mecha10.json names the node's crate directory".into(),
            ),
        })?;
        let parsed = parse_manifest(&manifest, &text)?;
        let package = parsed
            .get("package")
            .and_then(|p| p.get("name"))
            .and_then(|n| n.as_str())
            .ok_or_else(|| Error::NodeCrate {
                message: format!("{}: no `[package] name`", manifest.display()),
                hint: None,
            })?
            .to_string();
        let lib_name = parsed
            .get("lib")
            .and_then(|l| l.get("name"))
            .and_then(|n| n.as_str())
            .map(String::from)
            .unwrap_or_else(|| package.replace('-', "_"));
        Ok(NodeCrate {
            node: node.name.clone(),
            package,
            lib_name,
            dir,
        })
    }
}

/// The names under `[dependencies]` of the crate in `dir` (the robot project's own crate:
/// the custom nodes it links are among them).
pub fn crate_dependencies(dir: &Path) -> Result<BTreeSet<String>> {
    let manifest = dir.join("Cargo.toml");
    let text = read_manifest(&manifest)?;
    let parsed = parse_manifest(&manifest, &text)?;
    Ok(parsed
        .get("dependencies")
        .and_then(|d| d.as_table())
        .map(|d| d.keys().cloned().collect())
        .unwrap_or_default())
}

/// The text of the manifest `manifest`.
pub(crate) fn read_manifest(manifest: &Path) -> Result<String> {
    std::fs::read_to_string(manifest).map_err(|e| Error::NodeCrate {
        message: format!("{}: {e}", manifest.display()),
        hint: None,
    })
}

pub(crate) fn parse_manifest(manifest: &Path, text: &str) -> Result<toml::Table> {
    text.parse().map_err(|e| Error::NodeCrate {
        message: format!("{}: not valid TOML: {e}", manifest.display()),
        hint: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(path: &str) -> CustomNode {
        CustomNode {
            name: "my-node".into(),
            path: path.into(),
            enabled: true,
        }
    }

    #[test]
    fn the_lib_name_is_the_package_name_unless_the_manifest_says() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        std::fs::create_dir_all(root.join("nodes/a")).unwrap();
        std::fs::create_dir_all(root.join("nodes/b")).unwrap();
        std::fs::write(
            root.join("nodes/a/Cargo.toml"),
            "[package]\nname = \"my-node\"\n",
        )
        .unwrap();
        std::fs::write(
            root.join("nodes/b/Cargo.toml"),
            "[package]\nname = \"b-pkg\"\n[lib]\nname = \"b_lib\"\n",
        )
        .unwrap();
        let a = NodeCrate::read(root, &node("nodes/a")).unwrap();
        assert_eq!(
            (a.package.as_str(), a.lib_name.as_str()),
            ("my-node", "my_node")
        );
        let b = NodeCrate::read(root, &node("nodes/b")).unwrap();
        assert_eq!(
            (b.package.as_str(), b.lib_name.as_str()),
            ("b-pkg", "b_lib")
        );
        let missing = NodeCrate::read(root, &node("nodes/c"))
            .unwrap_err()
            .to_string();
        assert!(
            missing.starts_with("custom node `my-node`: cannot read nodes/c/Cargo.toml: "),
            "{missing}"
        );
        std::fs::write(
            root.join("Cargo.toml"),
            "[dependencies]\nmy-node = { path = \"x\" }\n",
        )
        .unwrap();
        assert!(crate_dependencies(root).unwrap().contains("my-node"));
    }
}
