//! `@mecha10/speaker`: says `"<message_prefix> #<n>"` every `interval_secs`.

use mecha10_core::bounded::Interval;
use mecha10_core::messages::{topics, Chatter};
use mecha10_core::prelude::*;

/// Config of the speaker.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpeakerConfig {
    /// Seconds between messages, 0.001 to 604800; default 2.
    pub interval_secs: Interval,
    /// Text before the count; default `Hello from speaker`.
    pub message_prefix: String,
    /// `publishes: [{ "output": ... }]`; default `/chatter`.
    pub topics: TopicsConfig,
}

impl Default for SpeakerConfig {
    fn default() -> Self {
        Self {
            interval_secs: Interval::literal(2.0),
            message_prefix: "Hello from speaker".to_string(),
            topics: TopicsConfig::new(&[("output", topics::CHATTER)], &[]),
        }
    }
}

/// Publishes a numbered greeting on `output` at a fixed interval.
#[derive(Debug, Node)]
#[node(name = "speaker")]
pub struct Speaker {
    config: SpeakerConfig,
}

impl crate::framework::FrameworkNodeImpl for Speaker {
    const DESCRIPTION: &'static str =
        "publishes \"<message_prefix> #<n>\" every interval_secs (default /chatter)";

    fn config_file() -> serde_json::Value {
        let production = SpeakerConfig {
            interval_secs: Interval::literal(5.0),
            ..Default::default()
        };
        serde_json::json!({
            "dev": serde_json::to_value(SpeakerConfig::default()).unwrap_or_default(),
            "production": serde_json::to_value(production).unwrap_or_default(),
        })
    }
}

#[async_trait]
impl NodeImpl for Speaker {
    type Config = SpeakerConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        Ok(Self { config })
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let interval = self.config.interval_secs.duration();
        let mut next = ctx.now();
        for count in 1u64.. {
            let message = format!("{} #{count}", self.config.message_prefix);
            tracing::info!("saying: {message}");
            ctx.publish("output", Chatter { message, count }).await?;
            next += interval;
            ctx.clock().sleep_until(next).await;
        }
        Ok(())
    }

    fn default_topics() -> TopicsConfig {
        SpeakerConfig::default().topics
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_core::testing::NodeHarness;

    #[tokio::test]
    async fn speaks_at_its_interval_on_the_simulated_clock() {
        let speaker = Speaker::init(SpeakerConfig {
            interval_secs: Interval::literal(2.0),
            message_prefix: "Hi".into(),
            ..Default::default()
        })
        .await
        .unwrap();
        let mut h = NodeHarness::builder().node(speaker).start().await.unwrap();
        assert_eq!(h.next::<Chatter>("output").await.unwrap().message, "Hi #1");
        h.settle().await.unwrap();
        assert!(
            h.take::<Chatter>("output").unwrap().is_empty(),
            "no second message before time moves"
        );
        h.advance(Duration::from_secs(2)).await.unwrap();
        let second = h.next::<Chatter>("output").await.unwrap();
        assert_eq!((second.message.as_str(), second.count), ("Hi #2", 2));
        h.stop().await.unwrap();
    }

    #[tokio::test]
    async fn config_without_topics_uses_the_documented_default_topic() {
        let mut h =
            NodeHarness::<Speaker>::start(json!({ "interval_secs": 1, "message_prefix": "Hi" }))
                .await
                .unwrap();
        assert_eq!(
            h.next::<Chatter>(topics::CHATTER).await.unwrap().message,
            "Hi #1"
        );
        h.advance(Duration::from_secs(3)).await.unwrap();
        let counts: Vec<u64> = h
            .outputs::<Chatter>(topics::CHATTER)
            .unwrap()
            .iter()
            .map(|c| c.count)
            .collect();
        assert_eq!(counts, [1, 2, 3, 4], "one a second, on the simulated clock");
    }

    #[test]
    fn out_of_range_intervals_are_located_config_errors() {
        for bad in ["0", "-1", "1e20", "1e-300"] {
            let text = format!(r#"{{"dev": {{"interval_secs": {bad}}}, "production": {{}}}}"#);
            let doc = mecha10_jsonc::Document::parse("speaker.json", text).unwrap();
            let err = doc
                .deserialize_at::<SpeakerConfig>(&mecha10_jsonc::JsonPath::root().key("dev"))
                .unwrap_err()
                .to_string();
            assert!(
                err.starts_with(
                    "speaker.json:1:27: dev.interval_secs: expected a number of seconds"
                ),
                "{err}"
            );
        }
    }
}
