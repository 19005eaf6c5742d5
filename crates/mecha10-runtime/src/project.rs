//! A Mecha10 project on disk: `mecha10.json` and the directories around it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use mecha10_core::config::NodeRef;
use mecha10_jsonc::{Document, JsonPath};
use mecha10_messaging::NetworkConfig;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The project file's name.
pub const PROJECT_FILE: &str = "mecha10.json";

/// `mecha10.json`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectConfig {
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
    pub network: NetworkConfig,
}

fn default_version() -> String {
    "0.1.0".to_string()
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

/// A loaded project.
#[derive(Debug, Clone)]
pub struct Project {
    /// The directory holding `mecha10.json`.
    pub root: PathBuf,
    /// Its contents.
    pub config: ProjectConfig,
    /// The parsed file, for errors that point into it.
    pub document: Document,
}

impl Project {
    /// Finds `mecha10.json` in `start` or the nearest parent directory and loads it.
    pub fn discover(start: &Path) -> Result<Project> {
        let start = start
            .canonicalize()
            .map_err(|e| Error::NotAProject(format!("{}: {e}", start.display())))?;
        let mut dir = Some(start.as_path());
        while let Some(d) = dir {
            if mecha10_core::config::file_exists(d, Path::new(PROJECT_FILE))? {
                return Project::load(d);
            }
            dir = d.parent();
        }
        Err(Error::NotAProject(format!(
            "no {PROJECT_FILE} in {} or any parent directory",
            start.display()
        )))
    }

    /// Loads the project whose `mecha10.json` is in `root`.
    pub fn load(root: &Path) -> Result<Project> {
        let document = mecha10_core::config::read_document(root, Path::new(PROJECT_FILE))?;
        Project::from_document(root, document)
    }

    /// The project in `root` whose `mecha10.json` reads as `document`.
    pub(crate) fn from_document(root: &Path, document: Document) -> Result<Project> {
        let config: ProjectConfig = document.deserialize()?;
        let project = Project {
            root: root.to_path_buf(),
            config,
            document,
        };
        project.check()?;
        Ok(project)
    }

    fn check(&self) -> Result<()> {
        let lifecycle = &self.config.lifecycle;
        if let Some(default) = &lifecycle.default_mode {
            if !lifecycle.modes.contains_key(default) {
                let path = JsonPath::root().key("lifecycle").key("default_mode");
                return Err(mecha10_jsonc::Error::at(
                    &self.document,
                    &path,
                    format!("default mode `{default}` is not one of `lifecycle.modes`"),
                    Some(self.modes_hint(default)),
                )
                .into());
            }
        }
        let network = &self.config.network;
        type EndpointCheck = fn(&str) -> std::result::Result<(), String>;
        let lists: [(&str, &Vec<String>, EndpointCheck); 2] = [
            (
                "connect",
                &network.connect,
                mecha10_messaging::check_endpoint,
            ),
            (
                "listen",
                &network.listen,
                mecha10_messaging::check_listen_endpoint,
            ),
        ];
        for (field, list, check) in lists {
            for (i, endpoint) in list.iter().enumerate() {
                if let Err(why) = check(endpoint) {
                    let path = JsonPath::root().key("network").key(field).index(i);
                    let hint = "endpoints look like `tcp/192.168.1.20:7447`".to_string();
                    return Err(
                        mecha10_jsonc::Error::at(&self.document, &path, why, Some(hint)).into(),
                    );
                }
            }
        }
        if let Err(why) = network.check_pool() {
            let field = JsonPath::root()
                .key("network")
                .key("shared_memory_pool_bytes");
            let path = match self.document.get(&field) {
                Some(_) => field,
                None => JsonPath::root().key("network"),
            };
            return Err(mecha10_jsonc::Error::at(&self.document, &path, why, None).into());
        }
        for (i, custom) in self.config.nodes.custom.iter().enumerate() {
            let path = JsonPath::root()
                .key("nodes")
                .key("custom")
                .index(i)
                .key("name");
            if let Err(why) = NodeRef::parse(&custom.name) {
                return Err(mecha10_jsonc::Error::at(&self.document, &path, why, None).into());
            }
        }
        Ok(())
    }

    /// "the modes are: ..." with a did-you-mean.
    pub fn modes_hint(&self, unknown: &str) -> String {
        let modes = &self.config.lifecycle.modes;
        match mecha10_jsonc::suggest(unknown, modes.keys().map(String::as_str)) {
            Some(close) => format!("did you mean `{close}`?"),
            None if modes.is_empty() => "no modes are defined under `lifecycle.modes`".into(),
            None => format!(
                "the modes are: {}",
                modes.keys().cloned().collect::<Vec<_>>().join(", ")
            ),
        }
    }

    /// The mode to run when none is asked for: `lifecycle.default_mode`, else `dev` if
    /// defined, else the only mode.
    pub fn default_mode(&self) -> Option<&str> {
        let lifecycle = &self.config.lifecycle;
        if let Some(m) = &lifecycle.default_mode {
            return Some(m);
        }
        if lifecycle.modes.contains_key("dev") {
            return Some("dev");
        }
        if lifecycle.modes.len() == 1 {
            return lifecycle.modes.keys().next().map(String::as_str);
        }
        None
    }

    /// The project's custom node called `name`.
    pub fn custom_node(&self, name: &str) -> Option<&CustomNode> {
        self.config.nodes.custom.iter().find(|c| c.name == name)
    }

    /// The custom nodes that may run (`enabled`), in `nodes.custom` order.
    pub fn enabled_custom_nodes(&self) -> Vec<&CustomNode> {
        self.config
            .nodes
            .custom
            .iter()
            .filter(|c| c.enabled)
            .collect()
    }

    /// `logs/` under the project.
    pub fn logs_dir(&self) -> PathBuf {
        self.root.join("logs")
    }

    /// The log file of node `name`.
    pub fn log_file(&self, name: &str) -> PathBuf {
        self.logs_dir().join(format!("{}.log", log_name(name)))
    }
}

/// The log file stem of a node: its name without scope (`@mecha10/speaker` → `speaker`).
pub fn log_name(node: &str) -> &str {
    node.rsplit('/').next().unwrap_or(node)
}
