//! [`SyncAction`]: a custom action that answers at once, ticked like a built-in action.
//!
//! A [`BehaviorNode`](crate::BehaviorNode)'s `tick` is an `async fn` (through
//! `async_trait`), so every tick of one allocates a boxed future: about three times what a
//! built-in action costs. Most actions never wait: they read the clock and the latest
//! sensor values, decide, and command. Written as a `SyncAction` (BehaviorTree.CPP's
//! `SyncActionNode`), such an action is ticked by the tree in place, with no future at all,
//! and what it publishes goes out when the tick ends, as the built-in actions' commands do.

use std::time::Duration;

use mecha10_core::messaging::{Encoding, TopicPath};
use mecha10_core::{Clock, Context, NodeStatus};
use serde::Serialize;

/// An action whose tick never waits. Register it with
/// [`NodeRegistry::register_sync`](crate::NodeRegistry::register_sync).
///
/// ```
/// use mecha10_behavior_runtime::{NodeStatus, SyncAction, Tick};
///
/// /// Publishes a heartbeat and succeeds on every tick.
/// struct Beat {
///     count: u64,
/// }
///
/// impl SyncAction for Beat {
///     fn tick(&mut self, tick: &mut Tick<'_>) -> anyhow::Result<NodeStatus> {
///         self.count += 1;
///         tick.publish("/beat", &self.count)?;
///         Ok(NodeStatus::Success)
///     }
/// }
/// ```
pub trait SyncAction: Send {
    /// Does one step of work and says where the action stands. Time is `tick.now()`;
    /// what it publishes leaves when the tree's tick ends.
    fn tick(&mut self, tick: &mut Tick<'_>) -> anyhow::Result<NodeStatus>;

    /// Stops an action that returned `Running` because its parent no longer wants it; an
    /// action that commands actuators should command them to rest here. The default calls
    /// [`reset`](SyncAction::reset).
    fn halt(&mut self, tick: &mut Tick<'_>) -> anyhow::Result<()> {
        let _ = tick;
        self.reset();
        Ok(())
    }

    /// Forgets all progress, as if never ticked. The default does nothing.
    fn reset(&mut self) {}
}

impl std::fmt::Debug for dyn SyncAction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SyncAction")
    }
}

/// A [`SyncAction`] behind a box: what [`register_sync`](crate::NodeRegistry::register_sync)
/// factories return.
pub type BoxedSyncAction = Box<dyn SyncAction>;

/// What a [`SyncAction`] sees of the tick: the context, the tick's time, and an outbox.
pub struct Tick<'a> {
    ctx: &'a Context,
    clock: &'a Clock,
    /// The tick's time once some node has read it (see `tree::Now`).
    at: &'a mut Option<Duration>,
    outbox: &'a mut Outbox,
}

impl<'a> Tick<'a> {
    pub(crate) fn new(
        ctx: &'a Context,
        clock: &'a Clock,
        at: &'a mut Option<Duration>,
        outbox: &'a mut Outbox,
    ) -> Self {
        Self {
            ctx,
            clock,
            at,
            outbox,
        }
    }

    /// The context that ticks the tree: its node name, topic table, subscriptions
    /// (`Watch::latest` reads without waiting).
    pub fn ctx(&self) -> &Context {
        self.ctx
    }

    /// The tick's time on the context's clock, the same for every node of the tick.
    pub fn now(&mut self) -> Duration {
        *self.at.get_or_insert_with(|| self.clock.now())
    }

    /// Queues `msg`, as JSON, for the topic `path`; it is published when the tree's tick ends,
    /// after the built-in actions' commands, in the order queued.
    pub fn publish<T: Serialize + ?Sized>(&mut self, path: &str, msg: &T) -> anyhow::Result<()> {
        let topic = TopicPath::new(path)?;
        let bytes = serde_json::to_vec(msg)?;
        self.outbox.pending.push((topic, bytes));
        Ok(())
    }
}

/// The messages sync actions queued during a tick.
#[derive(Debug, Default)]
pub(crate) struct Outbox {
    pending: Vec<(TopicPath, Vec<u8>)>,
}

impl Outbox {
    pub(crate) fn has_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    pub(crate) fn clear(&mut self) {
        self.pending.clear();
    }

    /// Publishes what was queued, in order, through the context's publishers.
    pub(crate) async fn flush(&mut self, ctx: &Context) -> anyhow::Result<()> {
        for (topic, bytes) in self.pending.drain(..) {
            let publisher = ctx.publisher(&topic).await?;
            publisher.publish(Encoding::Json, bytes.into()).await?;
        }
        Ok(())
    }
}
