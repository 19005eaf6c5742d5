//! [`FrameworkNodeImpl`]: what a framework node's type says about itself, for the table of
//! framework nodes to read ([`FrameworkNode::of`](crate::FrameworkNode)): one line about it,
//! the config file `mecha10 add` writes, and what it checks before it starts; and
//! [`PreflightError`], what that check finds.
//!
//! Each node module implements it, and the table (`registry`) names the types; this module
//! knows no node, so the nodes depend on it and the table on them, with no way back.

use std::path::Path;

use mecha10_core::config::Environment;
use mecha10_core::{Node, NodeImpl};
use serde::Serialize;

/// A node that ships as `@mecha10/<NAME>`.
pub(crate) trait FrameworkNodeImpl: NodeImpl + Node {
    /// One line for `mecha10 add --list` and `mecha10 nodes`.
    const DESCRIPTION: &'static str;

    /// The environment-aware config file `mecha10 add` writes (`{"dev": .., "production": ..}`),
    /// from the node's own defaults.
    fn config_file() -> serde_json::Value;

    /// Checks what `config` names besides itself (a behavior tree, the simulation, a device,
    /// a model) under the project `root`, with the code the node's `init` runs. It speaks the
    /// node's own errors (those of `init`); the table sorts them into a [`PreflightError`].
    fn preflight(
        _root: &Path,
        _environment: Environment,
        _config: &Self::Config,
    ) -> anyhow::Result<()> {
        Ok(())
    }

    /// The model file `config` names under `root` when it is not there.
    fn missing_model(_root: &Path, _config: &Self::Config) -> Option<MissingModel> {
        None
    }
}

/// A model file a node's config names and the project does not have.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissingModel {
    /// The file, as the config names it (relative to the project root):
    /// `models/mobilenet-v2/model.onnx`.
    pub file: std::path::PathBuf,
    /// The commands that get it: ``run `mecha10 models pull mobilenet-v2`, or ...``.
    pub hint: String,
}

/// `{"dev": config, "production": config}` from one default.
pub(crate) fn both_environments<T: Serialize>(config: T) -> serde_json::Value {
    let value = serde_json::to_value(config).unwrap_or(serde_json::Value::Null);
    serde_json::json!({ "dev": value.clone(), "production": value })
}

/// Why a framework node would fail at its start, as the check before it
/// ([`FrameworkNode::check_config`](crate::FrameworkNode)) finds it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PreflightError {
    /// A mistake in the node's config file, or in a file it names (a behavior tree, the
    /// simulation's model), located: the file, line:column and JSON path, with a caret when
    /// shown with `{:#}`.
    #[error(transparent)]
    Config(#[from] mecha10_jsonc::Error),
    /// A config that reads but names something the node cannot use (a camera device that is
    /// not there, an unreadable directory), in the node's own words with their causes.
    #[error("{0:#}")]
    Unusable(anyhow::Error),
}

impl PreflightError {
    /// The located config error this is or holds, if any.
    pub fn located(&self) -> Option<&mecha10_jsonc::Error> {
        match self {
            PreflightError::Config(located) => Some(located),
            PreflightError::Unusable(error) => mecha10_core::config_error(error),
        }
    }
}

impl From<mecha10_core::Error> for PreflightError {
    fn from(error: mecha10_core::Error) -> PreflightError {
        match error {
            mecha10_core::Error::Config(located) => PreflightError::Config(located),
            other => PreflightError::Unusable(other.into()),
        }
    }
}

/// A node's own error: located when it is a config error, with or without context around it.
impl From<anyhow::Error> for PreflightError {
    fn from(error: anyhow::Error) -> PreflightError {
        let error = match error.downcast::<mecha10_jsonc::Error>() {
            Ok(located) => return PreflightError::Config(located),
            Err(error) => error,
        };
        match error.downcast::<mecha10_core::Error>() {
            Ok(core) => core.into(),
            Err(error) => PreflightError::Unusable(error),
        }
    }
}

#[cfg(test)]
mod tests {
    use anyhow::Context;

    use super::*;

    fn located() -> mecha10_jsonc::Error {
        let doc = mecha10_jsonc::Document::parse("camera.json", "{\"fps\": 0}").unwrap();
        let path = mecha10_jsonc::JsonPath::root().key("fps");
        mecha10_jsonc::Error::at(&doc, &path, "fps must be positive", None)
    }

    #[test]
    fn a_config_error_stays_located_however_the_node_wrapped_it() {
        let wrapped = Err::<(), _>(located()).context("checking the camera");
        let error = PreflightError::from(wrapped.unwrap_err());
        assert!(matches!(error, PreflightError::Config(_)), "{error:?}");
        assert_eq!(
            error.to_string(),
            "camera.json:1:9: fps: fps must be positive"
        );
        let core =
            PreflightError::from(anyhow::Error::from(mecha10_core::Error::Config(located())));
        assert!(matches!(core, PreflightError::Config(_)), "{core:?}");
    }

    #[test]
    fn any_other_failure_keeps_its_words_and_causes() {
        let error = anyhow::anyhow!("no such device").context("opening /dev/video7");
        let error = PreflightError::from(error);
        assert!(matches!(error, PreflightError::Unusable(_)), "{error:?}");
        assert_eq!(error.to_string(), "opening /dev/video7: no such device");
        assert!(error.located().is_none());
    }
}
