//! `@mecha10/listener`: logs every message it hears.
//!
//! It reads its `input` topic, and every other topic its config `subscribes` to: messages on
//! `input` are logged as `heard: ...`, the others as `heard on <topic>: ...`. A message with a
//! `message` field is logged as that text, any other as its JSON.

use mecha10_core::messages::topics;
use mecha10_core::prelude::*;
use tracing::Instrument as _;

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

impl crate::framework::FrameworkNodeImpl for Listener {
    const DESCRIPTION: &'static str = "logs every message on its input topic (default /chatter)";

    fn config_file() -> serde_json::Value {
        crate::framework::both_environments(ListenerConfig::default())
    }
}

#[async_trait]
impl NodeImpl for Listener {
    type Config = ListenerConfig;

    async fn init(_config: Self::Config) -> Result<Self> {
        Ok(Listener)
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let mut readers = Vec::new();
        let mut names: Vec<String> = Vec::new();
        // Each name is read from the context's own input: a second subscription would leave
        // that input unread, and a reliable topic's publisher would wait on it.
        for (name, path) in ctx.topics().subscribes.clone() {
            if names.contains(&name) {
                continue;
            }
            names.push(name.clone());
            tracing::info!("listening on {path}");
            let prefix = match name.as_str() {
                "input" => "heard".to_string(),
                _ => format!("heard on {path}"),
            };
            let ctx = ctx.clone();
            // In the node's span, so the robot binary's log names the node on these lines.
            readers.push(tokio::spawn(
                async move {
                    loop {
                        match ctx.recv::<serde_json::Value>(&name).await {
                            Ok(Some(message)) => {
                                match message.get("message").and_then(|m| m.as_str()) {
                                    Some(text) => tracing::info!("{prefix}: {text}"),
                                    None => tracing::info!("{prefix}: {message}"),
                                }
                            }
                            Ok(None) => return,
                            Err(e) => tracing::warn!("{prefix} something that is not JSON: {e}"),
                        }
                    }
                }
                .in_current_span(),
            ));
        }
        for reader in readers {
            reader.await?;
        }
        Ok(())
    }

    fn default_topics() -> TopicsConfig {
        ListenerConfig::default().topics
    }
}
