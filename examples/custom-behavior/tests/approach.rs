//! The custom `approach` action, ticked inside a tree against a simulated clock and a test
//! subscriber on `/motor/cmd_vel`.

use std::path::Path;
use std::time::Duration;

use mecha10_behavior_runtime::{
    register_builtin_actions, BehaviorLoader, NodeRegistry, NodeStatus,
};
use mecha10_core::messages::{ObstacleDistance, Twist};
use mecha10_core::{Clock, Context};

fn loader() -> BehaviorLoader {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    custom_behaviors::register_custom_behaviors(&mut registry);
    BehaviorLoader::new(registry)
}

#[tokio::test]
async fn approach_drives_until_the_wall_is_near_then_the_tree_turns_away() -> anyhow::Result<()> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("behaviors/approach_then_turn.json");
    let mut behavior = loader().load_from_file(&path)?;
    let clock = Clock::simulated();
    let ctx = Context::builder("my-behavior-executor")
        .clock(clock.clone())
        .build()
        .await?;
    let mut motor = ctx.subscribe::<Twist>("/motor/cmd_vel").await?;
    let step = Duration::from_millis(500);

    let mut statuses = Vec::new();
    for distance in [2.0, 1.2, 0.6, 0.3, 0.3, 0.3, 0.3] {
        ctx.publish_to("/sensors/obstacle", &ObstacleDistance { distance })
            .await?;
        statuses.push(behavior.tick(&ctx).await?);
        clock.advance(step);
    }
    use NodeStatus::{Running, Success};
    assert_eq!(
        statuses,
        [Running, Running, Running, Running, Running, Running, Success]
    );
    let mut commands = Vec::new();
    while let Some(twist) = motor.try_recv() {
        let twist = twist?;
        commands.push((twist.linear, twist.angular));
    }
    assert_eq!(
        commands,
        [
            (0.2, 0.0), // approaching: 2.0 m, 1.2 m, 0.6 m
            (0.2, 0.0),
            (0.2, 0.0),
            (0.0, 0.0), // 0.3 m: approach stops and succeeds...
            (0.0, 1.0), // ...and the move turns away in the same tick, for 1.5 s
            (0.0, 1.0),
            (0.0, 1.0),
            (0.0, 0.0), // the finished move commands zero
        ]
    );
    Ok(())
}

#[tokio::test]
async fn a_halted_approach_commands_zero() -> anyhow::Result<()> {
    let text = r#"{"root": {"type": "timeout", "timeout_secs": 1.0,
        "child": {"type": "node", "node": "approach", "config": {"speed": 0.3}}}}"#;
    let mut behavior = loader().load_from_str("halt.json", text)?;
    let clock = Clock::simulated();
    let ctx = Context::builder("test")
        .clock(clock.clone())
        .build()
        .await?;
    let mut motor = ctx.subscribe::<Twist>("/motor/cmd_vel").await?;
    assert_eq!(behavior.tick(&ctx).await?, NodeStatus::Running);
    clock.advance(Duration::from_secs(1));
    assert_eq!(behavior.tick(&ctx).await?, NodeStatus::Failure, "timed out");
    assert_eq!(
        motor.try_recv().transpose()?,
        Some(Twist {
            linear: 0.3,
            angular: 0.0
        })
    );
    assert_eq!(
        motor.try_recv().transpose()?,
        Some(Twist::ZERO),
        "halted: stopped"
    );
    Ok(())
}

#[test]
fn a_bad_config_is_reported_at_the_node() {
    let text = r#"{"root": {"type": "node", "node": "approach", "config": {"sped": 0.3}}}"#;
    let error = loader()
        .load_from_str("bad.json", text)
        .unwrap_err()
        .to_string();
    assert!(
        error.starts_with("bad.json:1:57: root.config: action `approach` rejected its config: unknown field `sped`"),
        "{error}"
    );
}
