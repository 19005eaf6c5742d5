//! What the model is asked to answer, and how an answer becomes something the robot may do:
//! parsed strictly, checked, and clamped to the limits.

use serde::{Deserialize, Serialize};

/// One thing the robot does for a command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum LlmAction {
    /// Drive at `linear` m/s and `angular` rad/s for `duration_secs`, then stop.
    Move {
        /// Forward speed, m/s (negative is backwards).
        linear: f64,
        /// Turn rate, rad/s, positive to the left.
        #[serde(default)]
        angular: f64,
        /// How long, seconds.
        duration_secs: f64,
    },
    /// Stop moving.
    Stop,
    /// Run the behavior tree `behaviors/<name>.json`.
    Behavior {
        /// The file name without `.json`.
        name: String,
    },
    /// Only answer.
    None,
}

/// The model's whole answer: `{"reply": "...", "action": {...}}`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct Answer {
    #[serde(default)]
    reply: Option<String>,
    #[serde(default)]
    action: Option<LlmAction>,
}

/// What the robot may do at most.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Limits {
    pub(crate) max_linear_vel: f64,
    pub(crate) max_angular_vel: f64,
    pub(crate) max_duration_secs: f64,
}

/// An answer made safe: the action to run, the reply, and what was changed to make it so.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Decided {
    pub(crate) reply: Option<String>,
    pub(crate) action: LlmAction,
    pub(crate) notes: Vec<String>,
}

/// Turns the model's text into an action within `limits`. `behaviors` are the names a
/// `behavior` action may give. An answer that is not the asked-for JSON, an unknown action,
/// a number that is not finite, or a behavior that does not exist is an error: the robot
/// does nothing for it.
pub(crate) fn decide(text: &str, limits: &Limits, behaviors: &[String]) -> Result<Decided, String> {
    let json = strip_fences(text);
    let answer: Answer = serde_json::from_str(json).map_err(|e| {
        format!(
            "the model's answer is not the asked-for JSON ({e}): {}",
            excerpt(text, 200)
        )
    })?;
    let mut notes = Vec::new();
    let action = match answer.action.unwrap_or(LlmAction::None) {
        LlmAction::Move {
            linear,
            angular,
            duration_secs,
        } => {
            for (name, value) in [
                ("linear", linear),
                ("angular", angular),
                ("duration_secs", duration_secs),
            ] {
                if !value.is_finite() {
                    return Err(format!(
                        "the model's move has a {name} that is not a number"
                    ));
                }
            }
            if duration_secs <= 0.0 {
                return Err(format!(
                    "the model's move lasts {duration_secs} s; a move needs a positive duration_secs"
                ));
            }
            LlmAction::Move {
                linear: clamp("linear", linear, limits.max_linear_vel, "m/s", &mut notes),
                angular: clamp(
                    "angular",
                    angular,
                    limits.max_angular_vel,
                    "rad/s",
                    &mut notes,
                ),
                duration_secs: clamp(
                    "duration_secs",
                    duration_secs,
                    limits.max_duration_secs,
                    "s",
                    &mut notes,
                ),
            }
        }
        LlmAction::Behavior { name } => {
            if !behaviors.iter().any(|b| b == &name) {
                let known = if behaviors.is_empty() {
                    "there are none in behaviors/".to_owned()
                } else {
                    format!("known: {}", behaviors.join(", "))
                };
                return Err(format!(
                    "the model asked for behavior `{name}`, which is not in behaviors/ ({known})"
                ));
            }
            LlmAction::Behavior { name }
        }
        other => other,
    };
    let reply = answer.reply.filter(|r| !r.trim().is_empty());
    if reply.is_none() && action == LlmAction::None {
        return Err(format!(
            "the model's answer has neither a reply nor an action: {}",
            excerpt(text, 200)
        ));
    }
    Ok(Decided {
        reply,
        action,
        notes,
    })
}

/// `value` within `±limit`, saying so in `notes` when it was not.
fn clamp(name: &str, value: f64, limit: f64, unit: &str, notes: &mut Vec<String>) -> f64 {
    let clamped = value.clamp(-limit, limit);
    if clamped != value {
        notes.push(format!(
            "{name} {value} {unit} is over the limit; clamped to {clamped} {unit}"
        ));
    }
    clamped
}

/// A ```` ```json ... ``` ```` fence around the JSON, as some local models write, taken off.
fn strip_fences(text: &str) -> &str {
    let trimmed = text.trim();
    let Some(rest) = trimmed.strip_prefix("```") else {
        return trimmed;
    };
    let rest = rest.strip_prefix("json").unwrap_or(rest);
    rest.strip_suffix("```").unwrap_or(rest).trim()
}

/// The first `max` characters of `text`, on one line.
pub(crate) fn excerpt(text: &str, max: usize) -> String {
    let line: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
    match line.char_indices().nth(max) {
        Some((at, _)) => format!("{}…", &line[..at]),
        None => line,
    }
}

/// The system prompt: the robot, the answer format, the limits and the behaviors.
pub(crate) fn system_prompt(limits: &Limits, behaviors: &[String], extra: Option<&str>) -> String {
    let behaviors = if behaviors.is_empty() {
        "(none)".to_owned()
    } else {
        behaviors.join(", ")
    };
    let mut prompt = format!(
        "You control a small wheeled robot. Answer every message with one JSON object and \
         nothing else:\n\
         {{\"reply\": \"<a short answer for the user>\", \"action\": <one action>}}\n\
         The action is one of:\n\
         {{\"type\": \"move\", \"linear\": <m/s, negative is backwards>, \"angular\": <rad/s, \
         positive turns left>, \"duration_secs\": <seconds>}}\n\
         {{\"type\": \"stop\"}}\n\
         {{\"type\": \"behavior\", \"name\": \"<one of the behaviors>\"}}\n\
         {{\"type\": \"none\"}} (only answer)\n\
         Limits: |linear| <= {} m/s, |angular| <= {} rad/s, duration_secs <= {}.\n\
         Behaviors: {behaviors}.",
        limits.max_linear_vel, limits.max_angular_vel, limits.max_duration_secs
    );
    if let Some(extra) = extra.filter(|e| !e.trim().is_empty()) {
        prompt.push('\n');
        prompt.push_str(extra);
    }
    prompt
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits {
            max_linear_vel: 0.5,
            max_angular_vel: 1.0,
            max_duration_secs: 10.0,
        }
    }

    fn behaviors() -> Vec<String> {
        vec!["patrol".into(), "wander".into()]
    }

    #[test]
    fn a_move_within_limits_is_taken_as_it_is() {
        let decided = decide(
            r#"{"reply": "driving", "action": {"type": "move", "linear": 0.2, "angular": -0.5, "duration_secs": 2}}"#,
            &limits(),
            &behaviors(),
        )
        .unwrap();
        assert_eq!(
            decided.action,
            LlmAction::Move {
                linear: 0.2,
                angular: -0.5,
                duration_secs: 2.0
            }
        );
        assert_eq!(decided.reply.as_deref(), Some("driving"));
        assert!(decided.notes.is_empty());
    }

    #[test]
    fn over_limit_numbers_are_clamped_and_said() {
        let decided = decide(
            r#"{"action": {"type": "move", "linear": -3, "angular": 9, "duration_secs": 60}}"#,
            &limits(),
            &[],
        )
        .unwrap();
        assert_eq!(
            decided.action,
            LlmAction::Move {
                linear: -0.5,
                angular: 1.0,
                duration_secs: 10.0
            }
        );
        assert_eq!(decided.notes.len(), 3, "{:?}", decided.notes);
        assert!(decided.notes[0].contains("linear -3 m/s is over the limit; clamped to -0.5"));
    }

    #[test]
    fn fenced_json_is_read_and_prose_is_refused() {
        let fenced = "```json\n{\"reply\": \"hi\", \"action\": {\"type\": \"none\"}}\n```";
        assert_eq!(
            decide(fenced, &limits(), &[]).unwrap().reply.as_deref(),
            Some("hi")
        );
        let e = decide("Sure! I will drive forward.", &limits(), &[]).unwrap_err();
        assert!(
            e.starts_with("the model's answer is not the asked-for JSON"),
            "{e}"
        );
        assert!(e.ends_with("Sure! I will drive forward."), "{e}");
    }

    #[test]
    fn unknown_actions_behaviors_and_bad_durations_are_errors() {
        let e = decide(r#"{"action": {"type": "fly"}}"#, &limits(), &[]).unwrap_err();
        assert!(e.contains("unknown variant `fly`"), "{e}");
        let e = decide(
            r#"{"action": {"type": "behavior", "name": "dance"}}"#,
            &limits(),
            &behaviors(),
        )
        .unwrap_err();
        assert!(
            e.contains("`dance`, which is not in behaviors/ (known: patrol, wander)"),
            "{e}"
        );
        let e = decide(
            r#"{"action": {"type": "move", "linear": 0.1, "duration_secs": 0}}"#,
            &limits(),
            &[],
        )
        .unwrap_err();
        assert!(e.contains("needs a positive duration_secs"), "{e}");
        let e = decide(r#"{"reply": " "}"#, &limits(), &[]).unwrap_err();
        assert!(e.contains("neither a reply nor an action"), "{e}");
    }

    #[test]
    fn a_known_behavior_and_a_stop_pass() {
        let decided = decide(
            r#"{"reply": "ok", "action": {"type": "behavior", "name": "patrol"}}"#,
            &limits(),
            &behaviors(),
        )
        .unwrap();
        assert_eq!(
            decided.action,
            LlmAction::Behavior {
                name: "patrol".into()
            }
        );
        let stop = decide(r#"{"action": {"type": "stop"}}"#, &limits(), &[]).unwrap();
        assert_eq!((stop.action, stop.reply), (LlmAction::Stop, None));
    }

    #[test]
    fn the_prompt_names_the_limits_and_behaviors() {
        let prompt = system_prompt(&limits(), &behaviors(), Some("Be brief."));
        assert!(prompt.contains("|linear| <= 0.5 m/s, |angular| <= 1 rad/s, duration_secs <= 10"));
        assert!(prompt.contains("Behaviors: patrol, wander."));
        assert!(prompt.ends_with("Be brief."));
    }
}
