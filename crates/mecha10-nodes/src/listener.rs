//! `@mecha10/listener`: logs every message it hears.

use mecha10_core::messages::topics;
use mecha10_core::prelude::*;

/// Config of the listener.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ListenerConfig {
    /// `subscribes: [{ "input": ... }]`; default `/chatter`.
    pub topics: TopicsConfig,
}

impl Default for ListenerConfig {
    fn default() -> Self {
        Self {
            topics: TopicsConfig::new(&[], &[("input", topics::CHATTER)]),
        }
    }
}

/// Logs each message on `input`, whatever its shape.
#[derive(Debug, Node)]
#[node(name = "listener")]
pub struct Listener;

impl crate::registry::Preflight for Listener {}

#[async_trait]
impl NodeImpl for Listener {
    type Config = ListenerConfig;

    async fn init(_config: Self::Config) -> Result<Self> {
        Ok(Listener)
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let topic = ctx
            .topics()
            .subscribe_path("input")
            .map(|t| t.to_string())
            .unwrap_or_default();
        tracing::info!("listening on {topic}");
        while let Some(message) = ctx.recv::<serde_json::Value>("input").await? {
            match message.get("message").and_then(|m| m.as_str()) {
                Some(text) => tracing::info!("heard: {text}"),
                None => tracing::info!("heard: {message}"),
            }
        }
        Ok(())
    }

    fn default_topics() -> TopicsConfig {
        ListenerConfig::default().topics
    }
}
