//! The Mecha10 node API.
//!
//! A node is a value implementing [`NodeImpl`]: [`init`](NodeImpl::init) builds it from its
//! config, [`run`](NodeImpl::run) is its life, and a [`Context`] is its only door to the world:
//! publish and receive by semantic names that the node's [`TopicsConfig`] maps to topic paths,
//! typed subscriptions, the latest message of a topic, the clock, and the stop signal.
//! `#[derive(Node)]` with `#[node(name = "...")]` gives the node its name.
//!
//! ```
//! use mecha10_core::prelude::*;
//!
//! #[derive(Debug, Clone, Serialize, Deserialize)]
//! pub struct EchoConfig {
//!     pub topics: TopicsConfig,
//! }
//!
//! #[derive(Debug, Node)]
//! #[node(name = "echo")]
//! pub struct Echo;
//!
//! #[async_trait]
//! impl NodeImpl for Echo {
//!     type Config = EchoConfig;
//!     async fn init(_config: Self::Config) -> Result<Self> {
//!         Ok(Echo)
//!     }
//!     async fn run(self, ctx: Context) -> Result<()> {
//!         while let Some(msg) = ctx.recv::<serde_json::Value>("input").await? {
//!             ctx.publish("output", msg).await?;
//!         }
//!         Ok(())
//!     }
//! }
//! ```
//!
//! Configuration lookup (which file, which environment) is in [`config`]; the messages of the
//! framework's own nodes are in [`messages`]. With the feature `testing` (for
//! `[dev-dependencies]`), `testing::NodeHarness` runs one node in a test, on a simulated clock
//! with scripted inputs, and records what it publishes.
#![warn(missing_docs, unreachable_pub)]

pub mod bounded;
mod clock;
pub mod config;
mod context;
mod error;
mod image;
pub mod messages;
mod node;
pub mod prelude;
mod registry;
mod status;
#[cfg(feature = "testing")]
pub mod testing;
mod topics;
pub mod traffic;

pub use clock::Clock;
pub use context::{Context, ContextBuilder, Receiver, SubscriptionDrops, Watch};
pub use error::{config_error, invalid_field, Error, Result};
pub use node::{run_node, Node, NodeEntry, NodeFuture, NodeImpl, NodeLaunch};
pub use registry::{registered_nodes, registrations, NodeRegistration};
pub use status::NodeStatus;
pub use topics::{default_qos, QosOverride, QosSide, TopicsConfig};
pub use traffic::{Traffic, TrafficSnapshot};

/// Re-exported for the code `#[derive(Node)]` generates.
#[doc(hidden)]
pub use async_trait;
/// What the code `#[derive(Node)]` generates calls.
#[doc(hidden)]
pub mod __private {
    pub use crate::registry::register;
}
/// The bus, re-exported so node crates need no second dependency for it.
pub use mecha10_messaging as messaging;
