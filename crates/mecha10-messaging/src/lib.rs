//! The Mecha10 bus: named topics carrying enveloped messages between nodes.
//!
//! A [`Bus`] is one per process. [`Bus::in_process`] reaches the nodes of this process only;
//! [`Bus::connect`] (feature `zenoh`, on by default) also reaches other processes and machines
//! over [zenoh](https://zenoh.io), embedded, with no broker to start; with feature `shm` (on by
//! default, Linux only) processes of one machine exchange messages through shared memory
//! instead. Every message travels in
//! an [`Envelope`] (`publisher`, `timestamp_ns`, `seq`, payload); payloads are JSON for typed
//! messages and raw bytes for images and other large data.
//!
//! Subscribers read from bounded queues. A slow best-effort subscriber never blocks a
//! publisher: when its queue is full the oldest message is dropped and counted
//! ([`Subscription::dropped`]). When both ends are `reliable` ([`Qos`]), the publisher waits
//! for room instead, for at most `max_block`. A [`Publisher`] sends each message
//! by every transport that reaches someone, deciding that once per message.
//!
//! ```
//! use mecha10_messaging::{Bus, QueueOptions, TopicPath};
//!
//! # #[tokio::main(flavor = "current_thread")]
//! # async fn main() -> Result<(), mecha10_messaging::Error> {
//! let bus = Bus::in_process();
//! let topic = TopicPath::new("/chatter")?;
//! let sub = bus.subscribe(topic.clone(), QueueOptions::default()).await?;
//! let publisher = bus.publisher(&topic, "speaker").await?;
//! publisher.publish_json(&"hello").await?;
//! let message = sub.recv().await.expect("delivered");
//! assert_eq!(message.decode::<String>()?, "hello");
//! assert_eq!(message.seq, 0);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs, unreachable_pub)]

#[cfg(feature = "zenoh")]
mod announce;
mod bus;
#[cfg(feature = "zenoh")]
mod directory;
mod envelope;
mod error;
#[cfg(feature = "zenoh")]
mod foreign;
#[cfg(feature = "zenoh")]
mod gateway;
#[cfg(feature = "zenoh")]
mod history;
mod network;
mod presence;
#[cfg(unix)]
mod process;
mod qos;
mod queue;
#[cfg(m10_shm)]
mod ring;
mod router;
mod topic;
mod transport;
#[cfg(feature = "zenoh")]
mod zenoh_link;
#[cfg(m10_shm)]
mod zenoh_segments;

pub use bus::{Bus, DropCounter, Publisher, PublisherStats, Subscription};
pub use envelope::{wall_clock_ns, Encoding, Envelope, Payload, PayloadBuf};
pub use error::{Error, Result};
pub use network::{
    check_endpoint, check_listen_endpoint, check_listen_host, env, NetworkConfig, NetworkMode,
    SHARED_MEMORY_POOL_BYTES,
};
pub use presence::{Direction, Presence};
#[cfg(unix)]
pub use process::process_exists;
pub use qos::{Durability, Qos, Reliability, DEFAULT_MAX_BLOCK};
pub use queue::QueueOptions;
pub use topic::{TopicPath, TopicPattern};
#[cfg(m10_shm)]
pub use zenoh_segments::release_zenoh_segments;

#[cfg(feature = "zenoh")]
impl Bus {
    /// The zenoh session under this bus, for tools that need zenoh itself (routers,
    /// benchmarks); `None` for an in-process bus.
    pub fn zenoh_session(&self) -> Option<&zenoh::Session> {
        self.link().map(|l| l.session())
    }
}
