//! Custom behavior actions for a Mecha10 robot, registered the way the project README's
//! "Creating Custom Executors" chapter shows.
//!
//! `approach` drives forward until the obstacle sensor reads closer than `stop_distance`,
//! then stops and succeeds:
//!
//! ```json
//! { "type": "node", "node": "approach", "config": { "speed": 0.2, "stop_distance": 0.4 } }
//! ```
//!
//! ```
//! use mecha10_behavior_runtime::{register_builtin_actions, BehaviorLoader, NodeRegistry};
//!
//! let mut registry = NodeRegistry::new();
//! register_builtin_actions(&mut registry);
//! custom_behaviors::register_custom_behaviors(&mut registry);
//! let text = r#"{"root": {"type": "node", "node": "approach", "config": {"speed": 0.2}}}"#;
//! assert!(BehaviorLoader::new(registry).load_from_str("approach.json", text).is_ok());
//! ```

use async_trait::async_trait;
use mecha10_behavior_runtime::{BehaviorNode, BoxedBehavior, NodeRegistry, NodeStatus};
use mecha10_core::messages::{topics, ObstacleDistance, Twist};
use mecha10_core::Context;
use serde::Deserialize;
use serde_json::Value;

/// Registers this crate's actions: `approach`.
pub fn register_custom_behaviors(registry: &mut NodeRegistry) {
    registry.register(
        "approach",
        |config: Value| -> anyhow::Result<BoxedBehavior> {
            Ok(Box::new(ApproachNode::from_json(config)?))
        },
    );
}

/// The `config` of an `approach` node.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApproachConfig {
    /// Forward speed, m/s.
    pub speed: f64,
    /// Stop once the obstacle is nearer than this, m.
    #[serde(default = "default_stop_distance")]
    pub stop_distance: f64,
    /// Where obstacle distances arrive.
    #[serde(default = "default_sensor")]
    pub sensor_topic: String,
    /// Where velocity commands go.
    #[serde(default = "default_cmd_vel")]
    pub topic: String,
}

fn default_stop_distance() -> f64 {
    0.5
}

fn default_sensor() -> String {
    topics::OBSTACLE.to_owned()
}

fn default_cmd_vel() -> String {
    topics::CMD_VEL.to_owned()
}

/// Drives forward until an obstacle is near, then stops: Running, then Success.
#[derive(Debug)]
pub struct ApproachNode {
    config: ApproachConfig,
    moving: bool,
}

impl ApproachNode {
    /// Builds the node from its `config` object.
    pub fn from_json(config: Value) -> anyhow::Result<Self> {
        let config: ApproachConfig = serde_json::from_value(config)?;
        anyhow::ensure!(config.speed.is_finite(), "speed must be a number of m/s");
        anyhow::ensure!(
            config.stop_distance >= 0.0,
            "stop_distance must not be negative"
        );
        Ok(Self {
            config,
            moving: false,
        })
    }
}

#[async_trait]
impl BehaviorNode for ApproachNode {
    async fn tick(&mut self, ctx: &Context) -> anyhow::Result<NodeStatus> {
        let near = ctx
            .latest::<ObstacleDistance>(&self.config.sensor_topic)
            .await?
            .is_some_and(|o| o.distance < self.config.stop_distance);
        if near {
            ctx.publish_to(&self.config.topic, &Twist::ZERO).await?;
            self.moving = false;
            return Ok(NodeStatus::Success);
        }
        let forward = Twist {
            linear: self.config.speed,
            angular: 0.0,
        };
        ctx.publish_to(&self.config.topic, &forward).await?;
        self.moving = true;
        Ok(NodeStatus::Running)
    }

    async fn halt(&mut self, ctx: &Context) -> anyhow::Result<()> {
        if self.moving {
            ctx.publish_to(&self.config.topic, &Twist::ZERO).await?;
        }
        self.reset();
        Ok(())
    }

    fn reset(&mut self) {
        self.moving = false;
    }

    fn name(&self) -> &str {
        "approach"
    }
}
