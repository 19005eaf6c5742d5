//! Environment-aware node configuration: which file configures a node, and which part of it.
//!
//! A node's config is looked up, first match wins, in
//!
//! 1. `configs/nodes/@mecha10/<name>/config.json` for framework nodes, or
//!    `configs/nodes/@local/<name>/config.json` for the project's own nodes: one file with a
//!    `dev` and a `production` section, both required;
//! 2. `configs/<environment>/nodes/<name>/config.json`: the whole file is the config for that
//!    one environment.
//!
//! No file at all means the node's documented defaults. The environment is
//! `MECHA10_ENVIRONMENT` (`dev` when unset, or `production`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use mecha10_jsonc::{Document, JsonPath};
use mecha10_project::layout;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::node::NodeLaunch;

/// The environment variable that picks the environment.
pub const ENVIRONMENT_VAR: &str = "MECHA10_ENVIRONMENT";

/// Which section of environment-aware configs is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Environment {
    /// Development, the default.
    #[default]
    Dev,
    /// On the robot.
    Production,
}

impl Environment {
    /// Every environment, in the order config files list them.
    pub const ALL: [Environment; 2] = [Environment::Dev, Environment::Production];

    /// The section name: `dev` or `production`.
    pub fn as_str(self) -> &'static str {
        match self {
            Environment::Dev => "dev",
            Environment::Production => "production",
        }
    }

    /// Parses a section name.
    pub fn parse(name: &str) -> Result<Environment, Error> {
        match name {
            "dev" => Ok(Environment::Dev),
            "production" => Ok(Environment::Production),
            other => {
                let hint = mecha10_jsonc::suggest(other, ["dev", "production"])
                    .map(|s| format!("; did you mean `{s}`?"))
                    .unwrap_or_default();
                Err(Error::ConfigLookup(format!(
                    "{ENVIRONMENT_VAR}=`{other}` is not an environment: expected `dev` or `production`{hint}"
                )))
            }
        }
    }

    /// The environment `MECHA10_ENVIRONMENT` names, `dev` when it is unset or empty.
    pub fn from_env() -> Result<Environment, Error> {
        match std::env::var(ENVIRONMENT_VAR) {
            Ok(v) if !v.trim().is_empty() => Environment::parse(v.trim()),
            _ => Ok(Environment::Dev),
        }
    }
}

impl std::fmt::Display for Environment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How `mecha10.json` names a node: `@mecha10/<name>` for framework nodes, `@local/<name>` or
/// a bare `<name>` for the project's own.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeRef {
    /// Framework node or the project's own.
    pub scope: NodeScope,
    /// The node's name without scope, e.g. `speaker`.
    pub name: String,
}

/// Where a node comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NodeScope {
    /// Shipped with Mecha10 (`@mecha10/...`).
    Framework,
    /// Written in the project (`@local/...` or no scope).
    Local,
}

impl NodeRef {
    /// Parses `@mecha10/speaker`, `@local/my-node` or `my-node`.
    pub fn parse(text: &str) -> Result<NodeRef, String> {
        let (scope, name) = if let Some(n) = text.strip_prefix("@mecha10/") {
            (NodeScope::Framework, n)
        } else if let Some(n) = text.strip_prefix("@local/") {
            (NodeScope::Local, n)
        } else if text.starts_with('@') {
            return Err(format!(
                "`{text}`: unknown scope; node names are `@mecha10/<name>` (framework) or `@local/<name>`/`<name>` (this project)"
            ));
        } else {
            (NodeScope::Local, text)
        };
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(format!(
                "`{text}`: a node name is letters, digits, `-` and `_`"
            ));
        }
        Ok(NodeRef {
            scope,
            name: name.to_string(),
        })
    }

    /// The scope's directory under `configs/nodes/`.
    pub fn scope_dir(&self) -> &'static str {
        match self.scope {
            NodeScope::Framework => layout::FRAMEWORK_SCOPE_DIR,
            NodeScope::Local => layout::LOCAL_SCOPE_DIR,
        }
    }
}

impl std::fmt::Display for NodeRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.scope {
            NodeScope::Framework => write!(f, "@mecha10/{}", self.name),
            NodeScope::Local => f.write_str(&self.name),
        }
    }
}

/// A node's config as found: the file, the parsed document and the active section in it.
#[derive(Debug, Clone)]
pub struct ResolvedConfig {
    /// The file, relative to the project root where possible.
    pub file: PathBuf,
    /// Its parsed contents.
    pub document: Arc<Document>,
    /// The part of the document that is this environment's config (`dev`, or the root for a
    /// flat per-environment file).
    pub section: JsonPath,
    /// The environment it was resolved for.
    pub environment: Environment,
}

impl ResolvedConfig {
    /// The active section's value.
    pub fn value(&self) -> serde_json::Value {
        self.document
            .get(&self.section)
            .cloned()
            .unwrap_or(serde_json::Value::Null)
    }

    /// Decodes the active section as `T`, with errors that point into the file.
    pub fn decode<T: DeserializeOwned>(&self) -> Result<T, Error> {
        Ok(self.document.deserialize_at(&self.section)?)
    }
}

/// The candidate files for `node` in `environment`, in lookup order, relative to the project.
pub fn config_candidates(node: &NodeRef, environment: Environment) -> [PathBuf; 2] {
    [
        layout::node_config_file(node.scope_dir(), &node.name),
        layout::environment_node_config_file(environment.as_str(), &node.name),
    ]
}

/// Whether the file `relative` under `root` exists: `Ok(false)` when nothing is there, an
/// error naming the path when something is there that cannot be read as a file (a directory,
/// a symlink loop or one to nothing, a path through a file, no permission), so that a
/// mistake is never taken for "no file: defaults".
pub fn file_exists(root: &Path, relative: &Path) -> Result<bool, Error> {
    let full = root.join(relative);
    let fail = |why: String| Error::ConfigLookup(format!("{}: {why}", relative.display()));
    match std::fs::metadata(&full) {
        Ok(meta) if meta.is_file() => Ok(true),
        Ok(meta) if meta.is_dir() => Err(fail("is a directory, where a file was expected".into())),
        Ok(_) => Err(fail("is not a regular file".into())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            match std::fs::symlink_metadata(&full) {
                Ok(_) => Err(fail("is a symbolic link to nothing".into())),
                Err(_) => Ok(false),
            }
        }
        Err(e) => Err(fail(format!("cannot be read: {e}"))),
    }
}

/// Finds and parses the config of `node` for `environment` under `project_root`. `Ok(None)`
/// when there is none (the node runs on its defaults).
pub fn resolve_node_config(
    project_root: &Path,
    node: &NodeRef,
    environment: Environment,
) -> Result<Option<ResolvedConfig>, Error> {
    let [aware, flat] = config_candidates(node, environment);
    if file_exists(project_root, &aware)? {
        let document = read_document(project_root, &aware)?;
        check_environment_sections(&document)?;
        return Ok(Some(ResolvedConfig {
            file: aware,
            document: Arc::new(document),
            section: JsonPath::root().key(environment.as_str()),
            environment,
        }));
    }
    if file_exists(project_root, &flat)? {
        let document = read_document(project_root, &flat)?;
        return Ok(Some(ResolvedConfig {
            file: flat,
            document: Arc::new(document),
            section: JsonPath::root(),
            environment,
        }));
    }
    Ok(None)
}

/// Reads `relative` under `root`, naming it by its project-relative path in errors.
pub fn read_document(root: &Path, relative: &Path) -> Result<Document, Error> {
    let text = std::fs::read_to_string(root.join(relative))
        .map_err(|e| Error::ConfigLookup(format!("{}: cannot read: {e}", relative.display())))?;
    Ok(Document::parse(relative.display().to_string(), text)?)
}

/// An environment-aware file must be an object with exactly a `dev` and a `production`
/// section (and optionally `$schema`).
pub fn check_environment_sections(document: &Document) -> Result<(), Error> {
    let root = JsonPath::root();
    let Some(object) = document.value().as_object() else {
        return Err(mecha10_jsonc::Error::at(
            document,
            &root,
            "expected an object with `dev` and `production` sections",
            None,
        )
        .into());
    };
    for key in object.keys() {
        if key != "$schema" && Environment::parse(key).is_err() {
            let hint = mecha10_jsonc::suggest(key, ["dev", "production"])
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| "the sections are `dev` and `production`".to_string());
            return Err(mecha10_jsonc::Error::at(
                document,
                &root.clone().key(key),
                format!("unknown section `{key}`"),
                Some(hint),
            )
            .into());
        }
    }
    for env in Environment::ALL {
        if !object.contains_key(env.as_str()) {
            return Err(mecha10_jsonc::Error::at(
                document,
                &root,
                format!("missing `{}` section", env.as_str()),
                Some("a node config has both a `dev` and a `production` section".to_string()),
            )
            .into());
        }
    }
    Ok(())
}

/// Decodes a node's config from its launch: from the file when there is one (errors point into
/// it), else from the JSON value, where `null` means "no config: use the defaults".
pub(crate) fn decode_config<T: DeserializeOwned>(
    node: &str,
    launch: &NodeLaunch,
) -> Result<T, Error> {
    if let Some(source) = &launch.config_source {
        return source.decode();
    }
    decode_value(node, &launch.config)
}

/// Decodes a node's config as the node will when it starts: the file's active section, or
/// the node's defaults (an empty object) when it has no file. For checks before starting.
pub fn decode_node_config<T: DeserializeOwned>(
    node: &str,
    config: Option<&ResolvedConfig>,
) -> Result<T, Error> {
    match config {
        Some(source) => source.decode(),
        None => decode_value(node, &serde_json::Value::Null),
    }
}

fn decode_value<T: DeserializeOwned>(node: &str, value: &serde_json::Value) -> Result<T, Error> {
    let value = match value {
        serde_json::Value::Null => serde_json::Value::Object(Default::default()),
        v => v.clone(),
    };
    let document = document_of_value(format!("<config of {node}>"), &value)?;
    Ok(document.deserialize_at(&JsonPath::root())?)
}

/// Decodes one field of a node's config.
pub(crate) fn decode_field<T: DeserializeOwned>(
    launch: &NodeLaunch,
    field: &str,
) -> Result<T, Error> {
    if let Some(source) = &launch.config_source {
        return Ok(source
            .document
            .deserialize_at(&source.section.clone().key(field))?);
    }
    let document = document_of_value("<config>".to_string(), &launch.config)?;
    Ok(document.deserialize_at(&JsonPath::root().key(field))?)
}

/// `error` with a config mistake found while the node ran in its chain (an
/// [`Error::InvalidField`] from `init`, an [`Error::UnknownTopicName`] from a topic the code
/// asked for) replaced by the located config error it stands for, in the config file `source`
/// or, without one, in the config `value` printed. Other errors are returned unchanged.
pub fn locate_field_error(
    node: &str,
    source: Option<&ResolvedConfig>,
    value: &serde_json::Value,
    error: anyhow::Error,
) -> anyhow::Error {
    let found = error.chain().find_map(|cause| match cause.downcast_ref() {
        Some(Error::InvalidField { field, message }) => Some((field.clone(), message.clone())),
        Some(e @ Error::UnknownTopicName { direction, .. }) => {
            Some((format!("topics.{direction}"), e.to_string()))
        }
        _ => None,
    });
    let Some((field, message)) = found else {
        return error;
    };
    let (document, section) = match source {
        Some(source) => (source.document.clone(), source.section.clone()),
        None => match document_of_value(format!("<config of {node}>"), value) {
            Ok(document) => (Arc::new(document), JsonPath::root()),
            Err(e) => return e.into(),
        },
    };
    let mut path = section;
    for part in field.split('.') {
        path = match part.parse::<usize>() {
            Ok(index) => path.index(index),
            Err(_) => path.key(part),
        };
    }
    // A field the file does not set (a default) is blamed on the nearest part it does set,
    // and named in the message.
    let message = match document.get(&path) {
        Some(_) => message,
        None => format!("`{field}` (its default value): {message}"),
    };
    while document.get(&path).is_none() {
        match path.parent() {
            Some(parent) => path = parent,
            None => break,
        }
    }
    let located = mecha10_jsonc::Error::at(&document, &path, message, None);
    Error::Config(located).into()
}

/// A config given as a value (not read from a file) goes through the same located decoding,
/// its "file" being the value printed.
fn document_of_value(name: String, value: &serde_json::Value) -> Result<Document, Error> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| Error::ConfigLookup(format!("{name}: {e}")))?;
    Ok(Document::parse(name, text)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_refs_parse_with_clear_errors() {
        let r = NodeRef::parse("@mecha10/speaker").unwrap();
        assert_eq!(
            (r.scope, r.name.as_str()),
            (NodeScope::Framework, "speaker")
        );
        assert_eq!(NodeRef::parse("@local/x").unwrap().scope, NodeScope::Local);
        assert_eq!(NodeRef::parse("my-node").unwrap().to_string(), "my-node");
        assert!(NodeRef::parse("@other/x")
            .unwrap_err()
            .contains("unknown scope"));
        assert!(NodeRef::parse("@mecha10/").is_err());
        assert!(NodeRef::parse("a b").is_err());
    }

    #[test]
    fn environment_parse_suggests() {
        assert_eq!(
            Environment::parse("production").unwrap(),
            Environment::Production
        );
        let err = Environment::parse("prod").unwrap_err().to_string();
        assert!(err.contains("expected `dev` or `production`"), "{err}");
    }
}
