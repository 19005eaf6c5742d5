//! What a tree looks like at the end of a tick, for `/behavior/status` and viewers.

use mecha10_core::NodeStatus;
use serde::{Deserialize, Serialize};

/// Every node of a tree with its last status, in pre-order (a node's parent comes before
/// it), so a viewer can draw the live tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeSnapshot {
    /// The behavior's name.
    pub behavior: String,
    /// How many ticks the tree has had.
    pub tick: u64,
    /// What the root returned last; `null` before the first tick and after a halt.
    pub status: Option<NodeStatus>,
    /// The nodes, root first.
    pub nodes: Vec<NodeSnapshot>,
}

/// One node of a [`TreeSnapshot`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeSnapshot {
    /// Position in pre-order; the root is 0.
    pub id: u32,
    /// The parent's `id`; `null` for the root.
    pub parent: Option<u32>,
    /// Distance from the root.
    pub depth: u16,
    /// Where the node is written: its JSON path, with `/` where a subtree's file begins
    /// (`root.children[0]/root`).
    pub path: String,
    /// The node's `"type"`: `sequence`, `node`, `timeout`, ...
    pub kind: String,
    /// Its `"name"` label if it has one, else the action name for `node`s, else the kind.
    pub name: String,
    /// What it returned when last ticked; `null` if never ticked or halted since.
    pub status: Option<NodeStatus>,
    /// Whether it was ticked in the latest tick (a status from an older tick is history).
    pub active: bool,
}
