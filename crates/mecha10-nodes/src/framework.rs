//! [`FrameworkNodeImpl`]: what a framework node's type says about itself, for the table of
//! framework nodes to read ([`FrameworkNode::of`](crate::FrameworkNode)): one line about it,
//! the config file `mecha10 add` writes, and what it checks before it starts.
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
    /// a model) under the project `root`, with the code the node's `init` runs.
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
