//! Unit tests of the tree's rules: one per composite and decorator rule, halting, reset,
//! and the built-in actions, run against a simulated clock and an in-process bus.

mod actions;
mod composites;
mod decorators;
mod schema;
mod sync_actions;
mod topics;

use std::sync::{Arc, Mutex};
use std::time::Duration;

use async_trait::async_trait;
use mecha10_core::messages::Twist;
use mecha10_core::{Clock, Context, NodeStatus, Receiver};
use serde_json::{json, Value};

use crate::{register_builtin_actions, BehaviorLoader, BehaviorNode, BehaviorTree, NodeRegistry};

pub(crate) use NodeStatus::{Failure, Running, Success};

type Log = Arc<Mutex<Vec<String>>>;

/// A custom action that returns the statuses it is told to, one per tick (the last one
/// from then on; a halt or reset starts the list again), and logs its ticks, halts and
/// resets.
struct Script {
    id: String,
    statuses: Vec<NodeStatus>,
    next: usize,
    log: Log,
}

#[async_trait]
impl BehaviorNode for Script {
    async fn tick(&mut self, _ctx: &Context) -> anyhow::Result<NodeStatus> {
        let status = self.statuses[self.next.min(self.statuses.len() - 1)];
        self.next += 1;
        self.log.lock().unwrap().push(format!("tick {}", self.id));
        Ok(status)
    }

    async fn halt(&mut self, _ctx: &Context) -> anyhow::Result<()> {
        self.log.lock().unwrap().push(format!("halt {}", self.id));
        self.next = 0;
        Ok(())
    }

    fn reset(&mut self) {
        self.log.lock().unwrap().push(format!("reset {}", self.id));
        self.next = 0;
    }

    fn name(&self) -> &str {
        &self.id
    }
}

/// A custom action whose tick fails.
struct Boom;

#[async_trait]
impl BehaviorNode for Boom {
    async fn tick(&mut self, _ctx: &Context) -> anyhow::Result<NodeStatus> {
        anyhow::bail!("the gripper is jammed")
    }
}

pub(crate) struct Harness {
    pub(crate) clock: Clock,
    pub(crate) ctx: Context,
    pub(crate) log: Log,
    pub(crate) motor: Receiver<Twist>,
    registry: NodeRegistry,
}

impl Harness {
    pub(crate) async fn new() -> Harness {
        let clock = Clock::simulated();
        let ctx = Context::builder("test")
            .clock(clock.clone())
            .build()
            .await
            .unwrap();
        let motor = ctx.subscribe::<Twist>("/motor/cmd_vel").await.unwrap();
        let log: Log = Arc::default();
        let mut registry = NodeRegistry::new();
        register_builtin_actions(&mut registry);
        let shared = log.clone();
        registry.register(
            "script",
            move |config: Value| -> anyhow::Result<crate::BoxedBehavior> {
                let id = config["id"].as_str().unwrap_or("?").to_owned();
                let statuses: Vec<NodeStatus> = serde_json::from_value(config["statuses"].clone())?;
                anyhow::ensure!(!statuses.is_empty(), "statuses must not be empty");
                Ok(Box::new(Script {
                    id,
                    statuses,
                    next: 0,
                    log: shared.clone(),
                }))
            },
        );
        registry.register(
            "boom",
            |_config: Value| -> anyhow::Result<crate::BoxedBehavior> { Ok(Box::new(Boom)) },
        );
        sync_actions::register(&mut registry, &log);
        Harness {
            clock,
            ctx,
            log,
            motor,
            registry,
        }
    }

    pub(crate) fn load(&self, root: Value) -> BehaviorTree {
        let text = json!({"name": "test", "root": root}).to_string();
        match BehaviorLoader::new(self.registry.clone()).load_tree_from_str("test.json", &text) {
            Ok(tree) => tree,
            Err(e) => panic!("{e}"),
        }
    }

    pub(crate) async fn tick(&self, tree: &mut BehaviorTree) -> NodeStatus {
        tree.tick(&self.ctx).await.unwrap()
    }

    pub(crate) fn advance_ms(&self, ms: u64) {
        self.clock.advance(Duration::from_millis(ms));
    }

    /// The log since the last call.
    pub(crate) fn take_log(&self) -> Vec<String> {
        std::mem::take(&mut *self.log.lock().unwrap())
    }

    /// Every velocity commanded since the last call.
    pub(crate) fn commands(&mut self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        while let Some(twist) = self.motor.try_recv() {
            let twist = twist.unwrap();
            out.push((twist.linear, twist.angular));
        }
        out
    }
}

/// A `script` action node.
pub(crate) fn script(id: &str, statuses: &[&str]) -> Value {
    json!({"type": "node", "node": "script", "config": {"id": id, "statuses": statuses}})
}

pub(crate) fn node(action: &str, config: Value) -> Value {
    json!({"type": "node", "node": action, "config": config})
}

pub(crate) fn composite(ty: &str, children: Vec<Value>) -> Value {
    json!({"type": ty, "children": children})
}

pub(crate) fn log(entries: &[&str]) -> Vec<String> {
    entries.iter().map(|s| s.to_string()).collect()
}
