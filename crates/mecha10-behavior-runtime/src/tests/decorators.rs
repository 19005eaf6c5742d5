use serde_json::{json, Value};

use super::*;

fn decorate(ty: &str, params: Value, child: Value) -> Value {
    let mut node = json!({"type": ty, "child": child});
    if let (Some(node), Some(params)) = (node.as_object_mut(), params.as_object()) {
        node.extend(params.clone());
    }
    node
}

async fn outcomes(h: &Harness, tree: &mut BehaviorTree, ticks: usize) -> Vec<NodeStatus> {
    let mut out = Vec::new();
    for _ in 0..ticks {
        out.push(h.tick(tree).await);
    }
    out
}

#[tokio::test]
async fn inverter_swaps_success_and_failure_and_keeps_running() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "inverter",
        json!({}),
        script("a", &["running", "success", "failure"]),
    ));
    assert_eq!(
        outcomes(&h, &mut tree, 3).await,
        [Running, Failure, Success]
    );
    let mut tree = h.load(decorate("inverter", json!({}), script("a", &["failure"])));
    assert_eq!(outcomes(&h, &mut tree, 1).await, [Success]);
}

#[tokio::test]
async fn force_success_and_force_failure_override_the_outcome_only() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "force_success",
        json!({}),
        script("a", &["running", "failure"]),
    ));
    assert_eq!(outcomes(&h, &mut tree, 2).await, [Running, Success]);
    let mut tree = h.load(decorate(
        "force_failure",
        json!({}),
        script("a", &["running", "success"]),
    ));
    assert_eq!(outcomes(&h, &mut tree, 2).await, [Running, Failure]);
}

#[tokio::test]
async fn repeat_runs_count_rounds_one_per_tick_then_succeeds() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "repeat",
        json!({"count": 3}),
        script("a", &["success"]),
    ));
    assert_eq!(
        outcomes(&h, &mut tree, 4).await,
        [Running, Running, Success, Running]
    );
    assert_eq!(h.take_log().len(), 4);
}

#[tokio::test]
async fn repeat_fails_when_its_child_fails_and_starts_counting_again() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "repeat",
        json!({"count": 2}),
        script("a", &["success", "failure", "success", "success"]),
    ));
    // Rounds: success (1 of 2), failure → Failure; then the count is back at 0.
    assert_eq!(
        outcomes(&h, &mut tree, 4).await,
        [Running, Failure, Running, Success]
    );
}

#[tokio::test]
async fn repeat_without_count_runs_forever() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate("repeat", json!({}), script("a", &["success"])));
    assert!(outcomes(&h, &mut tree, 50)
        .await
        .iter()
        .all(|s| *s == Running));
}

#[tokio::test]
async fn retry_tries_again_after_failure_up_to_max_attempts() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "retry",
        json!({"max_attempts": 3}),
        script("a", &["failure"]),
    ));
    assert_eq!(
        outcomes(&h, &mut tree, 4).await,
        [Running, Running, Failure, Running]
    );
    let mut tree = h.load(decorate(
        "retry",
        json!({"max_attempts": 3}),
        script("a", &["failure", "success"]),
    ));
    assert_eq!(outcomes(&h, &mut tree, 2).await, [Running, Success]);
    let mut tree = h.load(decorate(
        "retry",
        json!({"max_attempts": 2}),
        script("a", &["success"]),
    ));
    assert_eq!(outcomes(&h, &mut tree, 1).await, [Success]);
}

#[tokio::test]
async fn timeout_fails_and_halts_its_child_once_time_is_up() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "timeout",
        json!({"timeout_secs": 1.0}),
        script("a", &["running"]),
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    h.advance_ms(900);
    assert_eq!(h.tick(&mut tree).await, Running);
    h.advance_ms(100);
    h.take_log();
    assert_eq!(h.tick(&mut tree).await, Failure);
    assert_eq!(
        h.take_log(),
        log(&["halt a"]),
        "the child is halted, not ticked"
    );
    // The next run has a fresh second.
    assert_eq!(h.tick(&mut tree).await, Running);
}

#[tokio::test]
async fn timeout_passes_through_a_child_that_finishes_in_time() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "timeout",
        json!({"timeout_secs": 1.0}),
        script("a", &["running", "success"]),
    ));
    assert_eq!(outcomes(&h, &mut tree, 2).await, [Running, Success]);
}

#[tokio::test]
async fn cooldown_fails_without_ticking_its_child_until_the_period_has_passed() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "cooldown",
        json!({"cooldown_secs": 2.0}),
        script("a", &["success"]),
    ));
    assert_eq!(h.tick(&mut tree).await, Success);
    h.advance_ms(1999);
    h.take_log();
    assert_eq!(h.tick(&mut tree).await, Failure);
    assert!(h.take_log().is_empty());
    h.advance_ms(1);
    assert_eq!(h.tick(&mut tree).await, Success);
    // A reset forgets the cooldown.
    tree.reset();
    assert_eq!(h.tick(&mut tree).await, Success);
}

#[tokio::test]
async fn delay_runs_for_delay_secs_before_ticking_its_child() {
    let h = Harness::new().await;
    let mut tree = h.load(decorate(
        "delay",
        json!({"delay_secs": 0.5}),
        script("a", &["success"]),
    ));
    assert_eq!(h.tick(&mut tree).await, Running);
    h.advance_ms(499);
    assert_eq!(h.tick(&mut tree).await, Running);
    assert!(h.take_log().is_empty());
    h.advance_ms(1);
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.take_log(), log(&["tick a"]));
    // Each run waits again.
    assert_eq!(h.tick(&mut tree).await, Running);
}

#[tokio::test]
async fn halting_a_delay_restarts_its_wait() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "selector",
        vec![
            script("gate", &["failure", "success", "failure"]),
            decorate(
                "delay",
                json!({"delay_secs": 1.0}),
                script("a", &["success"]),
            ),
        ],
    ));
    assert_eq!(h.tick(&mut tree).await, Running, "delay waiting");
    h.advance_ms(600);
    assert_eq!(
        h.tick(&mut tree).await,
        Success,
        "gate took over, delay halted"
    );
    h.advance_ms(600);
    assert_eq!(
        h.tick(&mut tree).await,
        Running,
        "a fresh wait, not 1.2 s elapsed"
    );
}

#[tokio::test]
async fn restart_resets_custom_actions_but_keeps_cooldown_clocks() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "sequence",
        vec![
            script("a", &["running", "success"]),
            decorate(
                "cooldown",
                json!({"cooldown_secs": 2.0}),
                script("b", &["success"]),
            ),
        ],
    ));
    assert_eq!(outcomes(&h, &mut tree, 2).await, [Running, Success]);
    tree.restart();
    assert_eq!(tree.status(), None);
    assert!(h.take_log().contains(&"reset a".to_string()));
    // `a` starts its script over; the cooldown still holds `b` back.
    assert_eq!(outcomes(&h, &mut tree, 2).await, [Running, Failure]);
    h.advance_ms(2000);
    tree.restart();
    assert_eq!(outcomes(&h, &mut tree, 2).await, [Running, Success]);
}
