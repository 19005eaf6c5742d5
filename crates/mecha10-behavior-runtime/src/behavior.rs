//! [`BehaviorNode`]: the trait a custom action implements, and [`BoxedBehavior`].

use std::fmt;

use async_trait::async_trait;
use mecha10_core::{Context, NodeStatus};

use crate::snapshot::TreeSnapshot;

/// A behavior: something that is ticked and reports [`NodeStatus`].
///
/// Custom actions implement it and are registered in a
/// [`NodeRegistry`](crate::NodeRegistry); a loaded [`BehaviorTree`](crate::BehaviorTree)
/// implements it too, so an executor drives a whole tree through the same three calls.
///
/// ```
/// use mecha10_behavior_runtime::{BehaviorNode, NodeStatus};
/// use mecha10_core::Context;
///
/// /// Succeeds on its third tick.
/// struct CountToThree {
///     ticks: u32,
/// }
///
/// #[async_trait::async_trait]
/// impl BehaviorNode for CountToThree {
///     async fn tick(&mut self, _ctx: &Context) -> anyhow::Result<NodeStatus> {
///         self.ticks += 1;
///         Ok(if self.ticks >= 3 { NodeStatus::Success } else { NodeStatus::Running })
///     }
///
///     fn reset(&mut self) {
///         self.ticks = 0;
///     }
/// }
/// ```
#[async_trait]
pub trait BehaviorNode: Send {
    /// Does one step of work and says where the behavior stands. Time is `ctx.now()`.
    async fn tick(&mut self, ctx: &Context) -> anyhow::Result<NodeStatus>;

    /// Stops a behavior that returned `Running` because its parent no longer wants it (a
    /// higher-priority branch took over, a timeout fired, the executor was interrupted).
    /// A behavior that commands actuators should command them to rest here. The default
    /// calls [`reset`](BehaviorNode::reset).
    async fn halt(&mut self, ctx: &Context) -> anyhow::Result<()> {
        let _ = ctx;
        self.reset();
        Ok(())
    }

    /// Forgets all progress, as if never ticked. The default does nothing.
    fn reset(&mut self) {}

    /// A short name for status snapshots and logs; the type's name by default.
    fn name(&self) -> &str {
        let full = std::any::type_name::<Self>();
        let before_generics = full.split('<').next().unwrap_or(full);
        before_generics
            .rsplit("::")
            .next()
            .unwrap_or(before_generics)
    }

    /// What kind of behavior this is, for snapshots: `"action"` by default.
    fn kind(&self) -> &str {
        "action"
    }

    /// The status of every node inside, for behaviors that are trees; `None` for actions.
    fn snapshot(&self) -> Option<TreeSnapshot> {
        None
    }
}

/// A behavior behind a box: what factories return and what
/// [`BehaviorLoader::load_from_file`](crate::BehaviorLoader::load_from_file) gives.
pub type BoxedBehavior = Box<dyn BehaviorNode>;

impl fmt::Debug for dyn BehaviorNode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BehaviorNode")
            .field("kind", &self.kind())
            .field("name", &self.name())
            .finish()
    }
}
