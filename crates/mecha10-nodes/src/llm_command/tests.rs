//! The node's decisions without a network: what a command's answer starts, stops and says.
//! The wire (a chat-completions server, the bus, the simulated robot) is tested end to end in
//! `crates/mecha10-cli/tests/llm.rs`.

use std::time::Duration;

use mecha10_core::config::Environment;
use serde_json::json;

use super::*;

async fn node(config: LlmCommandConfig) -> LlmCommand {
    LlmCommand::init(config).await.unwrap()
}

fn asked(command: &str) -> Pending {
    Pending {
        command: command.into(),
        asked_at: Instant::now(),
        answer: tokio::spawn(async { Err::<String, String>(String::new()) }),
    }
}

/// The routes of the node's default topics, which a context without a `topics` field has.
fn routes() -> Routes {
    Routes::of(&LlmCommand::default_topics(), &default_topics()).unwrap()
}

fn local() -> LlmCommandConfig {
    LlmCommandConfig {
        base_url: Some("http://127.0.0.1:9/v1".into()),
        ..Default::default()
    }
}

#[tokio::test]
async fn a_move_starts_a_motion_that_ends_after_its_duration() {
    let node = node(local()).await;
    let mut motion = None;
    let now = Duration::from_secs(5);
    let response = node.settle(
        &asked("forward"),
        Ok(
            r#"{"reply": "going", "action": {"type": "move", "linear": 0.3, "duration_secs": 2}}"#
                .into(),
        ),
        now,
        None,
        &mut motion,
        &routes(),
    );
    assert!(response.ok, "{response:?}");
    assert_eq!(response.drove_on.as_deref(), Some(topics::CMD_VEL));
    let motion = motion.unwrap();
    assert_eq!(motion.until, Duration::from_secs(7));
    assert_eq!(
        motion.twist,
        Twist {
            linear: 0.3,
            angular: 0.0
        }
    );
    assert_eq!(motion.route, Route::Motor);
}

#[tokio::test]
async fn teleop_heard_lately_takes_the_moves_and_an_error_moves_nothing() {
    let node = node(local()).await;
    let now = Duration::from_secs(10);
    let mut motion = None;
    let response = node.settle(
        &asked("spin"),
        Ok(r#"{"action": {"type": "move", "linear": 0, "angular": 5, "duration_secs": 1}}"#.into()),
        now,
        Some(Duration::from_secs(8)),
        &mut motion,
        &routes(),
    );
    assert_eq!(response.drove_on.as_deref(), Some(topics::TELEOP_CMD));
    assert_eq!(
        response.notes.len(),
        1,
        "clamped to 1 rad/s: {:?}",
        response.notes
    );
    assert_eq!(motion.as_ref().map(|m| m.twist.angular), Some(1.0));
    // Teleop silent for more than 3 s: the motor.
    assert_eq!(node.route(Some(Duration::from_secs(6)), now), Route::Motor);

    let before = motion.clone();
    let response = node.settle(
        &asked("dance"),
        Err("the LLM server answered HTTP 500".into()),
        now,
        None,
        &mut motion,
        &routes(),
    );
    assert!(!response.ok);
    assert_eq!(
        response.error.as_deref(),
        Some("the LLM server answered HTTP 500")
    );
    assert_eq!(response.action, None);
    assert_eq!(motion, before, "an error changes no motion");
}

#[tokio::test]
async fn a_stop_ends_the_motion_on_its_route() {
    let node = node(local()).await;
    let mut motion = Some(Motion {
        twist: Twist {
            linear: 0.2,
            angular: 0.0,
        },
        until: Duration::from_secs(100),
        next: Duration::ZERO,
        route: Route::Teleop,
    });
    let response = node.settle(
        &asked("stop"),
        Ok(r#"{"reply": "stopping", "action": {"type": "stop"}}"#.into()),
        Duration::from_secs(1),
        None,
        &mut motion,
        &routes(),
    );
    assert_eq!(motion, None);
    assert_eq!(
        node.stopped_route(&response, None, Duration::from_secs(1), &routes()),
        Some(Route::Teleop)
    );
}

#[tokio::test]
async fn a_remapped_cmd_vel_is_where_moves_go_and_what_the_response_names() {
    let node = node(local()).await;
    let table = TopicsConfig::new(&[("cmd_vel", "/robot2/cmd_vel")], &[]);
    let routes = Routes::of(&table, &default_topics()).unwrap();
    let now = Duration::from_secs(1);
    let mut motion = None;
    let answer = r#"{"action": {"type": "move", "linear": 0.2, "duration_secs": 5}}"#;
    let response = node.settle(
        &asked("forward"),
        Ok(answer.into()),
        now,
        None,
        &mut motion,
        &routes,
    );
    assert_eq!(response.drove_on.as_deref(), Some("/robot2/cmd_vel"));
    let stop = r#"{"action": {"type": "stop"}}"#;
    let response = node.settle(
        &asked("stop"),
        Ok(stop.into()),
        now,
        None,
        &mut motion,
        &routes,
    );
    assert_eq!(response.drove_on.as_deref(), Some("/robot2/cmd_vel"));
    assert_eq!(
        node.stopped_route(&response, None, now, &routes),
        Some(Route::Motor)
    );
}

#[test]
fn commands_come_as_text_objects_strings_or_messages() {
    assert_eq!(command_text(&json!({"text": "go"})).as_deref(), Some("go"));
    assert_eq!(command_text(&json!("go")).as_deref(), Some("go"));
    assert_eq!(
        command_text(&json!({"message": "go #1", "count": 1})).as_deref(),
        Some("go #1")
    );
    assert_eq!(command_text(&json!({"text": " "})), None);
    assert_eq!(command_text(&json!(3)), None);
}

#[test]
fn the_motor_config_gives_the_limits_unless_the_node_sets_them() {
    let dir = tempfile::tempdir().unwrap();
    let config = LlmCommandConfig::default();
    let defaults = config.limits(dir.path(), Environment::Dev).unwrap();
    assert_eq!(
        (defaults.max_linear_vel, defaults.max_angular_vel),
        (0.5, 1.0)
    );

    let motor = dir.path().join("configs/nodes/@mecha10/motor");
    std::fs::create_dir_all(&motor).unwrap();
    std::fs::write(
        motor.join("config.json"),
        r#"{"dev": {"max_linear_vel": 0.8, "max_angular_vel": 1.5}, "production": {}}"#,
    )
    .unwrap();
    let from_motor = config.limits(dir.path(), Environment::Dev).unwrap();
    assert_eq!(
        (from_motor.max_linear_vel, from_motor.max_angular_vel),
        (0.8, 1.5)
    );
    let own = LlmCommandConfig {
        max_linear_vel: Some(SpeedLimit::literal(0.1)),
        ..Default::default()
    };
    let mixed = own.limits(dir.path(), Environment::Dev).unwrap();
    assert_eq!((mixed.max_linear_vel, mixed.max_angular_vel), (0.1, 1.5));

    std::fs::write(
        motor.join("config.json"),
        r#"{"dev": {"max_linear_vel": "fast"}, "production": {}}"#,
    )
    .unwrap();
    let e = format!(
        "{:#}",
        config.limits(dir.path(), Environment::Dev).unwrap_err()
    );
    assert!(
        e.contains("configs/nodes/@mecha10/motor/config.json:1:28: dev.max_linear_vel"),
        "{e}"
    );
}

#[test]
fn config_mistakes_are_field_errors() {
    let cases = [
        (json!({"llm_model": ""}), "llm_model"),
        (json!({"base_url": "localhost:11434"}), "base_url"),
        (json!({"max_tokens": 0}), "max_tokens"),
        (json!({"api_key_env": "sk-abc"}), "api_key_env"),
    ];
    for (value, field) in cases {
        let config: LlmCommandConfig = serde_json::from_value(value).unwrap();
        let e = config.check().unwrap_err().to_string();
        assert!(e.starts_with(field), "{e}");
    }
    let e = serde_json::from_value::<LlmCommandConfig>(json!({"temperature": 3})).unwrap_err();
    assert!(e.to_string().contains("from 0 to 2"), "{e}");
    let e = serde_json::from_value::<LlmCommandConfig>(json!({"api_key": "sk-x"})).unwrap_err();
    assert!(e.to_string().contains("unknown field `api_key`"), "{e}");
}

/// The spec's section, as its "LLM Command Processing" prints it: `topics` flat.
fn spec_section() -> Value {
    json!({
        "provider": "openai",
        "llm_model": "gpt-4o-mini",
        "temperature": 0.7,
        "topics": { "command_in": "/ai/command", "response_out": "/ai/response" }
    })
}

/// `command_in` (subscribed) and `response_out` (published) of a decoded section.
fn command_topics(config: &LlmCommandConfig) -> [Option<&str>; 2] {
    [
        config
            .topics
            .subscribe_path("command_in")
            .map(|p| p.as_str()),
        config
            .topics
            .publish_path("response_out")
            .map(|p| p.as_str()),
    ]
}

#[test]
fn the_spec_file_decodes_and_keeps_its_flat_topics() {
    let dev: LlmCommandConfig = serde_json::from_value(spec_section()).unwrap();
    assert_eq!(dev.llm_model, "gpt-4o-mini");
    assert_eq!(
        command_topics(&dev),
        [Some("/ai/command"), Some("/ai/response")]
    );
    // Flat entries stay flat: a table reads them either way round.
    assert_eq!(dev.topics.named.len(), 2, "{:?}", dev.topics);
    // The node runs them over its defaults, which give each its direction.
    let table = dev.topics.clone().with_defaults(&default_topics());
    assert!(Routes::of(&table, &default_topics()).is_ok());
}

#[test]
fn add_writes_the_common_topics_form_which_decodes_to_the_spec_files_topics() {
    let file = default_config_file();
    assert_eq!(
        file["dev"]["topics"],
        json!({
            "publishes": [{ "response_out": "/ai/response" }],
            "subscribes": [{ "command_in": "/ai/command" }]
        })
    );
    let dev: LlmCommandConfig = serde_json::from_value(file["dev"].clone()).unwrap();
    let spec: LlmCommandConfig = serde_json::from_value(spec_section()).unwrap();
    assert_eq!(command_topics(&dev), command_topics(&spec));
    assert_eq!(
        (dev.topics.publishes.len(), dev.topics.subscribes.len()),
        (1, 1),
        "{:?}",
        dev.topics
    );
    // Apart from where the two entries were written, the sections are the same.
    let without_topics = |mut c: LlmCommandConfig| {
        c.topics = TopicsConfig::default();
        c
    };
    assert_eq!(without_topics(dev), without_topics(spec));
    let production: LlmCommandConfig = serde_json::from_value(file["production"].clone()).unwrap();
    assert_eq!(
        (production.llm_model.as_str(), production.temperature.get()),
        ("gpt-4o", 0.5)
    );
    assert_eq!(file["production"]["topics"], file["dev"]["topics"]);
}

#[test]
fn behaviors_are_the_json_files_of_the_directory() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["wander.json", "patrol.json", "notes.txt"] {
        std::fs::write(dir.path().join(name), "{}").unwrap();
    }
    std::fs::create_dir(dir.path().join("sub.json")).unwrap();
    assert_eq!(behavior_names(dir.path()), ["patrol", "wander"]);
    assert!(behavior_names(&dir.path().join("missing")).is_empty());
}
