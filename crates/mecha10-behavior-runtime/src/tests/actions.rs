use serde_json::json;

use super::*;

fn move_node(linear: f64, angular: f64, secs: f64) -> serde_json::Value {
    node(
        "move",
        json!({"topic": "/motor/cmd_vel", "linear": linear, "angular": angular, "duration_secs": secs}),
    )
}

#[tokio::test]
async fn move_commands_its_velocity_for_its_duration_then_zero_and_success() {
    let mut h = Harness::new().await;
    let mut tree = h.load(move_node(0.5, 0.1, 1.0));
    for _ in 0..4 {
        assert_eq!(h.tick(&mut tree).await, Running);
        h.advance_ms(250);
    }
    assert_eq!(h.tick(&mut tree).await, Success);
    let mut expected = vec![(0.5, 0.1); 4];
    expected.push((0.0, 0.0));
    assert_eq!(h.commands(), expected);
}

#[tokio::test]
async fn a_halted_move_commands_zero() {
    let mut h = Harness::new().await;
    let mut tree = h.load(move_node(0.5, 0.0, 10.0));
    h.tick(&mut tree).await;
    tree.halt(&h.ctx).await.unwrap();
    assert_eq!(h.commands(), [(0.5, 0.0), (0.0, 0.0)]);
}

#[tokio::test]
async fn timer_runs_for_its_duration() {
    let h = Harness::new().await;
    let mut tree = h.load(node("timer", json!({"duration_secs": 1.0})));
    assert_eq!(h.tick(&mut tree).await, Running);
    h.advance_ms(999);
    assert_eq!(h.tick(&mut tree).await, Running);
    h.advance_ms(1);
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.tick(&mut tree).await, Running, "a new run starts");
}

#[tokio::test]
async fn wander_keeps_its_speed_turns_within_bounds_and_changes_on_its_interval() {
    let mut h = Harness::new().await;
    let config =
        json!({"linear_speed": 0.3, "angular_speed": 0.5, "change_interval_secs": 1.0, "seed": 7});
    let mut tree = h.load(node("wander", config.clone()));
    let mut seen = Vec::new();
    for _ in 0..40 {
        assert_eq!(h.tick(&mut tree).await, Running);
        h.advance_ms(250);
    }
    for (linear, angular) in h.commands() {
        assert_eq!(linear, 0.3);
        assert!(angular.abs() <= 0.5, "{angular}");
        seen.push(angular);
    }
    assert_eq!(seen.len(), 40);
    // One choice per second: four ticks in a row share it.
    for chunk in seen.chunks(4) {
        assert!(chunk.iter().all(|a| *a == chunk[0]), "{chunk:?}");
    }
    let distinct: std::collections::BTreeSet<u64> = seen.iter().map(|a| a.to_bits()).collect();
    assert!(distinct.len() >= 5, "{distinct:?}");

    // The same seed wanders the same way.
    let mut again = h.load(node("wander", config));
    for _ in 0..40 {
        h.tick(&mut again).await;
        h.advance_ms(250);
    }
    let replay: Vec<f64> = h.commands().into_iter().map(|(_, a)| a).collect();
    assert_eq!(replay, seen);
}

async fn publish_obstacle(h: &Harness, distance: serde_json::Value) {
    h.ctx
        .publish_to(
            "/sensors/obstacle",
            &json!({"distance": distance, "pose": {"x": 1.5}}),
        )
        .await
        .unwrap();
}

/// Publishes an obstacle reading (if any), ticks once and returns the one command.
async fn wander_step(
    h: &mut Harness,
    tree: &mut BehaviorTree,
    distance: Option<f64>,
) -> (f64, f64) {
    if let Some(d) = distance {
        publish_obstacle(h, json!(d)).await;
    }
    assert_eq!(h.tick(tree).await, Running);
    h.advance_ms(100);
    let commands = h.commands();
    assert_eq!(commands.len(), 1, "{commands:?}");
    commands[0]
}

#[tokio::test]
async fn wander_backs_off_turning_while_an_obstacle_is_near_until_the_way_ahead_is_clear() {
    let mut h = Harness::new().await;
    let config = json!({"linear_speed": 0.3, "angular_speed": 0.5, "seed": 3});
    let mut tree = h.load(node("wander", config));
    assert_eq!(tree.sensed_topics(), ["/sensors/obstacle"]);
    // No reading yet, then a far one: it drives.
    assert_eq!(wander_step(&mut h, &mut tree, None).await.0, 0.3);
    assert_eq!(wander_step(&mut h, &mut tree, Some(3.0)).await.0, 0.3);
    // Nearer than 0.5 m: it backs off at half its speed, turning at its full angular_speed
    // one way round.
    let (linear, turn) = wander_step(&mut h, &mut tree, Some(0.45)).await;
    assert_eq!((linear, turn.abs()), (-0.15, 0.5));
    // It keeps turning the same way until the way ahead is clear for twice that.
    for d in [0.3, 0.6, 0.99, 0.99] {
        assert_eq!(
            wander_step(&mut h, &mut tree, Some(d)).await,
            (-0.15, turn),
            "at {d} m"
        );
    }
    let (linear, angular) = wander_step(&mut h, &mut tree, Some(1.0)).await;
    assert_eq!(linear, 0.3);
    assert!(angular.abs() <= 0.5, "{angular}");
}

#[tokio::test]
async fn wander_with_avoid_distance_0_neither_reads_nor_heeds_the_obstacle_sensor() {
    let mut h = Harness::new().await;
    let config = json!({"linear_speed": 0.3, "angular_speed": 0.5, "avoid_distance": 0, "seed": 3});
    let mut tree = h.load(node("wander", config));
    assert!(tree.sensed_topics().is_empty());
    wander_step(&mut h, &mut tree, None).await;
    assert_eq!(wander_step(&mut h, &mut tree, Some(0.1)).await.0, 0.3);
}

#[tokio::test]
async fn a_halted_wander_forgets_that_it_was_turning_away() {
    let mut h = Harness::new().await;
    let config = json!({"linear_speed": 0.3, "angular_speed": 0.5, "seed": 3});
    let mut tree = h.load(node("wander", config));
    wander_step(&mut h, &mut tree, None).await;
    assert_eq!(
        wander_step(&mut h, &mut tree, Some(0.2)).await.0,
        -0.15,
        "turning away"
    );
    tree.halt(&h.ctx).await.unwrap();
    assert_eq!(h.commands(), [(0.0, 0.0)]);
    // The next run starts afresh: the way is clear now (0.8 m, short of the 1 m a turn
    // would wait for), so it drives.
    assert_eq!(wander_step(&mut h, &mut tree, Some(0.8)).await.0, 0.3);
}

#[tokio::test]
async fn sensor_check_compares_the_latest_message_field_with_its_threshold() {
    let h = Harness::new().await;
    let check = |field: &str, operator: &str, threshold: serde_json::Value| {
        h.load(node(
            "sensor_check",
            json!({"topic": "/sensors/obstacle", "field": field, "operator": operator, "threshold": threshold}),
        ))
    };
    let mut cases = vec![
        (check("distance", "less_than", json!(0.5)), Success),
        (check("distance", "less_equal", json!(0.3)), Success),
        (check("distance", "greater_than", json!(0.3)), Failure),
        (check("distance", "greater_equal", json!(0.3)), Success),
        (check("distance", "equal", json!(0.3)), Success),
        (check("distance", "not_equal", json!(0.3)), Failure),
        (check("pose.x", "greater_than", json!(1)), Success),
        (check("pose.y", "less_than", json!(1)), Failure),
        (check("missing", "not_equal", json!(1)), Failure),
    ];
    for (tree, _) in &mut cases {
        assert_eq!(h.tick(tree).await, Failure, "no message yet");
    }
    publish_obstacle(&h, json!(0.3)).await;
    for (i, (tree, expected)) in cases.iter_mut().enumerate() {
        assert_eq!(h.tick(tree).await, *expected, "case {i}");
    }
    // A field of the wrong type fails rather than panics.
    publish_obstacle(&h, json!("near")).await;
    assert_eq!(h.tick(&mut cases[0].0).await, Failure);
}

#[tokio::test]
async fn sensor_check_sees_each_new_message() {
    let h = Harness::new().await;
    let mut tree = h.load(node(
        "sensor_check",
        json!({"topic": "/sensors/obstacle", "field": "distance", "operator": "less_than", "threshold": 0.5}),
    ));
    h.tick(&mut tree).await;
    for (distance, expected) in [(0.2, Success), (0.9, Failure), (0.1, Success)] {
        publish_obstacle(&h, json!(distance)).await;
        assert_eq!(h.tick(&mut tree).await, expected);
    }
}

#[tokio::test]
async fn stop_commands_zero_and_succeeds_and_idle_runs_forever() {
    let mut h = Harness::new().await;
    let mut tree = h.load(node("stop", json!({})));
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.commands(), [(0.0, 0.0)]);
    let mut tree = h.load(node("idle", json!({})));
    for _ in 0..3 {
        assert_eq!(h.tick(&mut tree).await, Running);
    }
    assert!(h.commands().is_empty());
}

#[tokio::test]
async fn a_command_in_the_same_tick_wins_over_a_halted_motion_actions_zero() {
    let mut h = Harness::new().await;
    // The gate fails once, then succeeds: the back-up move takes over from wander.
    let mut tree = h.load(composite(
        "selector",
        vec![
            composite(
                "sequence",
                vec![
                    script("gate", &["failure", "success"]),
                    move_node(-0.3, 0.8, 2.0),
                ],
            ),
            node(
                "wander",
                json!({"linear_speed": 0.3, "angular_speed": 0.5, "seed": 1}),
            ),
        ],
    ));
    h.tick(&mut tree).await;
    h.tick(&mut tree).await;
    let commands = h.commands();
    assert_eq!(commands.len(), 2, "{commands:?}");
    assert_eq!(commands[0].0, 0.3);
    assert_eq!(commands[1], (-0.3, 0.8));
}

#[tokio::test]
async fn an_error_from_a_custom_action_names_it_and_its_place_and_motion_still_flushes() {
    let mut h = Harness::new().await;
    let mut tree = h.load(composite(
        "parallel",
        vec![
            move_node(0.2, 0.0, 5.0),
            json!({"type": "node", "node": "boom", "name": "grip"}),
        ],
    ));
    let error = tree.tick(&h.ctx).await.unwrap_err();
    assert_eq!(
        format!("{error:#}"),
        "action `grip` at root.children[1]: the gripper is jammed"
    );
    assert_eq!(
        h.commands(),
        [(0.2, 0.0)],
        "what was commanded before the error is published"
    );
}

#[tokio::test]
async fn a_tree_names_the_topics_it_commands_and_senses_each_once() {
    let h = Harness::new().await;
    let tree = h.load(json!({"type": "sequence", "children": [
        move_node(0.5, 0.0, 1.0),
        node("sensor_check", json!({"topic": "/sensors/obstacle", "field": "distance", "operator": "less_than", "threshold": 0.5})),
        node("wander", json!({"topic": "/other/cmd_vel", "linear_speed": 0.2, "angular_speed": 0.5})),
        node("stop", json!({})),
    ]}));
    assert_eq!(
        tree.commanded_topics(),
        ["/motor/cmd_vel", "/other/cmd_vel"]
    );
    assert_eq!(tree.sensed_topics(), ["/sensors/obstacle"]);
}
