//! The table of framework nodes: what `@mecha10/<name>` can be.

use std::path::Path;

use mecha10_core::config::{decode_node_config, Environment, ResolvedConfig};
use mecha10_core::{Node, NodeEntry, NodeImpl, TopicsConfig};
use serde::Serialize;

/// A framework node as the CLI and the supervisor see it.
#[derive(Debug, Clone, Copy)]
pub struct FrameworkNode {
    /// The name after `@mecha10/`.
    pub name: &'static str,
    /// One line for `mecha10 add --list` and `mecha10 nodes`.
    pub description: &'static str,
    /// How to run it.
    pub entry: fn() -> NodeEntry,
    /// The environment-aware config file `mecha10 add` writes (`{"dev": .., "production": ..}`).
    pub default_config: fn() -> serde_json::Value,
    /// Checks what the node will read when it starts, the way it will read it: its config
    /// (the file's section for the environment, or its defaults when `None`), and the files
    /// that config names (a behavior tree, the simulation). `mecha10 dev`, `run` and `build`
    /// call it with the project's root, so a mistake is reported before anything starts.
    pub check_config: fn(&Path, Environment, Option<&ResolvedConfig>) -> anyhow::Result<()>,
    /// Semantic names of its default topics that a `topics` field may leave out, the node
    /// then using the default (llm-command's `cmd_vel`, ...): `mecha10 topology` draws them.
    pub optional_topics: fn() -> &'static [&'static str],
    /// The topic table it runs on when its config has no `topics`.
    pub default_topics: fn() -> TopicsConfig,
}

/// What a framework node reads besides its config, checked by [`FrameworkNode::check_config`]
/// with the same code the node's `init` runs.
pub(crate) trait Preflight: NodeImpl + Node {
    /// Checks the files `config` names, under the project `root`.
    fn preflight(
        _root: &Path,
        _environment: Environment,
        _config: &Self::Config,
    ) -> anyhow::Result<()> {
        Ok(())
    }

    /// Semantic names of its default topics that a `topics` field may leave out: the node
    /// falls back to their defaults (llm-command's file has only `command_in` and
    /// `response_out`, as the spec writes it).
    fn optional_topics() -> &'static [&'static str] {
        &[]
    }
}

impl FrameworkNode {
    /// `@mecha10/<name>`.
    pub fn qualified_name(&self) -> String {
        format!("@mecha10/{}", self.name)
    }
}

fn entry<N: NodeImpl + Node>() -> NodeEntry {
    NodeEntry::of::<N>()
}

fn check<N: Preflight>(
    root: &Path,
    environment: Environment,
    config: Option<&ResolvedConfig>,
) -> anyhow::Result<()> {
    let decoded: N::Config = decode_node_config(N::NAME, config)?;
    if let Some(config) = config {
        check_topic_names::<N>(config, N::optional_topics())?;
    }
    N::preflight(root, environment, &decoded).map_err(|e| {
        let value = config.map(ResolvedConfig::value).unwrap_or_default();
        mecha10_core::config::locate_field_error(N::NAME, config, &value, e)
    })
}

/// A `topics` field that leaves out a semantic name the node's code uses (every name of its
/// default topics) is a mistake in the file, found here rather than when the node first
/// publishes or receives.
fn check_topic_names<N: NodeImpl + Node>(
    config: &ResolvedConfig,
    optional: &[&str],
) -> anyhow::Result<()> {
    let path = config.section.clone().key("topics");
    if config
        .document
        .get(&path)
        .is_none_or(serde_json::Value::is_null)
    {
        return Ok(());
    }
    let given: TopicsConfig = config.document.deserialize_at(&path)?;
    let wanted = N::default_topics();
    let lists = [
        ("publishes", "publishes on", &wanted.publishes),
        ("subscribes", "subscribes to", &wanted.subscribes),
    ];
    for (direction, verb, names) in lists {
        for (name, default) in names {
            let present = match direction {
                "publishes" => given.publish_path(name).is_some(),
                _ => given.subscribe_path(name).is_some(),
            };
            if present || optional.contains(&name.as_str()) {
                continue;
            }
            let at = match config.document.get(&path.clone().key(direction)) {
                Some(_) => path.clone().key(direction),
                None => path.clone(),
            };
            return Err(mecha10_jsonc::Error::at(
                &config.document,
                &at,
                format!("no `{name}` topic: `{}` {verb} it", N::NAME),
                Some(format!(
                    "add {{ \"{name}\": \"{default}\" }} to `topics.{direction}`"
                )),
            )
            .into());
        }
    }
    Ok(())
}

/// `{"dev": config, "production": config}` from one default.
fn both_environments<T: Serialize>(config: T) -> serde_json::Value {
    let value = serde_json::to_value(config).unwrap_or(serde_json::Value::Null);
    serde_json::json!({ "dev": value.clone(), "production": value })
}

/// Every framework node, sorted by name.
pub fn framework_nodes() -> &'static [FrameworkNode] {
    use crate::{listener, simulation_bridge, speaker};
    &[
        FrameworkNode {
            name: "behavior-executor",
            description: "ticks a behavior tree of behaviors/ (status on /behavior/status, commands on /behavior/control)",
            entry: entry::<crate::behavior_executor::BehaviorExecutor>,
            default_config: crate::behavior_executor::default_config_file,
            check_config: check::<crate::behavior_executor::BehaviorExecutor>,
            optional_topics: <crate::behavior_executor::BehaviorExecutor as Preflight>::optional_topics,
            default_topics: <crate::behavior_executor::BehaviorExecutor as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "camera",
            description: "publishes /camera/rgb frames (a test pattern, a directory of images or a V4L2 device; raw or JPEG) at a set fps and size",
            entry: entry::<crate::camera::Camera>,
            default_config: || both_environments(crate::camera::CameraConfig::default()),
            check_config: check::<crate::camera::Camera>,
            optional_topics: <crate::camera::Camera as Preflight>::optional_topics,
            default_topics: <crate::camera::Camera as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "image-classifier",
            description: "labels /camera/rgb frames with an ONNX classifier (models/<name>/); /vision/classification out",
            entry: entry::<crate::vision::ImageClassifier>,
            default_config: crate::vision::classifier_config_file,
            check_config: check::<crate::vision::ImageClassifier>,
            optional_topics: <crate::vision::ImageClassifier as Preflight>::optional_topics,
            default_topics: <crate::vision::ImageClassifier as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "listener",
            description: "logs every message on its input topic (default /chatter)",
            entry: entry::<listener::Listener>,
            default_config: || both_environments(listener::ListenerConfig::default()),
            check_config: check::<listener::Listener>,
            optional_topics: <listener::Listener as Preflight>::optional_topics,
            default_topics: <listener::Listener as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "llm-command",
            description: "turns plain-language commands on /ai/command into moves, stops and behaviors with a chat-completions LLM; /ai/response out",
            entry: entry::<crate::llm_command::LlmCommand>,
            default_config: crate::llm_command::default_config_file,
            check_config: check::<crate::llm_command::LlmCommand>,
            optional_topics: <crate::llm_command::LlmCommand as Preflight>::optional_topics,
            default_topics: <crate::llm_command::LlmCommand as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "motor",
            description: "drives a differential base (simulated or serial) from /motor/cmd_vel, with limits and a watchdog; /odom, /motor/status out",
            entry: entry::<crate::motor::Motor>,
            default_config: crate::motor::default_config_file,
            check_config: check::<crate::motor::Motor>,
            optional_topics: <crate::motor::Motor as Preflight>::optional_topics,
            default_topics: <crate::motor::Motor as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "object-detector",
            description: "finds objects in /camera/rgb frames with a YOLOv8 ONNX model (models/<name>/); /vision/object/detections out",
            entry: entry::<crate::vision::ObjectDetector>,
            default_config: crate::vision::detector_config_file,
            check_config: check::<crate::vision::ObjectDetector>,
            optional_topics: <crate::vision::ObjectDetector as Preflight>::optional_topics,
            default_topics: <crate::vision::ObjectDetector as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "simulation-bridge",
            description: "runs the built-in simulator: /motor/cmd_vel in; /odom, /scan, /camera/rgb, ... out",
            entry: entry::<simulation_bridge::SimulationBridge>,
            default_config: || {
                both_environments(simulation_bridge::SimulationBridgeConfig::default())
            },
            check_config: check::<simulation_bridge::SimulationBridge>,
            optional_topics: <simulation_bridge::SimulationBridge as Preflight>::optional_topics,
            default_topics: <simulation_bridge::SimulationBridge as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "speaker",
            description: "publishes \"<message_prefix> #<n>\" every interval_secs (default /chatter)",
            entry: entry::<speaker::Speaker>,
            default_config: || {
                let production = speaker::SpeakerConfig {
                    interval_secs: mecha10_core::bounded::Interval::literal(5.0),
                    ..Default::default()
                };
                serde_json::json!({
                    "dev": serde_json::to_value(speaker::SpeakerConfig::default()).unwrap_or_default(),
                    "production": serde_json::to_value(production).unwrap_or_default(),
                })
            },
            check_config: check::<speaker::Speaker>,
            optional_topics: <speaker::Speaker as Preflight>::optional_topics,
            default_topics: <speaker::Speaker as NodeImpl>::default_topics,
        },
        FrameworkNode {
            name: "teleop",
            description: "arbitrates velocity sources (keyboard, joystick, llm, behavior) by priority onto /motor/cmd_vel, with an e-stop",
            entry: entry::<crate::teleop::Teleop>,
            default_config: || both_environments(crate::teleop::TeleopConfig::default()),
            check_config: check::<crate::teleop::Teleop>,
            optional_topics: <crate::teleop::Teleop as Preflight>::optional_topics,
            default_topics: <crate::teleop::Teleop as NodeImpl>::default_topics,
        },
    ]
}

/// The framework node called `name` (without `@mecha10/`).
pub fn framework_node(name: &str) -> Option<&'static FrameworkNode> {
    framework_nodes().iter().find(|n| n.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_sorted_and_names_match_the_node_types() {
        let names: Vec<_> = framework_nodes().iter().map(|n| n.name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        for node in framework_nodes() {
            assert_eq!((node.entry)().name, node.name);
            let config = (node.default_config)();
            assert!(config.get("dev").is_some() && config.get("production").is_some());
        }
    }
}
