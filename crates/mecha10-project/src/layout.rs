//! Where things are in a project directory, relative to its root.

use std::path::{Path, PathBuf};

/// The directory of the project's custom node crates (`nodes/<name>`).
pub const NODES_DIR: &str = "nodes";

/// The directory of the project's behavior trees (`behaviors/<name>.json`).
pub const BEHAVIORS_DIR: &str = "behaviors";

/// The directory of the project's configs.
pub const CONFIGS_DIR: &str = "configs";

/// The scope directory of framework nodes' configs under `configs/nodes/`.
pub const FRAMEWORK_SCOPE_DIR: &str = "@mecha10";

/// The scope directory of the project's own nodes' configs under `configs/nodes/`.
pub const LOCAL_SCOPE_DIR: &str = "@local";

/// A node's environment-aware config (a `dev` and a `production` section):
/// `configs/nodes/<scope_dir>/<node>/config.json`.
pub fn node_config_file(scope_dir: &str, node: &str) -> PathBuf {
    Path::new(CONFIGS_DIR)
        .join("nodes")
        .join(scope_dir)
        .join(node)
        .join("config.json")
}

/// A node's config for one environment (the whole file):
/// `configs/<environment>/nodes/<node>/config.json`.
pub fn environment_node_config_file(environment: &str, node: &str) -> PathBuf {
    Path::new(CONFIGS_DIR)
        .join(environment)
        .join("nodes")
        .join(node)
        .join("config.json")
}

/// The directory of the nodes' logs.
pub const LOGS_DIR: &str = "logs";

/// The log file of node `node` (`@mecha10/speaker` and `speaker` both log to
/// `logs/speaker.log`).
pub fn log_file(node: &str) -> PathBuf {
    Path::new(LOGS_DIR).join(format!("{}.log", log_name(node)))
}

/// The log file stem of a node: its name without scope (`@mecha10/speaker` → `speaker`).
pub fn log_name(node: &str) -> &str {
    node.rsplit('/').next().unwrap_or(node)
}

/// The directory `mecha10 dev` writes the node host's crate in.
pub fn node_host_dir() -> PathBuf {
    Path::new("target").join("mecha10").join("node-host")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_the_documented_ones() {
        assert_eq!(
            node_config_file(FRAMEWORK_SCOPE_DIR, "speaker"),
            Path::new("configs/nodes/@mecha10/speaker/config.json")
        );
        assert_eq!(
            environment_node_config_file("production", "my-node"),
            Path::new("configs/production/nodes/my-node/config.json")
        );
        assert_eq!(log_file("@mecha10/speaker"), Path::new("logs/speaker.log"));
    }
}
