//! `bt`: what one tick of a behavior tree costs, Mecha10 beside `bonsai-bt` on equivalent
//! trees, in one run.
//!
//! Two shapes, each with 10, 100 and 1000 leaves, every leaf ticked on every tick:
//!
//! - `sequence`: Mecha10 `sequence` of `timer` leaves with `duration_secs: 0` (each
//!   succeeds at once, so the sequence succeeds and starts over next tick); bonsai: a
//!   reactive `Sequence(..).memory(false)` of succeeding actions closed by a running one
//!   (the same number of leaf ticks, and the tree never finishes, so no `reset_bt`).
//! - `selector`: Mecha10 priority `selector` of failing `sensor_check`s (no message on
//!   their topic) closed by `idle`; bonsai: a reactive `Select(..).memory(false)` of
//!   failing actions closed by a running one.
//!
//! Mecha10 is ticked through the public async API the spec shows (`BoxedBehavior`,
//! `behavior.tick(&ctx).await`) on a current-thread tokio runtime with a wall clock; also
//! reported: the concrete `BehaviorTree::tick` (no boxed future at all), a sequence of
//! custom `BehaviorNode` leaves (one boxed future per leaf: what an `async_trait` action
//! costs) and one of custom `SyncAction` leaves (ticked in place, as built-ins are).
//! Figures are medians of [`RUNS`] runs of about [`RUN_NANOS`] each; the runs of all
//! sides alternate so that the machine's load changes hit them alike.

use std::time::Instant;

use anyhow::Result;
use async_trait::async_trait;
use mecha10_behavior_runtime::{
    register_builtin_actions, BehaviorLoader, BehaviorNode, BoxedBehavior, BoxedSyncAction,
    NodeRegistry, NodeStatus, SyncAction, Tick,
};
use mecha10_core::{Clock, Context};
use serde_json::{json, Value};

/// Leaves per tree.
pub const SIZES: [usize; 3] = [10, 100, 1000];
/// Runs per figure; the median is reported.
pub const RUNS: usize = 15;
/// Length of one run.
pub const RUN_NANOS: u64 = 20_000_000;

/// Mean nanoseconds per evaluation of the async expression `$tick`, over `$n` of them.
/// A macro rather than a function taking a closure: the tick borrows the tree mutably,
/// which a closure returning a future cannot hand out.
macro_rules! time_ns {
    ($n:expr, $tick:expr) => {{
        let n: u64 = $n;
        let start = Instant::now();
        for _ in 0..n {
            $tick.await?;
        }
        start.elapsed().as_nanos() as f64 / n as f64
    }};
}

/// How many ticks of `ns_per_tick` fill one run.
fn iterations(ns_per_tick: f64) -> u64 {
    ((RUN_NANOS as f64 / ns_per_tick.max(1.0)) as u64).max(10)
}

/// Runs the benchmark; one JSON object with both sides' figures.
pub fn run() -> Result<Value> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let ctx = rt.block_on(Context::builder("bench-bt").clock(Clock::wall()).build())?;
    let mut results = Vec::new();
    for shape in [Shape::Sequence, Shape::Selector] {
        for leaves in SIZES {
            let text = shape.mecha10_tree(leaves).to_string();
            let loader = BehaviorLoader::new(registry());
            let mut boxed = loader.load_from_str("bench.json", &text)?;
            let mut tree = loader.load_tree_from_str("bench.json", &text)?;
            let mut custom = loader.load_from_str(
                "custom.json",
                &custom_sequence("succeed", leaves).to_string(),
            )?;
            let mut sync = loader.load_from_str(
                "sync.json",
                &custom_sequence("succeed_now", leaves).to_string(),
            )?;
            let mut bonsai = bonsai::Bench::new(shape, leaves);
            let with_custom = shape == Shape::Sequence;
            // Runs of the sides alternate, so a change in the machine's load hits all alike.
            let figures = rt.block_on(async {
                // Warm up (the first tick declares publishers and watches) and calibrate.
                let n_boxed = iterations(time_ns!(1000, boxed.tick(&ctx)));
                let n_tree = iterations(time_ns!(1000, tree.tick(&ctx)));
                let n_custom = iterations(time_ns!(100, custom.tick(&ctx)));
                let n_sync = iterations(time_ns!(100, sync.tick(&ctx)));
                let n_bonsai = iterations(bonsai.time_ns(1000));
                let mut runs: [Vec<f64>; 5] = Default::default();
                for _ in 0..RUNS {
                    runs[0].push(time_ns!(n_boxed, boxed.tick(&ctx)));
                    runs[1].push(time_ns!(n_tree, tree.tick(&ctx)));
                    if with_custom {
                        runs[2].push(time_ns!(n_custom, custom.tick(&ctx)));
                        runs[3].push(time_ns!(n_sync, sync.tick(&ctx)));
                    }
                    runs[4].push(bonsai.time_ns(n_bonsai));
                }
                anyhow::Ok(runs.map(median))
            })?;
            let [boxed_ns, tree_ns, custom_ns, sync_ns, bonsai_ns] = figures;
            let mut row = json!({
                "shape": shape.name(),
                "leaves": leaves,
                "nodes": leaves + 1,
                "mecha10_ns_per_tick": round(boxed_ns),
                "mecha10_ns_per_leaf": round(boxed_ns / leaves as f64),
                "mecha10_tree_ns_per_tick": round(tree_ns),
                "bonsai_ns_per_tick": round(bonsai_ns),
                "bonsai_ns_per_leaf": round(bonsai_ns / leaves as f64),
                "mecha10_vs_bonsai": round(boxed_ns / bonsai_ns),
            });
            if with_custom {
                row["mecha10_custom_leaves_ns_per_tick"] = json!(round(custom_ns));
                row["mecha10_sync_custom_leaves_ns_per_tick"] = json!(round(sync_ns));
                // Against the same tree of built-in leaves, ticked the same way.
                row["custom_vs_builtin"] = json!(round(custom_ns / boxed_ns));
                row["sync_custom_vs_builtin"] = json!(round(sync_ns / boxed_ns));
            }
            results.push(row);
        }
    }
    Ok(json!({
        "benchmark": "bt",
        "unit": "ns",
        "statistic": format!("median of {RUNS} runs"),
        "bonsai_bt_version": "0.14",
        "results": results,
    }))
}

fn round(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    Sequence,
    Selector,
}

impl Shape {
    fn name(self) -> &'static str {
        match self {
            Shape::Sequence => "sequence",
            Shape::Selector => "selector",
        }
    }

    fn mecha10_tree(self, leaves: usize) -> Value {
        let children: Vec<Value> = match self {
            Shape::Sequence => (0..leaves)
                .map(|_| json!({"type": "node", "node": "timer", "config": {"duration_secs": 0.0}}))
                .collect(),
            Shape::Selector => (0..leaves)
                .map(|i| {
                    if i + 1 == leaves {
                        json!({"type": "node", "node": "idle"})
                    } else {
                        json!({"type": "node", "node": "sensor_check", "config": {
                            "topic": "/bench/silent", "field": "value", "operator": "less_than", "threshold": 1.0}})
                    }
                })
                .collect(),
        };
        json!({"name": "bench", "root": {"type": self.name(), "children": children}})
    }
}

/// A custom `async_trait` action that always succeeds.
struct Succeed;

#[async_trait]
impl BehaviorNode for Succeed {
    async fn tick(&mut self, _ctx: &Context) -> anyhow::Result<NodeStatus> {
        Ok(NodeStatus::Success)
    }
}

/// A custom sync action that always succeeds.
struct SucceedNow;

impl SyncAction for SucceedNow {
    fn tick(&mut self, _tick: &mut Tick<'_>) -> anyhow::Result<NodeStatus> {
        Ok(NodeStatus::Success)
    }
}

fn registry() -> NodeRegistry {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    registry.register(
        "succeed",
        |_config: Value| -> anyhow::Result<BoxedBehavior> { Ok(Box::new(Succeed)) },
    );
    registry.register_sync(
        "succeed_now",
        |_config: Value| -> anyhow::Result<BoxedSyncAction> { Ok(Box::new(SucceedNow)) },
    );
    registry
}

fn custom_sequence(action: &str, leaves: usize) -> Value {
    let children: Vec<Value> = (0..leaves)
        .map(|_| json!({"type": "node", "node": action}))
        .collect();
    json!({"name": "custom", "root": {"type": "sequence", "children": children}})
}

fn median(mut xs: Vec<f64>) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

mod bonsai {
    use std::hint::black_box;
    use std::time::Instant;

    use bonsai_bt::{
        Action, Behavior, Event, Failure, Running, Select, Sequence, Success, UpdateArgs, BT,
        RUNNING,
    };

    use super::Shape;

    #[derive(Debug, Clone, Copy)]
    enum Leaf {
        Succeed,
        Fail,
        Run,
    }

    fn tree(shape: Shape, leaves: usize) -> BT<Leaf, ()> {
        let filler = match shape {
            Shape::Sequence => Leaf::Succeed,
            Shape::Selector => Leaf::Fail,
        };
        let mut children: Vec<Behavior<Leaf>> = vec![Action(filler); leaves - 1];
        children.push(Action(Leaf::Run));
        let root = match shape {
            Shape::Sequence => Sequence(children),
            Shape::Selector => Select(children),
        };
        BT::new(root.memory(false), ())
    }

    fn tick(bt: &mut BT<Leaf, ()>, event: &Event) {
        let result = bt.tick(event, &mut |args, _| match *args.action {
            Leaf::Succeed => (Success, args.dt),
            Leaf::Fail => (Failure, args.dt),
            Leaf::Run => RUNNING,
        });
        debug_assert!(matches!(result, Some((Running, _))));
        black_box(result);
    }

    /// A bonsai tree and the event it is ticked with.
    pub(super) struct Bench {
        bt: BT<Leaf, ()>,
        event: Event,
    }

    impl Bench {
        pub(super) fn new(shape: Shape, leaves: usize) -> Self {
            Self {
                bt: tree(shape, leaves),
                event: UpdateArgs { dt: 0.001 }.into(),
            }
        }

        /// Mean nanoseconds per tick over `n` ticks.
        pub(super) fn time_ns(&mut self, n: u64) -> f64 {
            let start = Instant::now();
            for _ in 0..n {
                tick(&mut self.bt, &self.event);
            }
            start.elapsed().as_nanos() as f64 / n as f64
        }
    }
}
