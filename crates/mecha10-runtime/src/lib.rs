//! The Mecha10 runtime: what `mecha10 dev` and `mecha10 run` do.
//!
//! - [`Project`]: `mecha10.json` and the directories around it.
//! - [`plan_mode`]: a lifecycle mode resolved into nodes with their configs for the active
//!   environment, checked before anything starts.
//! - [`supervise`]: every node as its own OS process with its output in `logs/<node>.log`,
//!   crashed nodes restarted with exponential backoff, everything stopped cleanly at the end;
//!   it reports [`SupervisorEvent`]s on an [`event_channel`] (bounded for nodes' output, which
//!   is dropped with a count rather than ever making a node wait) and takes
//!   [`SupervisorCommand`]s, so a console printer and an interactive dashboard drive it alike.
//! - [`build_node_host`]: the generated binary that runs the project's custom nodes, built in
//!   a [`build_dir`] shared by the user's projects ([`prepare_framework`] fills it ahead).
//! - [`node_process_main`]: the inside of a node process.
//!
//! ```no_run
//! use mecha10_runtime::{plan_mode, Project};
//! use mecha10_core::config::Environment;
//!
//! let project = Project::discover(std::path::Path::new("."))?;
//! let plan = plan_mode(&project, None, Environment::from_env()?)?;
//! for node in &plan.nodes {
//!     println!("{}", node.node);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs, unreachable_pub)]

mod behavior_host;
mod build_cache;
pub mod build_owners;
mod error;
mod host;
mod node_process;
mod plan;
mod project;
mod project_edit;
mod sim_episodes;
mod standalone;
mod supervisor;
mod traffic;
mod watchdog;

pub use behavior_host::{
    project_action_names, BehaviorCheck, CheckedFile, SimExtras, SimRun, LIST_ACTIONS_FLAG,
    SIM_RUN_FLAG, VALIDATE_BEHAVIORS_FLAG,
};
pub use build_cache::{build_dir, target_dir, SHARED_BUILD_DIR};
pub use error::{Error, Result};
pub use host::{
    build_node_host, framework_root, patch_table, prepare_framework, profile_tables,
    FRAMEWORK_CRATES, FRAMEWORK_PATH_VAR,
};
pub use mecha10_core::NodeEntry;
pub use mecha10_project::{
    layout::log_name, CustomNode, Lifecycle, Mode, NodesSection, SimulationSection, PROJECT_FILE,
};
pub use node_process::{
    env, init_logging, node_host_main, node_process_main, render, stop_signal, CHECK_CONFIG_FLAG,
    EXIT_CONFIG, STOP_GRACE,
};
pub use plan::{
    check_project, check_project_fully, plan_mode, NodeKind, NodePlan, ProjectCheck, RunPlan,
};
pub use project::{Project, ProjectConfig};
pub use project_edit::{write_atomically, FileEdit};
pub use sim_episodes::{Episode, EpisodePlan, SIM_EPISODES_FLAG};
pub use standalone::robot_main;
pub use supervisor::{
    event_channel, supervise, EventReceiver, EventSender, Launchers, Summary, SupervisorCommand,
    SupervisorEvent, SupervisorOptions,
};
