//! [`BehaviorTree`]: a loaded tree and the interpreter that ticks it.
//!
//! The nodes sit in one `Vec` in pre-order, so a node's subtree is the index range
//! `id..end` and its first child is `id + 1`. A tick walks the tree with an explicit
//! stack instead of recursion, so one plain `async fn` drives the whole tree: built-in
//! nodes are ticked by a `match` without allocating or awaiting, and only custom
//! [`BehaviorNode`]s (and publishing at the end of the tick) await.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use async_trait::async_trait;
use mecha10_core::{Clock, Context, NodeStatus};

use crate::actions::Action;
use crate::behavior::{BehaviorNode, BoxedBehavior};
use crate::io::Io;
use crate::snapshot::{NodeSnapshot, TreeSnapshot};
use crate::spec::ParallelPolicy;
use crate::sync_action::{BoxedSyncAction, Outbox, Tick};

use NodeStatus::{Failure, Running, Success};

/// A node of the arena with its state.
#[derive(Debug)]
pub(crate) enum Node {
    Sequence {
        current: u32,
    },
    Selector {
        running: u32,
    },
    Parallel {
        policy: ParallelPolicy,
    },
    Inverter,
    ForceSuccess,
    ForceFailure,
    Repeat {
        count: Option<u64>,
        done: u64,
    },
    Retry {
        max_attempts: u64,
        failures: u64,
    },
    Timeout {
        limit: Duration,
        started: Option<Duration>,
    },
    Cooldown {
        period: Duration,
        finished_at: Option<Duration>,
    },
    Delay {
        wait: Duration,
        started: Option<Duration>,
    },
    Subtree,
    Action(Action),
    Custom(BoxedBehavior),
    Sync(BoxedSyncAction),
}

#[derive(Debug)]
pub(crate) struct Slot {
    pub(crate) node: Node,
    /// One past the last node of this node's subtree.
    pub(crate) end: u32,
    /// What the node returned when last ticked; `None` before that and after a halt.
    pub(crate) status: Option<NodeStatus>,
    /// Set on a `parallel`'s child that finished during the parallel's current run.
    pub(crate) latched: bool,
    /// The tick the node was last ticked in.
    pub(crate) stamp: u64,
}

/// What does not change while the tree runs, kept apart so the hot slots stay small.
#[derive(Debug, Clone)]
pub(crate) struct SlotInfo {
    pub(crate) parent: Option<u32>,
    pub(crate) depth: u16,
    pub(crate) path: String,
    pub(crate) kind: &'static str,
    pub(crate) name: String,
    pub(crate) label: String,
}

impl SlotInfo {
    /// `action `name` at path`, for errors.
    fn describe(&self) -> String {
        format!("action `{}` at {}", self.name, self.path)
    }
}

/// The tick's time, read from the clock once, when a node first needs it: every node of
/// a tick sees the same instant, and a tick of untimed nodes does not read the clock.
pub(crate) struct Now<'c> {
    pub(crate) clock: &'c Clock,
    pub(crate) at: Option<Duration>,
}

impl Now<'_> {
    #[inline]
    pub(crate) fn get(&mut self) -> Duration {
        match self.at {
            Some(at) => at,
            None => {
                let at = self.clock.now();
                self.at = Some(at);
                at
            }
        }
    }
}

enum Step {
    Child(u32),
    Done(NodeStatus),
    Custom,
    Sync,
    /// Halt what runs in `from..to`, then finish with `then`.
    Halt {
        from: u32,
        to: u32,
        then: NodeStatus,
    },
}

/// A behavior tree loaded by [`BehaviorLoader`](crate::BehaviorLoader), ready to tick.
///
/// It is a [`BehaviorNode`] itself. Ticking it through the trait (as `BoxedBehavior`)
/// costs one boxed future per tick for the whole tree; the inherent
/// [`tick`](BehaviorTree::tick) costs none.
///
/// The first tick declares the tree's publishers and sensor watches on the context it is
/// given; tick a tree with one context only.
#[derive(Debug)]
pub struct BehaviorTree {
    name: String,
    description: Option<String>,
    slots: Vec<Slot>,
    info: Vec<SlotInfo>,
    io: Io,
    outbox: Outbox,
    stack: Vec<u32>,
    ticks: u64,
    status: Option<NodeStatus>,
    files: Vec<PathBuf>,
}

impl BehaviorTree {
    pub(crate) fn new(
        name: String,
        description: Option<String>,
        slots: Vec<Slot>,
        info: Vec<SlotInfo>,
        io: Io,
        files: Vec<PathBuf>,
    ) -> Self {
        let depth = info.iter().map(|i| i.depth as usize).max().unwrap_or(0);
        Self {
            name,
            description,
            slots,
            info,
            io,
            outbox: Outbox::default(),
            stack: Vec::with_capacity(depth + 1),
            ticks: 0,
            status: None,
            files,
        }
    }

    /// The files the tree was loaded from: its own (if it came from one) and every
    /// subtree file, canonicalized. An executor watches these for hot reload.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// The behavior's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The topics the tree's built-in actions command (velocity topics of `move`, `wander`
    /// and `stop`), each once, in the order the tree first uses them: what its executor
    /// publishes on besides its own status. Custom actions' topics are their own business
    /// and not included. The paths are the file's; [`commanded_topics_under`] gives where
    /// they go.
    ///
    /// [`commanded_topics_under`]: BehaviorTree::commanded_topics_under
    pub fn commanded_topics(&self) -> Vec<&str> {
        self.io.command_paths().collect()
    }

    /// The topics the tree's built-in actions command when a context with the topic table
    /// `table` ticks it ([`command_topic`](crate::command_topic): the executor's `cmd_vel`
    /// entry moves `/motor/cmd_vel`), each once, in the order the tree first uses them.
    pub fn commanded_topics_under(
        &self,
        table: &mecha10_core::TopicsConfig,
    ) -> Vec<mecha10_core::messaging::TopicPath> {
        let mut out = Vec::new();
        for topic in self.io.command_topics() {
            let resolved = crate::command_topic(table, topic);
            if !out.contains(&resolved) {
                out.push(resolved);
            }
        }
        out
    }

    /// The sensor topics the tree's built-in actions read (`sensor_check`), each once, in
    /// the order the tree first uses them.
    pub fn sensed_topics(&self) -> Vec<&str> {
        self.io.sensor_paths().collect()
    }

    /// How many nodes the tree has, subtrees expanded.
    pub fn node_count(&self) -> usize {
        self.slots.len()
    }

    /// How many times the tree has been ticked.
    pub fn tick_count(&self) -> u64 {
        self.ticks
    }

    /// What the root returned on the last tick; `None` before the first and after a halt
    /// or reset.
    pub fn status(&self) -> Option<NodeStatus> {
        self.status
    }

    /// Ticks the tree once at the context's current time and publishes what its actions
    /// commanded.
    pub async fn tick(&mut self, ctx: &Context) -> anyhow::Result<NodeStatus> {
        if !self.io.is_bound() {
            // Boxed: declaring publishers is a large future that later ticks need not carry.
            Box::pin(self.io.bind(ctx)).await?;
        }
        self.io.begin_tick();
        self.ticks += 1;
        let mut now = Now {
            clock: ctx.clock(),
            at: None,
        };
        let mut stack = std::mem::take(&mut self.stack);
        stack.clear();
        let result = self.walk(&mut stack, ctx, &mut now).await;
        self.stack = stack;
        if self.io.has_pending() {
            self.io.flush().await?;
        }
        if self.outbox.has_pending() {
            self.outbox.flush(ctx).await?;
        }
        let status = result?;
        self.status = Some(status);
        Ok(status)
    }

    /// Halts every running node (a running `move` or `wander` commands zero) and
    /// publishes that.
    pub async fn halt(&mut self, ctx: &Context) -> anyhow::Result<()> {
        let halted = self.halt_range(0, self.slots.len() as u32, ctx).await;
        self.status = None;
        let flushed = self.io.flush().await;
        let sent = self.outbox.flush(ctx).await;
        halted?;
        flushed?;
        sent?;
        Ok(())
    }

    /// Forgets all progress, cooldowns included, without commanding anything.
    pub fn reset(&mut self) {
        for slot in &mut self.slots {
            slot.status = None;
            slot.latched = false;
            match &mut slot.node {
                Node::Custom(b) => b.reset(),
                Node::Sync(a) => a.reset(),
                Node::Cooldown { finished_at, .. } => *finished_at = None,
                other => stop_builtin(other, None),
            }
        }
        self.io.clear_pending();
        self.outbox.clear();
        self.status = None;
    }

    /// Readies a finished tree for its next run, as an executor does when the root returned
    /// Success or Failure (the classic rule: a finished root starts over on the next tick).
    /// Like [`reset`](BehaviorTree::reset) it forgets every node's progress and resets custom
    /// actions, but cooldowns keep their clocks: a cooldown limits how often its child runs
    /// across runs of the tree too. Commands nothing; the tick count goes on.
    pub fn restart(&mut self) {
        for slot in &mut self.slots {
            slot.status = None;
            slot.latched = false;
            match &mut slot.node {
                Node::Custom(b) => b.reset(),
                Node::Sync(a) => a.reset(),
                Node::Cooldown { .. } => {}
                other => stop_builtin(other, None),
            }
        }
        self.io.clear_pending();
        self.outbox.clear();
        self.status = None;
    }

    /// The last status of every node, in pre-order, for `/behavior/status`.
    pub fn snapshot(&self) -> TreeSnapshot {
        let nodes = self
            .slots
            .iter()
            .zip(&self.info)
            .enumerate()
            .map(|(id, (slot, info))| NodeSnapshot {
                id: id as u32,
                parent: info.parent,
                depth: info.depth,
                path: info.path.clone(),
                kind: info.kind.to_owned(),
                name: info.name.clone(),
                status: slot.status,
                active: slot.stamp == self.ticks && self.ticks > 0,
            })
            .collect();
        TreeSnapshot {
            behavior: self.name.clone(),
            tick: self.ticks,
            status: self.status,
            nodes,
        }
    }

    /// The tree as an indented outline, subtrees expanded.
    pub fn outline(&self) -> String {
        let lines: Vec<(usize, String)> = self
            .info
            .iter()
            .map(|i| (i.depth as usize, i.label.clone()))
            .collect();
        crate::outline::render(&self.name, self.description.as_deref(), &lines)
    }

    async fn walk(
        &mut self,
        stack: &mut Vec<u32>,
        ctx: &Context,
        now: &mut Now<'_>,
    ) -> anyhow::Result<NodeStatus> {
        let mut id = 0u32;
        let mut step = self.enter(id, now);
        loop {
            match step {
                Step::Child(child) => {
                    // Leaves are finished on the spot: no trip through the stack.
                    let slot = &mut self.slots[child as usize];
                    let status = match &mut slot.node {
                        Node::Action(action) => action.tick(now, &mut self.io),
                        Node::Sync(action) => {
                            let mut tick = Tick::new(ctx, now.clock, &mut now.at, &mut self.outbox);
                            action
                                .tick(&mut tick)
                                .with_context(|| self.info[child as usize].describe())?
                        }
                        Node::Custom(behavior) => behavior
                            .tick(ctx)
                            .await
                            .with_context(|| self.info[child as usize].describe())?,
                        _ => {
                            stack.push(id);
                            id = child;
                            step = self.enter(child, now);
                            continue;
                        }
                    };
                    let slot = &mut self.slots[child as usize];
                    slot.status = Some(status);
                    slot.stamp = self.ticks;
                    step = self.resume(id, child, status, now);
                }
                Step::Done(status) => {
                    let slot = &mut self.slots[id as usize];
                    slot.status = Some(status);
                    slot.stamp = self.ticks;
                    match stack.pop() {
                        None => return Ok(status),
                        Some(parent) => {
                            step = self.resume(parent, id, status, now);
                            id = parent;
                        }
                    }
                }
                Step::Custom => {
                    let info = &self.info[id as usize];
                    let Node::Custom(behavior) = &mut self.slots[id as usize].node else {
                        anyhow::bail!("internal: {} is not a custom node", info.path);
                    };
                    let status = behavior.tick(ctx).await.with_context(|| info.describe())?;
                    step = Step::Done(status);
                }
                Step::Sync => {
                    let info = &self.info[id as usize];
                    let Node::Sync(action) = &mut self.slots[id as usize].node else {
                        anyhow::bail!("internal: {} is not a sync action", info.path);
                    };
                    let mut tick = Tick::new(ctx, now.clock, &mut now.at, &mut self.outbox);
                    let status = action.tick(&mut tick).with_context(|| info.describe())?;
                    step = Step::Done(status);
                }
                Step::Halt { from, to, then } => {
                    self.halt_range(from, to, ctx).await?;
                    step = Step::Done(then);
                }
            }
        }
    }

    /// The first step of ticking node `id`.
    fn enter(&mut self, id: u32, now: &mut Now<'_>) -> Step {
        let first = id + 1;
        let slot = &mut self.slots[id as usize];
        let end = slot.end;
        match &mut slot.node {
            Node::Sequence { current } => Step::Child(if *current == 0 { first } else { *current }),
            Node::Selector { .. }
            | Node::Inverter
            | Node::ForceSuccess
            | Node::ForceFailure
            | Node::Repeat { .. }
            | Node::Retry { .. }
            | Node::Subtree => Step::Child(first),
            Node::Parallel { .. } => self.next_in_parallel(id, first),
            Node::Timeout { limit, started } => {
                let now = now.get();
                let since = *started.get_or_insert(now);
                if now.saturating_sub(since) >= *limit {
                    *started = None;
                    Step::Halt {
                        from: first,
                        to: end,
                        then: Failure,
                    }
                } else {
                    Step::Child(first)
                }
            }
            Node::Cooldown {
                period,
                finished_at,
            } => {
                if finished_at.is_some_and(|at| now.get().saturating_sub(at) < *period) {
                    Step::Done(Failure)
                } else {
                    Step::Child(first)
                }
            }
            Node::Delay { wait, started } => {
                let now = now.get();
                let since = *started.get_or_insert(now);
                if now.saturating_sub(since) < *wait {
                    Step::Done(Running)
                } else {
                    Step::Child(first)
                }
            }
            Node::Action(action) => Step::Done(action.tick(now, &mut self.io)),
            Node::Custom(_) => Step::Custom,
            Node::Sync(_) => Step::Sync,
        }
    }

    /// The next step of node `id` after its child `child` returned `status`.
    fn resume(&mut self, id: u32, child: u32, status: NodeStatus, now: &mut Now<'_>) -> Step {
        let next_sibling = self.slots[child as usize].end;
        let slot = &mut self.slots[id as usize];
        let end = slot.end;
        match &mut slot.node {
            Node::Sequence { current } => match status {
                Running => {
                    *current = child;
                    Step::Done(Running)
                }
                Failure => {
                    *current = 0;
                    Step::Done(Failure)
                }
                Success if next_sibling < end => {
                    *current = next_sibling;
                    Step::Child(next_sibling)
                }
                Success => {
                    *current = 0;
                    Step::Done(Success)
                }
            },
            Node::Selector { running } => match status {
                Failure if next_sibling < end => Step::Child(next_sibling),
                Failure => {
                    *running = 0;
                    Step::Done(Failure)
                }
                Success | Running => {
                    let previous =
                        std::mem::replace(running, if status == Running { child } else { 0 });
                    if previous > child {
                        Step::Halt {
                            from: next_sibling,
                            to: end,
                            then: status,
                        }
                    } else {
                        Step::Done(status)
                    }
                }
            },
            Node::Parallel { .. } => {
                if status.is_done() {
                    self.slots[child as usize].latched = true;
                }
                self.next_in_parallel(id, next_sibling)
            }
            Node::Inverter => Step::Done(match status {
                Success => Failure,
                Failure => Success,
                Running => Running,
            }),
            Node::ForceSuccess => Step::Done(if status == Failure { Success } else { status }),
            Node::ForceFailure => Step::Done(if status == Success { Failure } else { status }),
            Node::Repeat { count, done } => match status {
                Success => {
                    *done += 1;
                    if count.is_some_and(|n| *done >= n) {
                        *done = 0;
                        Step::Done(Success)
                    } else {
                        Step::Done(Running)
                    }
                }
                Failure => {
                    *done = 0;
                    Step::Done(Failure)
                }
                Running => Step::Done(Running),
            },
            Node::Retry {
                max_attempts,
                failures,
            } => match status {
                Failure => {
                    *failures += 1;
                    if *failures >= *max_attempts {
                        *failures = 0;
                        Step::Done(Failure)
                    } else {
                        Step::Done(Running)
                    }
                }
                Success => {
                    *failures = 0;
                    Step::Done(Success)
                }
                Running => Step::Done(Running),
            },
            Node::Timeout { started, .. } | Node::Delay { started, .. } => {
                if status.is_done() {
                    *started = None;
                }
                Step::Done(status)
            }
            Node::Cooldown { finished_at, .. } => {
                if status.is_done() {
                    *finished_at = Some(now.get());
                }
                Step::Done(status)
            }
            Node::Subtree | Node::Action(_) | Node::Custom(_) | Node::Sync(_) => Step::Done(status),
        }
    }

    /// For parallel `id`: tick its next unfinished child from `from` on, or decide.
    fn next_in_parallel(&mut self, id: u32, mut from: u32) -> Step {
        let end = self.slots[id as usize].end;
        while from < end {
            let slot = &self.slots[from as usize];
            if !slot.latched {
                return Step::Child(from);
            }
            from = slot.end;
        }
        let Node::Parallel { policy } = self.slots[id as usize].node else {
            return Step::Done(Failure);
        };
        let (mut children, mut succeeded, mut failed) = (0usize, 0usize, 0usize);
        let mut c = id + 1;
        while c < end {
            let slot = &self.slots[c as usize];
            children += 1;
            if slot.latched {
                match slot.status {
                    Some(Success) => succeeded += 1,
                    Some(Failure) => failed += 1,
                    _ => {}
                }
            }
            c = slot.end;
        }
        let required = policy.required(children).min(children);
        let then = if succeeded >= required {
            Success
        } else if failed > children - required {
            Failure
        } else {
            return Step::Done(Running);
        };
        Step::Halt {
            from: id + 1,
            to: end,
            then,
        }
    }

    /// Halts every running node in `from..to`, deepest first, and clears parallel latches.
    async fn halt_range(&mut self, from: u32, to: u32, ctx: &Context) -> anyhow::Result<()> {
        let mut result = Ok(());
        for id in (from..to).rev() {
            let slot = &mut self.slots[id as usize];
            slot.latched = false;
            if slot.status != Some(Running) {
                continue;
            }
            slot.status = None;
            match &mut slot.node {
                Node::Custom(behavior) => {
                    if let Err(e) = behavior.halt(ctx).await {
                        let e = e.context(format!("halting {}", self.info[id as usize].describe()));
                        result = result.and(Err(e));
                    }
                }
                Node::Sync(action) => {
                    let mut at = None;
                    let mut tick = Tick::new(ctx, ctx.clock(), &mut at, &mut self.outbox);
                    if let Err(e) = action.halt(&mut tick) {
                        let e = e.context(format!("halting {}", self.info[id as usize].describe()));
                        result = result.and(Err(e));
                    }
                }
                other => stop_builtin(other, Some(&mut self.io)),
            }
        }
        result
    }
}

/// Halts (with `io`) or resets (without) a built-in node. A cooldown keeps its clock when
/// halted: the child did not finish.
fn stop_builtin(node: &mut Node, io: Option<&mut Io>) {
    match node {
        Node::Sequence { current } => *current = 0,
        Node::Selector { running } => *running = 0,
        Node::Repeat { done, .. } => *done = 0,
        Node::Retry { failures, .. } => *failures = 0,
        Node::Timeout { started, .. } | Node::Delay { started, .. } => *started = None,
        Node::Action(action) => match io {
            Some(io) => action.halt(io),
            None => action.reset(),
        },
        Node::Parallel { .. }
        | Node::Inverter
        | Node::ForceSuccess
        | Node::ForceFailure
        | Node::Cooldown { .. }
        | Node::Subtree
        | Node::Custom(_)
        | Node::Sync(_) => {}
    }
}

#[async_trait]
impl BehaviorNode for BehaviorTree {
    async fn tick(&mut self, ctx: &Context) -> anyhow::Result<NodeStatus> {
        BehaviorTree::tick(self, ctx).await
    }

    async fn halt(&mut self, ctx: &Context) -> anyhow::Result<()> {
        BehaviorTree::halt(self, ctx).await
    }

    fn reset(&mut self) {
        BehaviorTree::reset(self);
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn kind(&self) -> &str {
        "tree"
    }

    fn snapshot(&self) -> Option<TreeSnapshot> {
        Some(BehaviorTree::snapshot(self))
    }
}
