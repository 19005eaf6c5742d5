use std::time::Duration;

use serde_json::json;

use super::NodeHarness;
use crate::prelude::*;

/// Echoes `input` to `output` through a task of its own and a channel, and publishes
/// `{"tick": n}` on `/ticks` (a path outside its table) at 0.3 s and every 0.7 s after.
#[derive(Debug)]
struct Relay {
    fail_at_tick: Option<u64>,
}

impl crate::Node for Relay {
    const NAME: &'static str = "relay";
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RelayConfig {
    #[serde(default)]
    fail_at_tick: Option<u64>,
    #[serde(default)]
    #[allow(dead_code)]
    topics: Option<serde_json::Value>,
}

#[async_trait]
impl NodeImpl for Relay {
    type Config = RelayConfig;

    async fn init(config: RelayConfig) -> Result<Self> {
        Ok(Relay {
            fail_at_tick: config.fail_at_tick,
        })
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let (tx, mut rx) = tokio::sync::mpsc::channel::<serde_json::Value>(8);
        let reader = ctx.clone();
        tokio::spawn(async move {
            while let Ok(Some(message)) = reader.recv::<serde_json::Value>("input").await {
                if tx.send(message).await.is_err() {
                    return;
                }
            }
        });
        let mut next = Duration::from_millis(300);
        let mut tick = 0;
        loop {
            tokio::select! {
                Some(message) = rx.recv() => ctx.publish("output", message).await?,
                _ = ctx.clock().sleep_until(next) => {
                    tick += 1;
                    if self.fail_at_tick == Some(tick) {
                        anyhow::bail!("tick {tick} went wrong");
                    }
                    ctx.publish_to("/ticks", &json!({ "tick": tick })).await?;
                    next += Duration::from_millis(700);
                }
            }
        }
    }

    fn default_topics() -> TopicsConfig {
        TopicsConfig::new(&[("output", "/relay/out")], &[("input", "/relay/in")])
    }
}

#[tokio::test]
async fn an_input_has_gone_through_the_nodes_own_tasks_when_input_returns() {
    let mut h = NodeHarness::<Relay>::start(serde_json::Value::Null)
        .await
        .unwrap();
    h.input("input", &json!({"n": 1})).await.unwrap();
    assert_eq!(
        h.take::<serde_json::Value>("output").unwrap(),
        [json!({"n": 1})]
    );
    assert_eq!(h.now(), Duration::ZERO);
    assert_eq!(h.traffic().unwrap().received, 1);
}

#[tokio::test]
async fn advance_stops_at_every_wake_up_and_at_scripted_inputs_in_time_order() {
    let mut h = NodeHarness::<Relay>::builder()
        .record("/ticks")
        .start()
        .await
        .unwrap();
    h.script(Duration::from_millis(500), "input", json!("a"))
        .unwrap();
    h.script(Duration::from_millis(100), "input", json!("b"))
        .unwrap();
    h.advance(Duration::from_secs(2)).await.unwrap();
    let at = |name: &str| -> Vec<u128> {
        h.recorded(name)
            .unwrap()
            .iter()
            .map(|r| r.at.as_millis())
            .collect()
    };
    assert_eq!(at("/ticks"), [300, 1000, 1700]);
    assert_eq!(at("output"), [100, 500]);
    assert_eq!(
        h.outputs::<String>("/relay/out").unwrap(),
        ["b", "a"],
        "by name or by path"
    );
    assert_eq!(h.now(), Duration::from_secs(2));
}

#[tokio::test]
async fn a_config_the_node_refuses_fails_start_as_the_node_process_reports_it() {
    let error = NodeHarness::<Relay>::start(json!({"fail_at_tik": 2}))
        .await
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("unknown field `fail_at_tik`") && error.contains("fail_at_tick"),
        "{error}"
    );
    let error = NodeHarness::<Relay>::start(json!({"topics": {"publishes": 3}}))
        .await
        .unwrap_err()
        .to_string();
    assert!(error.contains("topics.publishes"), "{error}");
}

#[tokio::test]
async fn a_node_that_fails_fails_the_next_step_and_stop_returns_its_error() {
    let mut h = NodeHarness::<Relay>::start(json!({"fail_at_tick": 2}))
        .await
        .unwrap();
    let error = h
        .advance(Duration::from_secs(2))
        .await
        .unwrap_err()
        .to_string();
    assert_eq!(error, "node `relay` failed: tick 2 went wrong");
    assert!(!h.is_running());
    assert_eq!(h.stop().await.unwrap_err().to_string(), "tick 2 went wrong");
}

#[tokio::test]
async fn names_the_table_has_not_are_errors_that_list_what_it_has() {
    let mut h = NodeHarness::<Relay>::start(serde_json::Value::Null)
        .await
        .unwrap();
    let error = h.outputs::<u32>("outptu").unwrap_err().to_string();
    assert!(
        error.starts_with("node `relay` has no output `outptu`; recorded: `output` (/relay/out)"),
        "{error}"
    );
    let error = h.input("inptu", &1).await.unwrap_err().to_string();
    assert!(
        error.contains("`inptu`") && error.contains("`input` (/relay/in)"),
        "{error}"
    );
}

#[tokio::test]
async fn waiting_for_a_message_that_needs_time_to_pass_says_so() {
    let mut h = NodeHarness::<Relay>::builder()
        .record("/ticks")
        .wall_limit(Duration::from_millis(50))
        .start()
        .await
        .unwrap();
    let error = h
        .next::<serde_json::Value>("/ticks")
        .await
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("published nothing wanted on /ticks")
            && error.contains("it sleeps until 300ms: `advance` the clock"),
        "{error}"
    );
    h.advance(Duration::from_millis(300)).await.unwrap();
    assert_eq!(
        h.next::<serde_json::Value>("/ticks").await.unwrap(),
        json!({"tick": 1})
    );
}
