//! A Mecha10 project on disk: `mecha10.json` and the directories around it, checked. The
//! file's model and the project's layout are `mecha10-project`'s.

use std::path::{Path, PathBuf};

use mecha10_core::config::NodeRef;
use mecha10_jsonc::{Document, JsonPath};
use mecha10_messaging::NetworkConfig;

use crate::error::{Error, Result};

use mecha10_project::{CustomNode, PROJECT_FILE};

/// `mecha10.json`, its `network` section as the bus reads it.
pub type ProjectConfig = mecha10_project::ProjectConfig<NetworkConfig>;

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
        let lists = [("connect", &network.connect), ("listen", &network.listen)];
        for (field, list) in lists {
            for (i, endpoint) in list.iter().enumerate() {
                let at = |why: String, hint: &str| -> Error {
                    let path = JsonPath::root().key("network").key(field).index(i);
                    mecha10_jsonc::Error::at(&self.document, &path, why, Some(hint.to_string()))
                        .into()
                };
                mecha10_messaging::check_endpoint(endpoint)
                    .map_err(|why| at(why, "endpoints look like `tcp/192.168.1.20:7447`"))?;
                if field == "listen" {
                    mecha10_messaging::check_listen_host(endpoint).map_err(|why| {
                        at(
                            why,
                            "listen on an address of this machine: `tcp/0.0.0.0:7447` for \
                             every interface, or one that `ip address` lists; the other \
                             machine's address goes in `connect`",
                        )
                    })?;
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
        self.config.custom_node(name)
    }

    /// The custom nodes that may run (`enabled`), in `nodes.custom` order.
    pub fn enabled_custom_nodes(&self) -> Vec<&CustomNode> {
        self.config.enabled_custom_nodes()
    }

    /// `logs/` under the project.
    pub fn logs_dir(&self) -> PathBuf {
        self.root.join(mecha10_project::layout::LOGS_DIR)
    }

    /// The log file of node `name`.
    pub fn log_file(&self, name: &str) -> PathBuf {
        self.root.join(mecha10_project::layout::log_file(name))
    }
}
