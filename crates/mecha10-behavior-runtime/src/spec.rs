//! The behavior file format as data: [`BehaviorSpec`] and [`NodeSpec`].
//!
//! This is what a behavior file says, checked for shape but not yet built: action configs
//! are kept as written and subtrees are not expanded. Serializing a spec writes a behavior
//! file that loads back to the same spec.

use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;
use serde_json::Value;

/// A behavior file: `{"$schema", "name", "description", "root"}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BehaviorSpec {
    /// The schema the file claims, usually
    /// `https://mecha10.dev/schemas/behavior-composition-v1.json`.
    #[serde(rename = "$schema", skip_serializing_if = "Option::is_none")]
    pub schema: Option<String>,
    /// The behavior's name; by convention the file's name without `.json`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// What the behavior does, for people.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The tree.
    pub root: NodeSpec,
}

impl BehaviorSpec {
    /// The spec as a behavior file (pretty-printed JSON).
    pub fn to_json_string(&self) -> String {
        // Serializing plain data into a String cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The tree as an indented outline, subtrees not expanded.
    pub fn outline(&self) -> String {
        let mut lines = Vec::new();
        collect_outline(&self.root, 0, &mut lines);
        let title = self.name.as_deref().unwrap_or("behavior");
        crate::outline::render(title, self.description.as_deref(), &lines)
    }
}

fn collect_outline(node: &NodeSpec, depth: usize, out: &mut Vec<(usize, String)>) {
    out.push((depth, node.label()));
    for child in node.kind.children() {
        collect_outline(child, depth + 1, out);
    }
}

/// One node of a tree: its kind with the kind's fields, and an optional label.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeSpec {
    /// What the node is and its fields (`"type"` in the file).
    #[serde(flatten)]
    pub kind: NodeKind,
    /// A label for outlines and status snapshots.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
}

/// The kinds of node, as the `"type"` field names them.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
#[non_exhaustive]
pub enum NodeKind {
    /// A registered action: `{"type": "node", "node": "move", "config": {...}}`.
    Node {
        /// The registered name.
        node: String,
        /// The action's configuration, as written.
        #[serde(skip_serializing_if = "Option::is_none")]
        config: Option<Value>,
    },
    /// Children in order until one fails; resumes at the running child.
    Sequence {
        /// At least one.
        children: Vec<NodeSpec>,
    },
    /// Priority selector: the first child that does not fail decides.
    Selector {
        /// At least one.
        children: Vec<NodeSpec>,
    },
    /// Every unfinished child each tick; `policy` decides the outcome.
    Parallel {
        /// `require_all` when absent.
        #[serde(skip_serializing_if = "ParallelPolicy::is_default")]
        policy: ParallelPolicy,
        /// At least one.
        children: Vec<NodeSpec>,
    },
    /// Swaps Success and Failure.
    Inverter {
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// Runs the child `count` times (forever without `count`) while it succeeds.
    Repeat {
        /// Rounds to run, at least 1; forever when absent.
        #[serde(skip_serializing_if = "Option::is_none")]
        count: Option<u64>,
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// Runs the child again after a failure, up to `max_attempts` attempts in all.
    Retry {
        /// Attempts in all, at least 1.
        max_attempts: u64,
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// Fails, halting the child, once the child has run `timeout_secs`.
    Timeout {
        /// Seconds, 0.001 to 604800 (`ranges::INTERVAL`).
        timeout_secs: f64,
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// Turns Failure into Success.
    ForceSuccess {
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// Turns Success into Failure.
    ForceFailure {
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// After the child finishes, fails without ticking it for `cooldown_secs`.
    Cooldown {
        /// Seconds, 0 to 604800 (`ranges::DURATION`).
        cooldown_secs: f64,
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// Returns Running for `delay_secs` before ticking the child.
    Delay {
        /// Seconds, 0 to 604800 (`ranges::DURATION`).
        delay_secs: f64,
        /// The decorated node.
        child: Box<NodeSpec>,
    },
    /// The tree of another behavior file, by name (`"avoid"` is `avoid.json` beside this file).
    Subtree {
        /// The other behavior's name or file name.
        behavior: String,
    },
}

/// When a `parallel` node is done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParallelPolicy {
    /// Success when every child has succeeded; Failure as soon as one fails.
    #[default]
    RequireAll,
    /// Success as soon as one child succeeds; Failure when all have failed.
    RequireOne,
    /// Success once `N` children have succeeded; Failure once that can no longer happen.
    RequireN(usize),
}

impl ParallelPolicy {
    fn is_default(&self) -> bool {
        *self == ParallelPolicy::RequireAll
    }

    /// How many children must succeed out of `children`.
    pub(crate) fn required(self, children: usize) -> usize {
        match self {
            ParallelPolicy::RequireAll => children,
            ParallelPolicy::RequireOne => 1,
            ParallelPolicy::RequireN(n) => n,
        }
    }
}

impl Serialize for ParallelPolicy {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            ParallelPolicy::RequireAll => serializer.serialize_str("require_all"),
            ParallelPolicy::RequireOne => serializer.serialize_str("require_one"),
            ParallelPolicy::RequireN(n) => {
                let mut map = serializer.serialize_map(Some(1))?;
                map.serialize_entry("require_n", n)?;
                map.end()
            }
        }
    }
}

impl std::fmt::Display for ParallelPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParallelPolicy::RequireAll => f.write_str("require_all"),
            ParallelPolicy::RequireOne => f.write_str("require_one"),
            ParallelPolicy::RequireN(n) => write!(f, "require_n {n}"),
        }
    }
}

/// Every value the `"type"` field may take, in the order the guide lists them.
pub const NODE_TYPES: [&str; 13] = [
    "node",
    "sequence",
    "selector",
    "parallel",
    "inverter",
    "repeat",
    "retry",
    "timeout",
    "force_success",
    "force_failure",
    "cooldown",
    "delay",
    "subtree",
];

impl NodeKind {
    /// The `"type"` this kind is written as.
    pub fn type_name(&self) -> &'static str {
        match self {
            NodeKind::Node { .. } => "node",
            NodeKind::Sequence { .. } => "sequence",
            NodeKind::Selector { .. } => "selector",
            NodeKind::Parallel { .. } => "parallel",
            NodeKind::Inverter { .. } => "inverter",
            NodeKind::Repeat { .. } => "repeat",
            NodeKind::Retry { .. } => "retry",
            NodeKind::Timeout { .. } => "timeout",
            NodeKind::ForceSuccess { .. } => "force_success",
            NodeKind::ForceFailure { .. } => "force_failure",
            NodeKind::Cooldown { .. } => "cooldown",
            NodeKind::Delay { .. } => "delay",
            NodeKind::Subtree { .. } => "subtree",
        }
    }

    /// The child nodes, in order: a composite's children or a decorator's child.
    pub fn children(&self) -> &[NodeSpec] {
        match self {
            NodeKind::Sequence { children }
            | NodeKind::Selector { children }
            | NodeKind::Parallel { children, .. } => children,
            NodeKind::Inverter { child }
            | NodeKind::Repeat { child, .. }
            | NodeKind::Retry { child, .. }
            | NodeKind::Timeout { child, .. }
            | NodeKind::ForceSuccess { child }
            | NodeKind::ForceFailure { child }
            | NodeKind::Cooldown { child, .. }
            | NodeKind::Delay { child, .. } => std::slice::from_ref(&**child),
            NodeKind::Node { .. } | NodeKind::Subtree { .. } => &[],
        }
    }
}

impl NodeSpec {
    /// A node of `kind` without a label.
    pub fn new(kind: NodeKind) -> Self {
        Self { kind, name: None }
    }

    /// The node's line in an outline: its kind and what configures it.
    pub(crate) fn label(&self) -> String {
        let body = match &self.kind {
            NodeKind::Node { node, config } => match config {
                Some(config) if config.as_object().is_none_or(|o| !o.is_empty()) => {
                    format!("{node} {config}")
                }
                _ => node.clone(),
            },
            NodeKind::Parallel { policy, .. } => format!("parallel ({policy})"),
            NodeKind::Repeat { count: Some(n), .. } => format!("repeat ×{n}"),
            NodeKind::Repeat { count: None, .. } => "repeat forever".to_owned(),
            NodeKind::Retry { max_attempts, .. } => {
                format!("retry (up to {max_attempts} attempts)")
            }
            NodeKind::Timeout { timeout_secs, .. } => format!("timeout {timeout_secs}s"),
            NodeKind::Cooldown { cooldown_secs, .. } => format!("cooldown {cooldown_secs}s"),
            NodeKind::Delay { delay_secs, .. } => format!("delay {delay_secs}s"),
            NodeKind::Subtree { behavior } => format!("subtree {behavior}"),
            other => other.type_name().to_owned(),
        };
        match &self.name {
            Some(name) => format!("{body}  \"{name}\""),
            None => body,
        }
    }
}
