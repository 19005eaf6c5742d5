//! Mecha10 behavior trees: robot logic written as JSON files and ticked by an executor.
//!
//! A behavior file names a `root` node. Composites (`sequence`, `selector`, `parallel`)
//! and decorators (`inverter`, `repeat`, `retry`, `timeout`, `force_success`,
//! `force_failure`, `cooldown`, `delay`) arrange actions (`{"type": "node", "node":
//! "move", "config": {...}}`); `subtree` reuses another file. The semantics, every field
//! and the executor's topics are in `docs/BEHAVIOR_TREES_GUIDE.md`.
//!
//! - [`NodeRegistry`] maps action names to factories (raw `config` with
//!   [`register`](NodeRegistry::register), typed with
//!   [`register_with_config`](NodeRegistry::register_with_config));
//!   [`register_builtin_actions`] adds `wander`, `move`, `timer`, `sensor_check`, `stop` and
//!   `idle`.
//! - [`BehaviorLoader`] reads a file into a [`BehaviorTree`] (or a [`BoxedBehavior`]),
//!   reporting every mistake with file, line:column and JSON path ([`LoadError`],
//!   [`validate_file`]); [`validate_behaviors`] and [`show_behavior`] are
//!   `mecha10 behavior validate` and `mecha10 behavior show`.
//! - [`BehaviorNode`] is the trait custom actions implement; a tree implements it too.
//!   [`SyncAction`] is the one for actions whose tick never waits
//!   ([`register_sync`](NodeRegistry::register_sync)): the tree ticks them in place, at the
//!   cost of a built-in action.
//! - A tree's [`snapshot`](BehaviorTree::snapshot) gives every node's last status, and
//!   [`outline`](BehaviorTree::outline) draws it as text.
//! - [`BehaviorControl`] and [`BehaviorStatus`] are the executor's messages on
//!   `/behavior/control` and `/behavior/status`.
//! - The motion actions' default topic `/motor/cmd_vel` goes where the topic table of the
//!   context that ticks the tree publishes `cmd_vel` ([`command_topic`]): the executor's
//!   `topics` remap it.
//!
//! Time comes only from the context's clock, so a tree runs the same under a simulated
//! clock as on the robot, only faster:
//!
//! ```
//! use std::time::Duration;
//! use mecha10_behavior_runtime::{register_builtin_actions, BehaviorLoader, NodeRegistry, NodeStatus};
//! use mecha10_core::{messages::Twist, Clock, Context};
//!
//! # #[tokio::main(flavor = "current_thread")]
//! # async fn main() -> anyhow::Result<()> {
//! let mut registry = NodeRegistry::new();
//! register_builtin_actions(&mut registry);
//! let text = r#"{
//!   "name": "nudge",
//!   "root": {"type": "sequence", "children": [
//!     {"type": "node", "node": "move", "config": {"linear": 0.5, "duration_secs": 1.0}},
//!     {"type": "node", "node": "timer", "config": {"duration_secs": 0.5}}
//!   ]}
//! }"#;
//! let mut tree = BehaviorLoader::new(registry).load_tree_from_str("nudge.json", text)?;
//!
//! let clock = Clock::simulated();
//! let ctx = Context::builder("test").clock(clock.clone()).build().await?;
//! let mut motor = ctx.subscribe::<Twist>("/motor/cmd_vel").await?;
//! let mut status = tree.tick(&ctx).await?;
//! while status == NodeStatus::Running {
//!     clock.advance(Duration::from_millis(250));
//!     status = tree.tick(&ctx).await?;
//! }
//! assert_eq!(status, NodeStatus::Success);
//! assert_eq!(clock.now(), Duration::from_millis(1500));
//! assert_eq!(motor.try_recv().transpose()?, Some(Twist { linear: 0.5, angular: 0.0 }));
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs, unreachable_pub)]

mod actions;
mod behavior;
mod build;
mod control;
mod error;
mod io;
mod loader;
mod outline;
mod parse;
mod registry;
mod snapshot;
mod spec;
mod sync_action;
mod tree;
mod validate;

#[cfg(test)]
mod tests;

pub use crate::behavior::{BehaviorNode, BoxedBehavior};
pub use crate::control::{BehaviorControl, BehaviorStatus, Completions, ExecutorState};
pub use crate::error::LoadError;
pub use crate::io::{command_topic, CMD_VEL_NAME};
pub use crate::loader::{parse_behavior, validate_file, BehaviorLoader};
pub use crate::registry::{register_builtin_actions, NodeRegistry};
pub use crate::snapshot::{NodeSnapshot, TreeSnapshot};
pub use crate::spec::{BehaviorSpec, NodeKind, NodeSpec, ParallelPolicy, NODE_TYPES};
pub use crate::sync_action::{BoxedSyncAction, SyncAction, Tick};
pub use crate::tree::BehaviorTree;
pub use crate::validate::{show_behavior, validate_behaviors, FileReport, ValidationReport};
pub use mecha10_core::NodeStatus;
