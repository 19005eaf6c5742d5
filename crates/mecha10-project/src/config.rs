//! `mecha10.json`: the project file's model.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mecha10_jsonc::Document;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::Result;

/// The project file's name.
pub const PROJECT_FILE: &str = "mecha10.json";

/// `mecha10.json`.
///
/// `Network` is the model of the `network` section. It belongs to the bus, which this crate
/// does not depend on (it is a build-dependency of every robot project and must stay light):
/// `mecha10-runtime` names it as `ProjectConfig<NetworkConfig>`, and readers that do not look
/// at it, like the robot binary's build script, keep it as a JSON value.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectConfig<Network = serde_json::Value> {
    /// Link to the file's JSON Schema, for editors.
    #[serde(rename = "$schema", default, skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// The robot's name.
    pub name: String,
    /// The project's version.
    #[serde(default = "default_version")]
    pub version: String,
    /// Operational modes and which nodes run in each.
    #[serde(default)]
    pub lifecycle: Lifecycle,
    /// The project's own nodes.
    #[serde(default)]
    pub nodes: NodesSection,
    /// Simulation settings (robot model and environment).
    #[serde(default)]
    pub simulation: SimulationSection,
    /// How node processes and machines reach each other.
    #[serde(default)]
    pub network: Network,
    /// The live web view of `mecha10 dev` and `mecha10 run`.
    #[serde(default, skip_serializing_if = "WebSection::is_default")]
    pub web: WebSection,
}

fn default_version() -> String {
    "0.1.0".to_string()
}

impl<Network: DeserializeOwned + Default> ProjectConfig<Network> {
    /// Reads `mecha10.json` in the project directory `root`; errors point into the file.
    pub fn read(root: &Path) -> Result<Self> {
        let document = Document::read(&root.join(PROJECT_FILE))?;
        Ok(document.deserialize()?)
    }
}

impl<Network> ProjectConfig<Network> {
    /// The custom node called `name`.
    pub fn custom_node(&self, name: &str) -> Option<&CustomNode> {
        self.nodes.custom.iter().find(|c| c.name == name)
    }

    /// The custom nodes that may run (`enabled`), in `nodes.custom` order.
    pub fn enabled_custom_nodes(&self) -> Vec<&CustomNode> {
        self.nodes.custom.iter().filter(|c| c.enabled).collect()
    }
}

/// `lifecycle`: the operational modes.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lifecycle {
    /// Mode name → mode.
    #[serde(default)]
    pub modes: BTreeMap<String, Mode>,
    /// The mode `mecha10 dev` and `mecha10 run` start in.
    #[serde(default)]
    pub default_mode: Option<String>,
}

/// One operational mode.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mode {
    /// What the mode is for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Nodes that run in this mode: `@mecha10/<name>` or the name of a custom node.
    #[serde(default)]
    pub nodes: Vec<String>,
}

/// `nodes`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodesSection {
    /// Framework nodes added with `mecha10 add` (informational: modes decide what runs).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub framework: Vec<String>,
    /// The project's own node crates.
    #[serde(default)]
    pub custom: Vec<CustomNode>,
}

/// One of the project's own node crates.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomNode {
    /// The node's name, as in its `#[node(name = "...")]`.
    pub name: String,
    /// The crate's directory, relative to the project.
    pub path: PathBuf,
    /// Whether the node can run; a disabled node in a mode is skipped with a warning.
    #[serde(default = "yes")]
    pub enabled: bool,
}

fn yes() -> bool {
    true
}

/// `simulation`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Robot model, e.g. `@mecha10/simulation-models/rover`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// A local `model.json` overriding fields of the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_config: Option<PathBuf>,
    /// Environment, e.g. `@mecha10/simulation-environments/basic_arena`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<String>,
    /// A local `environment.json` overriding fields of the environment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment_config: Option<PathBuf>,
}

/// `web`: where `mecha10 dev` and `mecha10 run` serve the live web view. The command line's
/// `--web-port`, `--web-listen` and `--no-web` override it.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WebSection {
    /// `false` serves no view; `true` serves one even where the environment's
    /// `godot.headless` is `true` (which otherwise serves none). Default: unset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub enabled: Option<bool>,
    /// The port; default 8710 (or the next free one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub port: Option<u16>,
    /// The address to listen on; default `127.0.0.1`. Any other than loopback makes the view
    /// require the token printed in its URL.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub listen: Option<std::net::IpAddr>,
}

impl WebSection {
    fn is_default(&self) -> bool {
        *self == WebSection::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_project_file_reads_with_its_network_left_as_json() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join(PROJECT_FILE),
            r#"{
              // comments are fine
              "name": "robot",
              "nodes": { "custom": [
                { "name": "a", "path": "nodes/a" },
                { "name": "b", "path": "nodes/b", "enabled": false }
              ] },
              "network": { "connect": ["tcp/10.0.0.2:7447"] }
            }"#,
        )
        .unwrap();
        let config: ProjectConfig = ProjectConfig::read(dir.path()).unwrap();
        assert_eq!(config.version, "0.1.0");
        let enabled: Vec<_> = config
            .enabled_custom_nodes()
            .iter()
            .map(|c| &c.name)
            .collect();
        assert_eq!(enabled, ["a"]);
        assert_eq!(config.custom_node("b").map(|c| c.enabled), Some(false));
        assert_eq!(config.network["connect"][0], "tcp/10.0.0.2:7447");
    }

    #[test]
    fn an_unknown_field_is_located_in_the_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join(PROJECT_FILE),
            "{\"name\": \"r\", \"nodez\": {}}",
        )
        .unwrap();
        let err = ProjectConfig::<serde_json::Value>::read(dir.path()).unwrap_err();
        assert!(err.to_string().contains("nodez"), "{err}");
    }
}
