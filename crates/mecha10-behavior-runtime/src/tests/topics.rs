//! The motion actions' topics go through the ticking context's topic table.

use mecha10_core::messaging::TopicPath;
use mecha10_core::TopicsConfig;
use serde_json::json;

use super::*;

/// A context whose table publishes `cmd_vel` on `/robot2/cmd_vel`, and receivers on that
/// topic and on `/motor/cmd_vel`.
async fn remapped(h: &Harness) -> (Context, Receiver<Twist>, Receiver<Twist>) {
    let ctx = Context::builder("executor")
        .bus(h.ctx.bus().clone())
        .clock(h.clock.clone())
        .topics(TopicsConfig::new(&[("cmd_vel", "/robot2/cmd_vel")], &[]))
        .build()
        .await
        .unwrap();
    let moved = h.ctx.subscribe::<Twist>("/robot2/cmd_vel").await.unwrap();
    let default = h.ctx.subscribe::<Twist>("/motor/cmd_vel").await.unwrap();
    (ctx, moved, default)
}

fn drain(rx: &mut Receiver<Twist>) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    while let Some(twist) = rx.try_recv() {
        let twist = twist.unwrap();
        out.push((twist.linear, twist.angular));
    }
    out
}

#[tokio::test]
async fn a_cmd_vel_entry_moves_the_default_topic_written_or_not() {
    let h = Harness::new().await;
    let (ctx, mut moved, mut default) = remapped(&h).await;
    let mut tree = h.load(composite(
        "sequence",
        vec![
            node(
                "move",
                json!({"topic": "/motor/cmd_vel", "linear": 0.5, "duration_secs": 0.0}),
            ),
            node("stop", json!({})),
        ],
    ));
    assert_eq!(tree.tick(&ctx).await.unwrap(), Success);
    assert_eq!(drain(&mut moved), [(0.0, 0.0)]);
    assert_eq!(drain(&mut default), []);
}

#[tokio::test]
async fn another_topic_is_commanded_as_written() {
    let h = Harness::new().await;
    let (ctx, mut moved, mut default) = remapped(&h).await;
    let mut other = h.ctx.subscribe::<Twist>("/teleop/behavior").await.unwrap();
    let mut tree = h.load(node(
        "move",
        json!({"topic": "/teleop/behavior", "linear": 0.3, "duration_secs": 1.0}),
    ));
    assert_eq!(tree.tick(&ctx).await.unwrap(), Running);
    assert_eq!(drain(&mut other), [(0.3, 0.0)]);
    assert_eq!((drain(&mut moved), drain(&mut default)), (vec![], vec![]));
}

#[tokio::test]
async fn two_topics_that_resolve_to_one_still_get_one_command_per_tick() {
    let h = Harness::new().await;
    let (ctx, mut moved, _default) = remapped(&h).await;
    let mut tree = h.load(
        json!({"type": "parallel", "policy": "require_all", "children": [
            node("move", json!({"linear": 0.1, "duration_secs": 1.0})),
            node("move", json!({"topic": "/robot2/cmd_vel", "linear": 0.2, "duration_secs": 1.0})),
        ]}),
    );
    assert_eq!(tree.tick(&ctx).await.unwrap(), Running);
    assert_eq!(drain(&mut moved), [(0.2, 0.0)], "the last command wins");
    tree.halt(&ctx).await.unwrap();
    assert_eq!(drain(&mut moved), [(0.0, 0.0)], "one zero for both");
}

#[tokio::test]
async fn a_context_without_the_entry_commands_the_default() {
    let mut h = Harness::new().await;
    let mut tree = h.load(node("stop", json!({})));
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.commands(), [(0.0, 0.0)]);
}

#[tokio::test]
async fn a_tree_names_where_its_commands_go_under_a_table() {
    let h = Harness::new().await;
    let tree = h.load(composite(
        "sequence",
        vec![
            node("stop", json!({})),
            node("stop", json!({"topic": "/robot2/cmd_vel"})),
            node("stop", json!({"topic": "/teleop/behavior"})),
        ],
    ));
    let table = TopicsConfig::new(&[("cmd_vel", "/robot2/cmd_vel")], &[]);
    let under: Vec<TopicPath> = tree.commanded_topics_under(&table);
    let names: Vec<&str> = under.iter().map(TopicPath::as_str).collect();
    assert_eq!(names, ["/robot2/cmd_vel", "/teleop/behavior"]);
    assert_eq!(
        tree.commanded_topics(),
        ["/motor/cmd_vel", "/robot2/cmd_vel", "/teleop/behavior"]
    );
}
