//! Property tests: random trees never panic when ticked (with time jumping about and
//! sensor messages arriving), and load → serialize → load is stable.

use std::time::Duration;

use mecha10_behavior_runtime::{
    parse_behavior, register_builtin_actions, BehaviorLoader, BehaviorSpec, NodeKind, NodeRegistry,
    NodeSpec, ParallelPolicy,
};
use mecha10_core::{Clock, Context};
use proptest::prelude::*;
use serde_json::{json, Value};

fn secs() -> impl Strategy<Value = f64> {
    (0u32..12).prop_map(|quarters| f64::from(quarters) / 4.0)
}

fn action() -> impl Strategy<Value = NodeSpec> {
    let operator = prop::sample::select(vec![
        "less_than",
        "less_equal",
        "greater_than",
        "greater_equal",
        "equal",
        "not_equal",
    ]);
    prop_oneof![
        secs().prop_map(|s| ("timer", json!({"duration_secs": s}))),
        (-2i32..3, -2i32..3, secs()).prop_map(|(l, a, s)| (
            "move",
            json!({"linear": f64::from(l) / 2.0, "angular": f64::from(a) / 2.0, "duration_secs": s})
        )),
        (0u64..1000).prop_map(|seed| (
            "wander",
            json!({"linear_speed": 0.3, "angular_speed": 0.5, "change_interval_secs": 0.5, "seed": seed})
        )),
        (operator, 0i32..4).prop_map(|(op, t)| (
            "sensor_check",
            json!({"topic": "/sensors/obstacle", "field": "distance", "operator": op, "threshold": f64::from(t) / 2.0})
        )),
        Just(("stop", json!({}))),
        Just(("idle", json!({}))),
    ]
    .prop_map(|(node, config)| NodeSpec::new(NodeKind::Node {
        node: node.to_owned(),
        config: Some(config),
    }))
}

fn tree() -> impl Strategy<Value = NodeSpec> {
    action().prop_recursive(4, 40, 4, |inner| {
        let children = prop::collection::vec(inner.clone(), 1..4);
        let child = inner.prop_map(Box::new);
        prop_oneof![
            children
                .clone()
                .prop_map(|children| NodeKind::Sequence { children }),
            children
                .clone()
                .prop_map(|children| NodeKind::Selector { children }),
            (children, 0usize..4).prop_map(|(children, p)| {
                let policy = match p {
                    0 => ParallelPolicy::RequireAll,
                    1 => ParallelPolicy::RequireOne,
                    _ => ParallelPolicy::RequireN(1 + p % children.len()),
                };
                NodeKind::Parallel { policy, children }
            }),
            child.clone().prop_map(|child| NodeKind::Inverter { child }),
            (child.clone(), prop::option::of(1u64..4))
                .prop_map(|(child, count)| NodeKind::Repeat { count, child }),
            (child.clone(), 1u64..4).prop_map(|(child, max_attempts)| NodeKind::Retry {
                max_attempts,
                child
            }),
            (child.clone(), secs()).prop_map(|(child, s)| NodeKind::Timeout {
                timeout_secs: s + 0.25,
                child
            }),
            child
                .clone()
                .prop_map(|child| NodeKind::ForceSuccess { child }),
            child
                .clone()
                .prop_map(|child| NodeKind::ForceFailure { child }),
            (child.clone(), secs()).prop_map(|(child, s)| NodeKind::Cooldown {
                cooldown_secs: s,
                child
            }),
            (child, secs()).prop_map(|(child, s)| NodeKind::Delay {
                delay_secs: s,
                child
            }),
        ]
        .prop_map(NodeSpec::new)
    })
}

fn behavior() -> impl Strategy<Value = BehaviorSpec> {
    (tree(), prop::option::of("[a-z_]{1,8}")).prop_map(|(root, name)| BehaviorSpec {
        schema: Some("https://mecha10.dev/schemas/behavior-composition-v1.json".to_owned()),
        name,
        description: None,
        root,
    })
}

fn registry() -> NodeRegistry {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    registry
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_trees_never_panic_when_ticked(
        spec in behavior(),
        steps in prop::collection::vec((0u64..1500, prop::option::of(0u32..4), any::<bool>()), 1..40),
    ) {
        let text = spec.to_json_string();
        let mut tree = BehaviorLoader::new(registry()).load_tree_from_str("random.json", &text)
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        rt.block_on(async {
            let clock = Clock::simulated();
            let ctx = Context::builder("prop").clock(clock.clone()).build().await.unwrap();
            for (advance_ms, obstacle, halt) in steps {
                clock.advance(Duration::from_millis(advance_ms));
                if let Some(d) = obstacle {
                    ctx.publish_to("/sensors/obstacle", &json!({"distance": f64::from(d) / 2.0})).await.unwrap();
                }
                let status = tree.tick(&ctx).await.unwrap();
                prop_assert_eq!(tree.status(), Some(status));
                let snapshot = tree.snapshot();
                prop_assert_eq!(snapshot.nodes.len(), tree.node_count());
                prop_assert_eq!(snapshot.nodes[0].status, Some(status));
                if halt {
                    tree.halt(&ctx).await.unwrap();
                    prop_assert!(tree.snapshot().nodes.iter().all(|n| n.status != Some(mecha10_core::NodeStatus::Running)));
                }
            }
            Ok(())
        })?;
    }

    #[test]
    fn load_serialize_load_is_stable(spec in behavior()) {
        let text = spec.to_json_string();
        let first = parse_behavior("a.json", &text).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&first, &spec);
        let again = first.to_json_string();
        prop_assert_eq!(&again, &text);
        let second = parse_behavior("b.json", &again).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(first, second);
        // And it builds.
        prop_assert!(BehaviorLoader::new(registry()).load_tree_from_str("c.json", &again).is_ok());
    }

    #[test]
    fn arbitrary_text_never_panics_the_loader(text in "\\PC{0,200}") {
        let _ = BehaviorLoader::new(registry()).load_from_str("fuzz.json", &text);
    }

    #[test]
    fn arbitrary_json_values_never_panic_the_loader(value in json_value()) {
        let _ = BehaviorLoader::new(registry()).load_from_str("fuzz.json", &json!({"root": value}).to_string());
    }
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        (-5i64..5).prop_map(|n| json!(n)),
        (-5.0f64..5.0).prop_map(|n| json!(n)),
        prop::sample::select(vec![
            "node",
            "sequence",
            "selector",
            "parallel",
            "repeat",
            "subtree",
            "move",
            "timer",
            "require_all",
            "x",
        ])
        .prop_map(|s| json!(s)),
    ];
    leaf.prop_recursive(4, 32, 5, |inner| {
        let keys = prop::sample::select(vec![
            "type",
            "node",
            "config",
            "children",
            "child",
            "policy",
            "count",
            "max_attempts",
            "timeout_secs",
            "duration_secs",
            "behavior",
            "name",
            "require_n",
        ]);
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map(keys, inner, 0..5).prop_map(|m| Value::Object(
                m.into_iter().map(|(k, v)| (k.to_owned(), v)).collect()
            )),
        ]
    })
}
