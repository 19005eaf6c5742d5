//! The outcome of one tick of a behavior.

use serde::{Deserialize, Serialize};

/// What a behavior reports after a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeStatus {
    /// Finished and achieved what it was for.
    Success,
    /// Finished without achieving it.
    Failure,
    /// Not finished; tick it again.
    Running,
}

impl NodeStatus {
    /// Whether the behavior has finished, either way.
    pub fn is_done(self) -> bool {
        !matches!(self, NodeStatus::Running)
    }
}

impl std::fmt::Display for NodeStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NodeStatus::Success => "success",
            NodeStatus::Failure => "failure",
            NodeStatus::Running => "running",
        })
    }
}
