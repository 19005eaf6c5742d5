//! A Mecha10 project on disk, in one place: the model of `mecha10.json`
//! ([`ProjectConfig`]), where configs and logs live ([`layout`]), the custom node crates
//! ([`NodeCrate`]), the crates that register behavior actions ([`action_crates`]) and the
//! source that links them into a binary ([`link_source`], [`actions_source`]).
//!
//! `mecha10-runtime` builds its `Project` (the file checked, with errors pointing into it) on
//! this model; `mecha10-build`, a build-dependency of every robot project, reads the project
//! through it too, which is why this crate depends on nothing heavier than a TOML and a JSON
//! parser.
//!
//! ```
//! use mecha10_project::{layout, link_source, ProjectConfig};
//!
//! let dir = tempfile::tempdir()?;
//! std::fs::write(
//!     dir.path().join("mecha10.json"),
//!     r#"{ "name": "rover", "nodes": { "custom": [{ "name": "my-node", "path": "nodes/my-node" }] } }"#,
//! )?;
//! let config: ProjectConfig = ProjectConfig::read(dir.path())?;
//! assert_eq!(config.enabled_custom_nodes()[0].name, "my-node");
//! assert_eq!(
//!     layout::node_config_file(layout::LOCAL_SCOPE_DIR, "my-node"),
//!     std::path::Path::new("configs/nodes/@local/my-node/config.json"),
//! );
//! assert!(link_source(&["my_node"]).starts_with("extern crate my_node;"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs, unreachable_pub)]

mod action_crate;
mod config;
mod error;
pub mod layout;
mod link;
mod node_crate;

pub use action_crate::{
    action_crates, actions_source, ActionCrate, REGISTER_ACTIONS_FN, REGISTER_PROJECT_ACTIONS,
};
pub use config::{
    CustomNode, Lifecycle, Mode, NodesSection, ProjectConfig, SimulationSection, WebSection,
    PROJECT_FILE,
};
pub use error::{Error, Result};
pub use link::{link_source, LINKED_CRATES};
pub use node_crate::{crate_dependencies, NodeCrate};
