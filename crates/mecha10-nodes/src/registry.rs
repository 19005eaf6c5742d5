//! The table of framework nodes: what `@mecha10/<name>` can be.

use mecha10_core::config::ResolvedConfig;
use mecha10_core::{Node, NodeEntry, NodeImpl};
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
    /// Decodes a config file the way the node will, so `mecha10 dev` reports a bad config
    /// before starting anything.
    pub check_config: fn(&ResolvedConfig) -> Result<(), mecha10_core::Error>,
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

fn check<N: NodeImpl>(config: &ResolvedConfig) -> Result<(), mecha10_core::Error> {
    config.decode::<N::Config>().map(|_| ())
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
        },
        FrameworkNode {
            name: "listener",
            description: "logs every message on its input topic (default /chatter)",
            entry: entry::<listener::Listener>,
            default_config: || both_environments(listener::ListenerConfig::default()),
            check_config: check::<listener::Listener>,
        },
        FrameworkNode {
            name: "simulation-bridge",
            description: "runs the built-in simulator: /motor/cmd_vel in; /odom, /scan, /camera/rgb, ... out",
            entry: entry::<simulation_bridge::SimulationBridge>,
            default_config: || {
                both_environments(simulation_bridge::SimulationBridgeConfig::default())
            },
            check_config: check::<simulation_bridge::SimulationBridge>,
        },
        FrameworkNode {
            name: "speaker",
            description: "publishes \"<message_prefix> #<n>\" every interval_secs (default /chatter)",
            entry: entry::<speaker::Speaker>,
            default_config: || {
                let production = speaker::SpeakerConfig {
                    interval_secs: 5.0,
                    ..Default::default()
                };
                serde_json::json!({
                    "dev": serde_json::to_value(speaker::SpeakerConfig::default()).unwrap_or_default(),
                    "production": serde_json::to_value(production).unwrap_or_default(),
                })
            },
            check_config: check::<speaker::Speaker>,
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
