//! What a node's code has sent and received: counted by its [`Context`](crate::Context), read
//! by whoever launched the node (the node process answers `mecha10 dev`'s dashboard and
//! `mecha10 nodes list` with it).
//!
//! ```
//! use mecha10_core::{Context, Traffic};
//! # #[tokio::main(flavor = "current_thread")]
//! # async fn main() -> anyhow::Result<()> {
//! let traffic = Traffic::default();
//! let ctx = Context::builder("talker").traffic(traffic.clone()).build().await?;
//! ctx.publish_to("/chatter", &"hi").await?;
//! let seen = traffic.snapshot().expect("the context is alive");
//! assert_eq!((seen.node.as_str(), seen.published, seen.received), ("talker", 1, 0));
//! # Ok(())
//! # }
//! ```

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Weak};

use parking_lot::Mutex;

use serde::{Deserialize, Serialize};

/// The zenoh key expression under which every node process answers with its nodes'
/// [`TrafficSnapshot`]s (a JSON array): `m10/@node/<zenoh session id>/traffic`.
pub fn traffic_key(session_id: &str) -> String {
    format!("m10/@node/{session_id}/traffic")
}

/// The key expression that asks every node process at once.
pub const ALL_TRAFFIC: &str = "m10/@node/*/traffic";

/// Counts of one node's messages, at one moment.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrafficSnapshot {
    /// The node's name.
    pub node: String,
    /// Messages the node published, on every topic.
    pub published: u64,
    /// Messages the node's code took from its subscriptions.
    pub received: u64,
    /// Messages lost because the node read too slowly.
    pub dropped: u64,
    /// Times the node's code held its thread for 100 ms or more without yielding (a long
    /// computation or a blocking call in async code): the node process's watchdog counts
    /// them.
    #[serde(default)]
    pub blocked: u64,
    /// The longest of those, ms.
    #[serde(default)]
    pub blocked_longest_ms: u64,
}

/// A handle on one node's counts. The launcher makes it, hands it to the node in its
/// [`NodeLaunch`](crate::NodeLaunch), and reads it while the node runs; cloning shares it.
#[derive(Clone, Default)]
pub struct Traffic {
    inner: Arc<TrafficInner>,
}

#[derive(Default)]
struct TrafficInner {
    received: AtomicU64,
    blocked: AtomicU64,
    blocked_longest_ms: AtomicU64,
    running: std::sync::atomic::AtomicBool,
    source: Mutex<Option<Weak<dyn TrafficSource>>>,
}

impl std::fmt::Debug for Traffic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Traffic")
            .field("received", &self.inner.received.load(Ordering::Relaxed))
            .finish()
    }
}

/// What the context behind a [`Traffic`] reports about itself.
pub(crate) trait TrafficSource: Send + Sync {
    fn node(&self) -> &str;
    fn published(&self) -> u64;
    fn dropped(&self) -> u64;
}

impl Traffic {
    /// The counts now; `None` before the node's context exists or after it is gone.
    pub fn snapshot(&self) -> Option<TrafficSnapshot> {
        let source = self.inner.source.lock().as_ref()?.upgrade()?;
        Some(TrafficSnapshot {
            node: source.node().to_owned(),
            published: source.published(),
            received: self.inner.received.load(Ordering::Relaxed),
            dropped: source.dropped(),
            blocked: self.inner.blocked.load(Ordering::Relaxed),
            blocked_longest_ms: self.inner.blocked_longest_ms.load(Ordering::Relaxed),
        })
    }

    /// Notes that the node's `init` is done and its `run` has begun: the watchdog counts the
    /// blocks of `run`, not the work of starting.
    pub fn mark_running(&self) {
        self.inner.running.store(true, Ordering::Relaxed);
    }

    /// Whether the node's `run` has begun.
    pub fn is_running(&self) -> bool {
        self.inner.running.load(Ordering::Relaxed)
    }

    /// One time the node's code held its thread for `ms` milliseconds without yielding.
    pub fn count_blocked(&self, ms: u64) {
        self.inner.blocked.fetch_add(1, Ordering::Relaxed);
        self.inner
            .blocked_longest_ms
            .fetch_max(ms, Ordering::Relaxed);
    }

    /// Ties the handle to the context it counts: the latest one, when a launcher restarts its
    /// node with the same handle (`received` goes on counting; `published` starts again).
    pub(crate) fn bind(&self, source: Weak<dyn TrafficSource>) {
        *self.inner.source.lock() = Some(source);
    }

    /// One message taken by the node's code.
    pub(crate) fn count_received(&self) {
        self.inner.received.fetch_add(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fixed;
    impl TrafficSource for Fixed {
        fn node(&self) -> &str {
            "n"
        }
        fn published(&self) -> u64 {
            7
        }
        fn dropped(&self) -> u64 {
            2
        }
    }

    #[test]
    fn a_snapshot_needs_a_live_source() {
        let traffic = Traffic::default();
        assert_eq!(traffic.snapshot(), None);
        let source: Arc<dyn TrafficSource> = Arc::new(Fixed);
        traffic.bind(Arc::downgrade(&source));
        traffic.count_received();
        let snapshot = traffic.snapshot().expect("bound");
        assert_eq!(
            (snapshot.published, snapshot.received, snapshot.dropped),
            (7, 1, 2)
        );
        drop(source);
        assert_eq!(traffic.snapshot(), None);
    }

    #[test]
    fn the_key_is_one_per_session_and_the_wildcard_matches_it() {
        assert_eq!(traffic_key("a1b2"), "m10/@node/a1b2/traffic");
        assert_eq!(ALL_TRAFFIC.replace('*', "a1b2"), traffic_key("a1b2"));
    }
}
