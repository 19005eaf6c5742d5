//! The executor's wire format: commands on `/behavior/control`, reports on
//! `/behavior/status`. Kept here, beside the tree they are about, so the executor, the CLI
//! and viewers agree on it.

use mecha10_core::NodeStatus;
use serde::{Deserialize, Serialize};

use crate::snapshot::TreeSnapshot;

/// A command to the behavior executor, on `/behavior/control`.
///
/// Written `{"command": "disable"}` or `{"command": "load", "behavior": "patrol"}`; the
/// bare string `"disable"` is accepted too, for typing at a terminal.
///
/// ```
/// use mecha10_behavior_runtime::BehaviorControl;
///
/// let load: BehaviorControl = serde_json::from_str(r#"{"command": "load", "behavior": "patrol"}"#)?;
/// assert_eq!(load, BehaviorControl::Load { behavior: "patrol".into() });
/// let disable: BehaviorControl = serde_json::from_str(r#""disable""#)?;
/// assert_eq!(serde_json::to_string(&disable)?, r#"{"command":"disable"}"#);
/// # Ok::<(), serde_json::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "command", rename_all = "snake_case")]
#[serde(try_from = "ControlWire")]
#[non_exhaustive]
pub enum BehaviorControl {
    /// Start ticking.
    Enable,
    /// Halt the tree (motion stops) and stop ticking.
    Disable,
    /// Halt the tree and pause until `resume`.
    Interrupt,
    /// Tick again after `interrupt`, or after the tree finished.
    Resume,
    /// Read the behavior file again; swap trees at the next tick boundary.
    Reload,
    /// Switch to another behavior of the behaviors directory.
    Load {
        /// Its name (file name without `.json`).
        behavior: String,
    },
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ControlWire {
    Bare(String),
    Tagged(TaggedControl),
}

// Struct variants, even without fields: serde lets an internally tagged unit variant take
// any other member (`{"command": "enable", "behaviour": "x"}` was taken, the typo unsaid),
// and `deny_unknown_fields` holds for struct variants.
#[derive(Deserialize)]
#[serde(tag = "command", rename_all = "snake_case", deny_unknown_fields)]
enum TaggedControl {
    Enable {},
    Disable {},
    Interrupt {},
    Resume {},
    Reload {},
    Load { behavior: String },
}

impl TryFrom<ControlWire> for BehaviorControl {
    type Error = String;

    fn try_from(wire: ControlWire) -> Result<Self, String> {
        Ok(match wire {
            ControlWire::Tagged(TaggedControl::Enable {}) => BehaviorControl::Enable,
            ControlWire::Tagged(TaggedControl::Disable {}) => BehaviorControl::Disable,
            ControlWire::Tagged(TaggedControl::Interrupt {}) => BehaviorControl::Interrupt,
            ControlWire::Tagged(TaggedControl::Resume {}) => BehaviorControl::Resume,
            ControlWire::Tagged(TaggedControl::Reload {}) => BehaviorControl::Reload,
            ControlWire::Tagged(TaggedControl::Load { behavior }) => BehaviorControl::Load { behavior },
            ControlWire::Bare(command) => match command.as_str() {
                "enable" => BehaviorControl::Enable,
                "disable" => BehaviorControl::Disable,
                "interrupt" => BehaviorControl::Interrupt,
                "resume" => BehaviorControl::Resume,
                "reload" => BehaviorControl::Reload,
                "load" => return Err("`load` needs a behavior: {\"command\": \"load\", \"behavior\": \"<name>\"}".into()),
                other => {
                    return Err(format!(
                        "unknown behavior command `{other}`; expected enable, disable, interrupt, resume, reload or load"
                    ))
                }
            },
        })
    }
}

/// What the executor is doing, in [`BehaviorStatus::state`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ExecutorState {
    /// Ticking.
    Running,
    /// Told to `disable`.
    Disabled,
    /// Told to `interrupt`; `resume` continues.
    Interrupted,
    /// The root returned Success or Failure with `on_finish: "stop"`, or `max_ticks` was
    /// reached.
    Finished,
}

/// How often the root has finished, in [`BehaviorStatus::completions`]: each run that ended
/// in Success or Failure, since the executor started (with `on_finish: "restart"` a tree
/// runs again after each).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Completions {
    /// Runs the root ended with Success.
    pub success: u64,
    /// Runs the root ended with Failure.
    pub failure: u64,
}

impl Completions {
    /// Counts a run that ended with `status`; `Running` counts nothing.
    pub fn record(&mut self, status: NodeStatus) {
        match status {
            NodeStatus::Success => self.success += 1,
            NodeStatus::Failure => self.failure += 1,
            NodeStatus::Running => {}
        }
    }

    /// Runs finished, either way.
    pub fn total(&self) -> u64 {
        self.success + self.failure
    }
}

/// The executor's report on `/behavior/status`, after every batch of ticks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BehaviorStatus {
    /// The behavior running.
    pub behavior: String,
    /// What the executor is doing.
    pub state: ExecutorState,
    /// What the root returned last; `null` before the first tick and after a halt.
    pub status: Option<NodeStatus>,
    /// Ticks so far.
    pub tick: u64,
    /// The last load or reload error, rendered; `null` when the last one succeeded.
    pub error: Option<String>,
    /// Every node's last status.
    pub tree: Option<TreeSnapshot>,
    /// Messages the executor's subscriptions lost because it fell behind, in all (each loss
    /// is also logged).
    #[serde(default)]
    pub dropped: u64,
    /// How often the root has finished, successes and failures apart.
    #[serde(default)]
    pub completions: Completions,
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn control_commands_have_a_pinned_wire_format() {
        let cases = [
            (BehaviorControl::Enable, json!({"command": "enable"})),
            (BehaviorControl::Disable, json!({"command": "disable"})),
            (BehaviorControl::Interrupt, json!({"command": "interrupt"})),
            (BehaviorControl::Resume, json!({"command": "resume"})),
            (BehaviorControl::Reload, json!({"command": "reload"})),
            (
                BehaviorControl::Load {
                    behavior: "patrol".into(),
                },
                json!({"command": "load", "behavior": "patrol"}),
            ),
        ];
        for (command, wire) in cases {
            assert_eq!(serde_json::to_value(&command).unwrap(), wire);
            assert_eq!(
                serde_json::from_value::<BehaviorControl>(wire).unwrap(),
                command
            );
        }
        assert_eq!(
            serde_json::from_value::<BehaviorControl>(json!("reload")).unwrap(),
            BehaviorControl::Reload
        );
        assert!(serde_json::from_value::<BehaviorControl>(json!("load")).is_err());
        assert!(serde_json::from_value::<BehaviorControl>(json!({"command": "explode"})).is_err());
        assert!(serde_json::from_value::<BehaviorControl>(json!({"command": "load"})).is_err());
        // A member the command does not have is a mistake (a typo), not ignored.
        for typo in [
            json!({"command": "enable", "behaviour": "patrol"}),
            json!({"command": "load", "behavior": "patrol", "now": true}),
        ] {
            assert!(
                serde_json::from_value::<BehaviorControl>(typo.clone()).is_err(),
                "{typo}"
            );
        }
    }

    #[test]
    fn status_report_has_a_pinned_wire_format() {
        let status = BehaviorStatus {
            behavior: "explore".into(),
            state: ExecutorState::Running,
            status: Some(NodeStatus::Running),
            tick: 7,
            error: None,
            tree: None,
            dropped: 3,
            completions: Completions {
                success: 2,
                failure: 1,
            },
        };
        assert_eq!(
            serde_json::to_value(&status).unwrap(),
            json!({"behavior": "explore", "state": "running", "status": "running", "tick": 7, "error": null, "tree": null, "dropped": 3, "completions": {"success": 2, "failure": 1}})
        );
        // A report from before `completions` existed still reads.
        let old = json!({"behavior": "explore", "state": "finished", "status": "success", "tick": 7, "error": null, "tree": null});
        let old: BehaviorStatus = serde_json::from_value(old).unwrap();
        assert_eq!((old.dropped, old.completions), (0, Completions::default()));
    }
}
