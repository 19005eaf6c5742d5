use std::time::Duration;

use mecha10_core::messages::{EStop, TeleopCommand, TeleopStatus, Twist};
use mecha10_core::testing::NodeHarness;
use mecha10_core::NodeImpl;

use super::mux::Mux;
use super::*;

fn twist(linear: f64) -> Twist {
    Twist {
        linear,
        angular: 0.0,
    }
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

#[test]
fn a_higher_priority_source_wins() {
    let mut mux = Mux::new(TeleopConfig::default().sources);
    let behavior = mux.index_of("behavior").unwrap();
    let keyboard = mux.index_of("keyboard").unwrap();
    mux.command(behavior, secs(0.0), twist(0.1));
    assert_eq!(mux.decide(secs(0.0)).output, twist(0.1));
    mux.command(keyboard, secs(0.1), twist(0.3));
    let decision = mux.decide(secs(0.2));
    assert_eq!(
        (decision.output, decision.active),
        (twist(0.3), Some(keyboard))
    );
    // The lower one speaking again does not take over.
    mux.command(behavior, secs(0.3), twist(0.1));
    assert_eq!(mux.decide(secs(0.3)).output, twist(0.3));
}

#[test]
fn a_silent_source_times_out_and_a_lower_one_takes_over() {
    let mut mux = Mux::new(TeleopConfig::default().sources);
    let joystick = mux.index_of("joystick").unwrap();
    let llm = mux.index_of("llm").unwrap();
    mux.command(llm, secs(0.0), twist(0.1));
    mux.command(joystick, secs(0.0), twist(0.4));
    assert_eq!(mux.decide(secs(0.499)).output, twist(0.4));
    assert_eq!(mux.next_expiry(secs(0.1)), Some(secs(0.5)));
    // The joystick's timeout is 0.5 s, the llm's 1 s.
    assert_eq!(mux.decide(secs(0.5)).active, Some(llm));
    assert_eq!(mux.decide(secs(0.5)).output, twist(0.1));
    let idle = mux.decide(secs(1.0));
    assert_eq!((idle.output, idle.active), (Twist::ZERO, None));
}

#[test]
fn estop_wins_over_everything_and_a_release_needs_a_fresh_command() {
    let mut mux = Mux::new(TeleopConfig::default().sources);
    let keyboard = mux.index_of("keyboard").unwrap();
    mux.command(keyboard, secs(0.0), twist(0.5));
    mux.set_estop(true);
    mux.command(keyboard, secs(0.1), twist(0.5));
    let held = mux.decide(secs(0.1));
    assert_eq!(
        (held.output, held.estop, held.active),
        (Twist::ZERO, true, None)
    );
    mux.set_estop(false);
    assert_eq!(
        mux.decide(secs(0.2)).output,
        Twist::ZERO,
        "no stale command"
    );
    mux.command(keyboard, secs(0.3), twist(0.2));
    assert_eq!(mux.decide(secs(0.3)).output, twist(0.2));
}

#[test]
fn config_mistakes_name_the_field() {
    let mut config = TeleopConfig::default();
    config.sources[1].priority = 100;
    let error = config.check().unwrap_err().to_string();
    assert_eq!(
        error,
        "sources.1.priority: priority 100 is taken by another source; each source needs its own"
    );
    let mut config = TeleopConfig::default();
    config.sources[2].name = "keyboard".into();
    assert!(config
        .check()
        .unwrap_err()
        .to_string()
        .starts_with("sources.2.name"));
    let mut config = TeleopConfig::default();
    config.sources[0].topic = Some("keys".into());
    assert!(config
        .check()
        .unwrap_err()
        .to_string()
        .starts_with("sources.0.topic"));
    let config = TeleopConfig {
        sources: vec![],
        ..Default::default()
    };
    assert!(config.check().is_err());
}

#[test]
fn wire_formats_are_pinned() {
    let command: TeleopCommand =
        serde_json::from_str(r#"{"source": "keyboard", "linear": 0.2, "angular": -0.1}"#).unwrap();
    assert_eq!(command.source, "keyboard");
    let estop: EStop = serde_json::from_str(r#"{"engaged": true}"#).unwrap();
    assert!(estop.engaged);
    let mut mux = Mux::new(vec![SourceConfig::new("keyboard", 1, 0.5)]);
    mux.command(0, secs(1.0), twist(0.2));
    let status = serde_json::to_value(mux.status(secs(1.25), twist(0.2))).unwrap();
    assert_eq!(
        status,
        serde_json::json!({
            "timestamp": 1.25,
            "active": "keyboard",
            "estop": false,
            "output": {"linear": 0.2, "angular": 0.0},
            "sources": [{"name": "keyboard", "priority": 1, "live": true, "last_heard_secs": 0.25}]
        })
    );
}

/// Teleop in its harness; its first status says it is up and subscribed.
async fn teleop(config: TeleopConfig) -> NodeHarness<Teleop> {
    let teleop = Teleop::init(config).await.unwrap();
    let mut h = NodeHarness::builder().node(teleop).start().await.unwrap();
    h.next::<TeleopStatus>("status").await.unwrap();
    h
}

async fn say(h: &mut NodeHarness<Teleop>, source: &str, linear: f64) {
    let command = TeleopCommand {
        source: source.into(),
        linear,
        angular: 0.0,
    };
    h.input("cmd", &command).await.unwrap();
}

async fn estop(h: &mut NodeHarness<Teleop>, engaged: bool) {
    h.input("estop", &EStop { engaged }).await.unwrap();
}

async fn next_cmd_vel(h: &mut NodeHarness<Teleop>) -> Twist {
    h.next("cmd_vel").await.unwrap()
}

async fn status_where(
    h: &mut NodeHarness<Teleop>,
    wanted: impl Fn(&TeleopStatus) -> bool,
) -> TeleopStatus {
    h.next_where("status", wanted).await.unwrap()
}

fn drain_cmd_vel(h: &mut NodeHarness<Teleop>) -> Vec<Twist> {
    h.take("cmd_vel").unwrap()
}

#[tokio::test]
async fn through_the_bus_the_keyboard_beats_the_behavior_and_then_times_out() {
    let mut h = teleop(TeleopConfig::default()).await;
    say(&mut h, "behavior", 0.1).await;
    assert_eq!(next_cmd_vel(&mut h).await, twist(0.1));
    say(&mut h, "keyboard", 0.3).await;
    assert_eq!(next_cmd_vel(&mut h).await, twist(0.3));
    let status = status_where(&mut h, |s| s.active.as_deref() == Some("keyboard")).await;
    assert!(status
        .sources
        .iter()
        .all(|s| s.live == (s.name == "keyboard" || s.name == "behavior")));

    // The behavior keeps talking; the keyboard goes silent for longer than its 0.5 s.
    h.advance(secs(0.3)).await.unwrap();
    assert!(drain_cmd_vel(&mut h).iter().all(|t| *t == twist(0.3)));
    say(&mut h, "behavior", 0.1).await;
    h.advance(secs(0.25)).await.unwrap();
    let status = status_where(&mut h, |s| s.active.as_deref() == Some("behavior")).await;
    assert_eq!(status.output, twist(0.1));
    assert_eq!(drain_cmd_vel(&mut h).last(), Some(&twist(0.1)));

    // All silent from the behavior's timeout at 0.8 s: zero once, then quiet.
    h.advance(secs(1.0)).await.unwrap();
    status_where(&mut h, |s| s.active.is_none()).await;
    let sent = drain_cmd_vel(&mut h);
    assert_eq!(sent.last(), Some(&Twist::ZERO), "{sent:?}");
    assert!(sent[..sent.len() - 1].iter().all(|t| *t == twist(0.1)));
    let zero_at = h.recorded("cmd_vel").unwrap().last().unwrap().at;
    assert!((zero_at.as_secs_f64() - 0.8).abs() < 1e-9, "{zero_at:?}");
    h.advance(secs(5.0)).await.unwrap();
    status_where(&mut h, |s| s.timestamp >= 5.5).await;
    assert_eq!(drain_cmd_vel(&mut h), vec![]);
    h.stop().await.unwrap();
}

#[tokio::test]
async fn through_the_bus_estop_holds_zero_until_released() {
    let mut h = teleop(TeleopConfig::default()).await;
    say(&mut h, "keyboard", 0.5).await;
    assert_eq!(next_cmd_vel(&mut h).await, twist(0.5));
    estop(&mut h, true).await;
    assert_eq!(next_cmd_vel(&mut h).await, Twist::ZERO);
    say(&mut h, "keyboard", 0.5).await;
    say(&mut h, "joystick", 0.5).await;
    status_where(&mut h, |s| {
        s.estop && s.sources.iter().filter(|x| x.live).count() == 2
    })
    .await;
    // Zero is repeated at `rate_hz` while the e-stop holds, never the sources' commands.
    for _ in 0..3 {
        h.advance(secs(0.05)).await.unwrap();
        let sent = drain_cmd_vel(&mut h);
        assert!(
            !sent.is_empty() && sent.iter().all(|t| *t == Twist::ZERO),
            "{sent:?}"
        );
    }
    estop(&mut h, false).await;
    let released = status_where(&mut h, |s| !s.estop).await;
    assert_eq!(released.active, None);
    say(&mut h, "joystick", 0.2).await;
    let status = status_where(&mut h, |s| s.active.as_deref() == Some("joystick")).await;
    assert_eq!(status.output, twist(0.2));
    assert_eq!(drain_cmd_vel(&mut h).last(), Some(&twist(0.2)));
    h.stop().await.unwrap();
}

#[tokio::test]
async fn a_source_topic_carries_plain_twists() {
    let mut config = TeleopConfig::default();
    config.sources[3].topic = Some("/teleop/behavior".into());
    let mut h = teleop(config).await;
    h.input("/teleop/behavior", &twist(0.25)).await.unwrap();
    assert_eq!(next_cmd_vel(&mut h).await, twist(0.25));
    let status = status_where(&mut h, |s| s.active.as_deref() == Some("behavior")).await;
    assert_eq!(status.output, twist(0.25));
    h.stop().await.unwrap();
}

#[test]
fn the_build_check_locates_a_shared_priority_in_the_file() {
    let text = "{\"dev\": {\"sources\": [\n  {\"name\": \"keyboard\", \"priority\": 5},\n  {\"name\": \"joystick\", \"priority\": 5}\n]}, \"production\": {}}";
    let config = mecha10_core::config::ResolvedConfig {
        file: "teleop.json".into(),
        document: std::sync::Arc::new(mecha10_jsonc::Document::parse("teleop.json", text).unwrap()),
        section: mecha10_jsonc::JsonPath::root().key("dev"),
        environment: mecha10_core::config::Environment::Dev,
    };
    let check = crate::framework_node("teleop").unwrap().check_config;
    let error = check(std::path::Path::new("."), config.environment, Some(&config))
        .unwrap_err()
        .to_string();
    assert!(
        error.starts_with("teleop.json:3:36: dev.sources[1].priority: priority 5 is taken"),
        "{error}"
    );
    check(
        std::path::Path::new("."),
        mecha10_core::config::Environment::Dev,
        None,
    )
    .unwrap();
}
