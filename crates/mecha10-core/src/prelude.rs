//! Everything a node's source needs: `use mecha10_core::prelude::*;`.

pub use crate::clock::Clock;
pub use crate::context::{Context, Receiver, Watch};
pub use crate::error::Result;
pub use crate::messages::{Image, LaserScan, ObstacleDistance, Odometry, Twist};
pub use crate::node::{Node, NodeImpl};
pub use crate::status::NodeStatus;
pub use crate::topics::TopicsConfig;
pub use async_trait::async_trait;
pub use mecha10_macros::Node;
pub use serde::{Deserialize, Serialize};
pub use serde_json::json;
pub use std::path::PathBuf;
pub use std::time::Duration;
/// Logging: `tracing::info!(...)` works in a node with no dependency of its own on `tracing`.
pub use tracing;
