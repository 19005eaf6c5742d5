use serde_json::json;

use super::*;

#[tokio::test]
async fn sequence_ticks_children_in_order_and_resumes_at_the_running_child() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "sequence",
        vec![
            script("a", &["success"]),
            script("b", &["running", "success"]),
            script("c", &["success"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(
        h.take_log(),
        log(&["tick b", "tick c"]),
        "a is not ticked again"
    );
    // All succeeded: the sequence starts over.
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.take_log(), log(&["tick a", "tick b", "tick c"]));
}

#[tokio::test]
async fn sequence_failure_resets_it_and_returns_failure() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "sequence",
        vec![
            script("a", &["success"]),
            script("b", &["running", "failure"]),
            script("c", &["success"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.tick(&mut tree).await, Failure);
    h.take_log();
    assert_eq!(h.tick(&mut tree).await, Failure);
    assert_eq!(
        h.take_log(),
        log(&["tick a", "tick b"]),
        "starts again at the first child"
    );
}

#[tokio::test]
async fn selector_first_child_that_does_not_fail_decides() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "selector",
        vec![
            script("a", &["failure"]),
            script("b", &["success"]),
            script("c", &["success"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
}

#[tokio::test]
async fn selector_fails_when_every_child_fails() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "selector",
        vec![script("a", &["failure"]), script("b", &["failure"])],
    ));
    assert_eq!(h.tick(&mut tree).await, Failure);
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
}

#[tokio::test]
async fn selector_starts_at_the_first_child_every_tick() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "selector",
        vec![script("a", &["failure"]), script("b", &["running"])],
    ));
    h.tick(&mut tree).await;
    h.take_log();
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
}

#[tokio::test]
async fn selector_halts_a_running_lower_priority_child_when_a_higher_one_takes_over() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "selector",
        vec![
            script("high", &["failure", "running"]),
            script("low", &["running"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.take_log(), log(&["tick high", "tick low"]));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.take_log(), log(&["tick high", "halt low"]));
    let snapshot = tree.snapshot();
    assert_eq!(
        snapshot.nodes[2].status, None,
        "a halted node shows no status"
    );
    assert_eq!(snapshot.nodes[1].status, Some(Running));
}

#[tokio::test]
async fn selector_halts_nothing_when_the_running_child_keeps_running() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "selector",
        vec![script("a", &["failure"]), script("b", &["running"])],
    ));
    h.tick(&mut tree).await;
    h.tick(&mut tree).await;
    assert!(!h.take_log().iter().any(|e| e.starts_with("halt")));
}

fn parallel(policy: serde_json::Value, children: Vec<serde_json::Value>) -> serde_json::Value {
    json!({"type": "parallel", "policy": policy, "children": children})
}

#[tokio::test]
async fn parallel_ticks_every_unfinished_child_each_tick() {
    let h = Harness::new().await;
    let mut tree = h.load(parallel(
        json!("require_all"),
        vec![
            script("a", &["success"]),
            script("b", &["running", "running", "success"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(
        h.take_log(),
        log(&["tick b"]),
        "a finished: not ticked again"
    );
    assert_eq!(h.tick(&mut tree).await, Success);
    // A new run ticks everything again.
    h.take_log();
    h.tick(&mut tree).await;
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
}

#[tokio::test]
async fn parallel_require_all_fails_on_the_first_failure_and_halts_the_rest() {
    let h = Harness::new().await;
    let mut tree = h.load(parallel(
        json!("require_all"),
        vec![
            script("a", &["running"]),
            script("b", &["failure"]),
            script("c", &["running"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Failure);
    assert_eq!(
        h.take_log(),
        log(&["tick a", "tick b", "tick c", "halt c", "halt a"])
    );
}

#[tokio::test]
async fn parallel_require_one_succeeds_on_the_first_success_and_halts_the_rest() {
    let h = Harness::new().await;
    let mut tree = h.load(parallel(
        json!("require_one"),
        vec![
            script("a", &["running"]),
            script("b", &["running", "success"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(
        h.take_log(),
        log(&["tick a", "tick b", "tick a", "tick b", "halt a"])
    );
}

#[tokio::test]
async fn parallel_require_one_fails_when_all_fail() {
    let h = Harness::new().await;
    let mut tree = h.load(parallel(
        json!("require_one"),
        vec![
            script("a", &["failure"]),
            script("b", &["running", "failure"]),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.tick(&mut tree).await, Failure);
}

#[tokio::test]
async fn parallel_require_n_decides_on_n_successes_or_when_n_is_out_of_reach() {
    let h = Harness::new().await;
    let children = || {
        vec![
            script("a", &["success"]),
            script("b", &["running", "success"]),
            script("c", &["running"]),
        ]
    };
    let mut tree = h.load(parallel(json!({"require_n": 2}), children()));
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.take_log().last().map(String::as_str), Some("halt c"));

    let failing = vec![
        script("a", &["failure"]),
        script("b", &["failure"]),
        script("c", &["running"]),
    ];
    let mut tree = h.load(parallel(json!({"require_n": 2}), failing));
    assert_eq!(
        h.tick(&mut tree).await,
        Failure,
        "2 of 3 failed: 2 successes are out of reach"
    );
}

#[tokio::test]
async fn halting_a_tree_halts_every_running_node_deepest_first() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "sequence",
        vec![composite(
            "parallel",
            vec![script("a", &["running"]), script("b", &["running"])],
        )],
    ));
    h.tick(&mut tree).await;
    h.take_log();
    tree.halt(&h.ctx).await.unwrap();
    assert_eq!(h.take_log(), log(&["halt b", "halt a"]));
    assert_eq!(tree.status(), None);
    assert!(tree.snapshot().nodes.iter().all(|n| n.status.is_none()));
    // After a halt the sequence starts from its first child again.
    h.tick(&mut tree).await;
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
}

#[tokio::test]
async fn reset_forgets_progress_without_commanding_anything() {
    let mut h = Harness::new().await;
    let mut tree = h.load(composite(
        "sequence",
        vec![script("a", &["success"]), script("b", &["running"])],
    ));
    h.tick(&mut tree).await;
    h.take_log();
    tree.reset();
    assert_eq!(h.take_log(), log(&["reset a", "reset b"]));
    h.tick(&mut tree).await;
    assert_eq!(h.take_log(), log(&["tick a", "tick b"]));
    assert!(h.commands().is_empty());
}

#[tokio::test]
async fn snapshot_lists_every_node_with_path_kind_name_and_status() {
    let h = Harness::new().await;
    let mut tree = h.load(json!({"type": "selector", "name": "top", "children": [
        node("sensor_check", json!({"topic": "/sensors/obstacle", "field": "distance", "operator": "less_than", "threshold": 0.5})),
        node("idle", json!({})),
    ]}));
    h.tick(&mut tree).await;
    let snapshot = tree.snapshot();
    assert_eq!(snapshot.behavior, "test");
    assert_eq!(snapshot.tick, 1);
    assert_eq!(snapshot.status, Some(Running));
    let rows: Vec<_> = snapshot
        .nodes
        .iter()
        .map(|n| {
            (
                n.path.as_str(),
                n.kind.as_str(),
                n.name.as_str(),
                n.status,
                n.parent,
            )
        })
        .collect();
    assert_eq!(
        rows,
        vec![
            ("root", "selector", "top", Some(Running), None),
            (
                "root.children[0]",
                "node",
                "sensor_check",
                Some(Failure),
                Some(0)
            ),
            ("root.children[1]", "node", "idle", Some(Running), Some(0)),
        ]
    );
    let wire = serde_json::to_value(&snapshot).unwrap();
    assert_eq!(wire["nodes"][1]["status"], "failure");
}
