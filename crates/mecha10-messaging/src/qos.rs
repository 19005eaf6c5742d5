//! Quality of service: what a publisher or subscriber promises about loss, queueing and late
//! joiners. The names and defaults follow ROS 2's.
//!
//! | | `best_effort` | `reliable` |
//! |---|---|---|
//! | subscriber's queue full | the oldest message is dropped and counted | the publisher waits for room, at most `max_block`, then its `publish` fails |
//!
//! Both sides choose. A message is held back for a subscriber only when both the publisher
//! and that subscriber are `reliable`; a `reliable` subscriber of a `best_effort` publisher
//! gets best effort, and a warning names both. `transient_local` works the same way: a
//! publisher keeps its last `depth` messages, and a subscriber that also asks for
//! `transient_local` gets them when it joins.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::queue::QueueOptions;

/// Whether a full subscriber queue drops or holds back the publisher.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    /// A full queue drops its oldest message and counts the drop: for sensor streams, where
    /// fresh data beats a backlog.
    #[default]
    BestEffort,
    /// Lossless: a publisher waits for room, bounded by [`Qos::max_block`], then reports an
    /// error. For commands and status.
    Reliable,
}

/// Whether a late subscriber gets messages published before it joined.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Durability {
    /// Only messages published after the subscription.
    #[default]
    Volatile,
    /// The publisher keeps its last `depth` messages for subscribers that join later and ask
    /// for them: for `/behavior/status`, configurations and maps.
    TransientLocal,
}

/// A publisher's or subscriber's quality of service.
///
/// ```
/// use mecha10_messaging::{Durability, Qos, Reliability};
///
/// let status = Qos::reliable().transient_local(1);
/// assert_eq!(status.reliability, Reliability::Reliable);
/// assert_eq!((status.durability, status.depth), (Durability::TransientLocal, 1));
/// assert_eq!(Qos::default().depth, 64);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// See [`Reliability`].
    pub reliability: Reliability,
    /// See [`Durability`].
    pub durability: Durability,
    /// A subscriber's queue size; a `transient_local` publisher's kept history. At least 1.
    pub depth: usize,
    /// How long a `reliable` publisher waits for a full subscriber queue before its
    /// `publish` fails (DDS's `max_blocking_time`, 100 ms by default).
    pub max_block: Duration,
}

/// The default wait of a reliable publisher, as DDS's `max_blocking_time`.
pub const DEFAULT_MAX_BLOCK: Duration = Duration::from_millis(100);

impl Default for Qos {
    /// Best effort, volatile, a queue of 64: what every topic had before QoS existed.
    fn default() -> Self {
        Self {
            reliability: Reliability::BestEffort,
            durability: Durability::Volatile,
            depth: QueueOptions::default().capacity,
            max_block: DEFAULT_MAX_BLOCK,
        }
    }
}

impl Qos {
    /// Sensor streams: best effort, a queue of 5 (ROS 2's sensor-data profile).
    pub fn sensor_data() -> Self {
        Self {
            depth: 5,
            ..Self::default()
        }
    }

    /// Commands and status: reliable, a queue of 10 (ROS 2's default profile).
    pub fn reliable() -> Self {
        Self {
            reliability: Reliability::Reliable,
            depth: 10,
            ..Self::default()
        }
    }

    /// The same, keeping the last `depth` messages for late subscribers.
    pub fn transient_local(self, depth: usize) -> Self {
        Self {
            durability: Durability::TransientLocal,
            depth,
            ..self
        }
    }

    /// The same with another queue size.
    pub fn depth(self, depth: usize) -> Self {
        Self { depth, ..self }
    }

    pub(crate) fn is_reliable(&self) -> bool {
        self.reliability == Reliability::Reliable
    }

    pub(crate) fn keeps_history(&self) -> bool {
        self.durability == Durability::TransientLocal
    }
}

impl From<QueueOptions> for Qos {
    /// A best-effort, volatile subscription with the queue's capacity.
    fn from(options: QueueOptions) -> Self {
        Self {
            depth: options.capacity,
            ..Self::default()
        }
    }
}

impl std::fmt::Display for Reliability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Reliability::BestEffort => "best_effort",
            Reliability::Reliable => "reliable",
        })
    }
}

impl std::fmt::Display for Durability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        })
    }
}
