//! The framework's own nodes, each a module, and the table that names them.
//!
//! | node | does |
//! |---|---|
//! | `@mecha10/behavior-executor` | ticks a behavior tree of `behaviors/`, with hot reload |
//! | `@mecha10/speaker` | publishes `"<message_prefix> #<n>"` every `interval_secs` |
//! | `@mecha10/teleop` | arbitrates velocity sources by priority onto `/motor/cmd_vel`, with an e-stop |
//! | `@mecha10/listener` | logs every message it hears |
//! | `@mecha10/motor` | drives a differential base from `/motor/cmd_vel` (limits, watchdog); `/odom`, `/motor/status` |
//! | `@mecha10/simulation-bridge` | runs the built-in simulator and bridges it to the bus |
//! | `@mecha10/camera` | publishes `/camera/rgb` frames: a test pattern, a directory of images or a V4L2 device |
//! | `@mecha10/image-classifier` | labels camera frames with an ONNX classifier |
//! | `@mecha10/object-detector` | finds objects in camera frames with a YOLOv8 ONNX model |
//! | `@mecha10/llm-command` | turns plain-language commands into robot actions with a chat-completions LLM |
//!
//! ```
//! let speaker = mecha10_nodes::framework_node("speaker").expect("shipped");
//! assert_eq!(speaker.qualified_name(), "@mecha10/speaker");
//! ```
#![warn(missing_docs, unreachable_pub)]

pub mod behavior_executor;
pub mod camera;
mod framework;
pub mod http;
pub mod listener;
pub mod llm_command;
pub mod motor;
mod registry;
pub mod sim_batch;
pub mod simulation_bridge;
pub mod speaker;
pub mod teleop;
pub mod vision;

pub use framework::{MissingModel, PreflightError};
pub use registry::{framework_node, framework_nodes, FrameworkNode};

/// The project a node process runs in: `MECHA10_PROJECT_ROOT` (the supervisor sets it),
/// else the current directory. Nodes that read project files (the simulation, models,
/// images) resolve them from here.
pub(crate) fn project_root() -> std::path::PathBuf {
    std::env::var_os("MECHA10_PROJECT_ROOT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::PathBuf::from("."))
}
