//! Ticking built-in nodes allocates nothing: counted with a global allocator. Through
//! `BoxedBehavior` (the spec's API) a tick costs exactly one allocation, the boxed future of
//! the whole tree.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use mecha10_behavior_runtime::{register_builtin_actions, BehaviorLoader, NodeRegistry};
use mecha10_core::{Clock, Context};
use serde_json::json;

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` above, which is the system allocator's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ticking_built_in_nodes_does_not_allocate() {
    let leaf = |i: usize| match i % 3 {
        0 => json!({"type": "node", "node": "timer", "config": {"duration_secs": 0.5}}),
        1 => json!({"type": "inverter", "child": {"type": "node", "node": "sensor_check",
            "config": {"topic": "/sensors/obstacle", "field": "distance", "operator": "less_than", "threshold": 0.5}}}),
        _ => {
            json!({"type": "timeout", "timeout_secs": 3.0, "child": {"type": "node", "node": "idle"}})
        }
    };
    let tree = json!({"root": {"type": "parallel", "policy": "require_one", "children": [
        {"type": "sequence", "children": (0..30).map(leaf).collect::<Vec<_>>()},
        {"type": "selector", "children": [
            {"type": "delay", "delay_secs": 1.0, "child": {"type": "node", "node": "idle"}},
            {"type": "repeat", "child": {"type": "node", "node": "timer", "config": {"duration_secs": 0.0}}}
        ]},
        {"type": "retry", "max_attempts": 1000000, "child": {"type": "force_failure", "child": {"type": "node", "node": "idle"}}}
    ]}});
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let loader = BehaviorLoader::new(registry);
    let mut tree_direct = loader
        .load_tree_from_str("a.json", &tree.to_string())
        .unwrap();
    let mut boxed = loader.load_from_str("b.json", &tree.to_string()).unwrap();

    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let clock = Clock::simulated();
        let ctx = Context::builder("t")
            .clock(clock.clone())
            .build()
            .await
            .unwrap();
        ctx.publish_to("/sensors/obstacle", &json!({"distance": 0.3}))
            .await
            .unwrap();
        // The first tick declares the sensor watch: that allocates, once.
        tree_direct.tick(&ctx).await.unwrap();
        boxed.tick(&ctx).await.unwrap();
        let ticks = 200u64;
        COUNTING.store(true, Ordering::SeqCst);
        for _ in 0..ticks {
            clock.advance(std::time::Duration::from_millis(100));
            tree_direct.tick(&ctx).await.unwrap();
        }
        let direct = ALLOCATIONS.swap(0, Ordering::SeqCst);
        for _ in 0..ticks {
            clock.advance(std::time::Duration::from_millis(100));
            boxed.tick(&ctx).await.unwrap();
        }
        let through_box = ALLOCATIONS.swap(0, Ordering::SeqCst);
        COUNTING.store(false, Ordering::SeqCst);
        assert_eq!(direct, 0, "BehaviorTree::tick allocated");
        assert_eq!(
            through_box, ticks,
            "one boxed future per tick through BoxedBehavior"
        );
    });
}
