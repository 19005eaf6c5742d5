//! The `{{node_name}}` node: publishes `{"value": 42}` on its `output` topic `rate_hz` times a
//! second, and logs what arrives on `input`. Its config is the `dev` or `production` section
//! of `configs/nodes/@local/{{node_name}}/config.json`, whichever `MECHA10_ENVIRONMENT` picks.

use mecha10_core::prelude::*;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct {{config_type}} {
    pub rate_hz: f32,
    pub topics: TopicsConfig,
}

#[derive(Debug, Node)]
#[node(name = "{{node_name}}")]
pub struct {{node_type}} {
    config: {{config_type}},
}

#[async_trait]
impl NodeImpl for {{node_type}} {
    type Config = {{config_type}};

    async fn init(config: Self::Config) -> Result<Self> {
        // A wrong value stops the node with the file and line of the field, not a panic.
        if !(config.rate_hz > 0.0 && config.rate_hz.is_finite()) {
            return Err(mecha10_core::invalid_field("rate_hz", "must be a number above 0").into());
        }
        Ok(Self { config })
    }

    async fn run(self, ctx: Context) -> Result<()> {
        tracing::info!("publishing on `output` at {} Hz", self.config.rate_hz);
        let mut interval = tokio::time::interval(tokio::time::Duration::from_secs_f32(
            1.0 / self.config.rate_hz,
        ));
        loop {
            interval.tick().await;
            // Publish messages
            ctx.publish("output", json!({"value": 42})).await?;
            // Receive messages
            if let Some(msg) = ctx.try_recv::<serde_json::Value>("input")? {
                tracing::info!("Received: {:?}", msg);
            }
        }
    }
}
