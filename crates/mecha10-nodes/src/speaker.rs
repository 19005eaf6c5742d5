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

impl crate::registry::Preflight for Speaker {}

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
    use mecha10_core::messaging::Bus;

    #[tokio::test]
    async fn speaks_at_its_interval_on_the_simulated_clock() {
        let bus = Bus::in_process();
        let clock = Clock::simulated();
        let observer = Context::builder("observer")
            .bus(bus.clone())
            .build()
            .await
            .unwrap();
        let mut heard = observer
            .subscribe::<Chatter>(topics::CHATTER)
            .await
            .unwrap();
        let ctx = Context::builder("speaker")
            .bus(bus)
            .clock(clock.clone())
            .topics(SpeakerConfig::default().topics)
            .build()
            .await
            .unwrap();
        let speaker = Speaker::init(SpeakerConfig {
            interval_secs: Interval::literal(2.0),
            message_prefix: "Hi".into(),
            ..Default::default()
        })
        .await
        .unwrap();
        let task = tokio::spawn(speaker.run(ctx));
        let first = heard.recv().await.unwrap().unwrap();
        assert_eq!(first.message, "Hi #1");
        assert!(
            heard.try_recv().is_none(),
            "no second message before time moves"
        );
        clock.advance(Duration::from_secs(2));
        let second = heard.recv().await.unwrap().unwrap();
        assert_eq!((second.message.as_str(), second.count), ("Hi #2", 2));
        task.abort();
    }

    #[tokio::test]
    async fn config_without_topics_uses_the_documented_default_topic() {
        let bus = Bus::in_process();
        let observer = Context::builder("observer")
            .bus(bus.clone())
            .build()
            .await
            .unwrap();
        let mut heard = observer
            .subscribe::<Chatter>(topics::CHATTER)
            .await
            .unwrap();
        let (_stop, shutdown) = tokio::sync::watch::channel(false);
        let launch = mecha10_core::NodeLaunch {
            config: json!({ "interval_secs": 1, "message_prefix": "Hi" }),
            config_source: None,
            bus,
            clock: Clock::simulated(),
            shutdown,
            traffic: Default::default(),
        };
        let task = tokio::spawn(mecha10_core::run_node::<Speaker>(launch));
        assert_eq!(heard.recv().await.unwrap().unwrap().message, "Hi #1");
        task.abort();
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
