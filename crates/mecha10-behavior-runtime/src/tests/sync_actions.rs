//! Sync actions (`register_sync`): ticked in place like built-ins, beside async ones, with
//! what they publish sent when the tick ends, halted and reset by the same rules.

use super::*;
use crate::{SyncAction, Tick};

/// A sync action that returns the statuses it is told to, one per tick, logs its ticks,
/// halts and resets, and publishes the tick's time (ms) on `/sync/<id>` each tick and
/// `"halted"` when halted.
struct SyncScript {
    id: String,
    statuses: Vec<NodeStatus>,
    next: usize,
    log: Log,
}

impl SyncAction for SyncScript {
    fn tick(&mut self, tick: &mut Tick<'_>) -> anyhow::Result<NodeStatus> {
        let status = self.statuses[self.next.min(self.statuses.len() - 1)];
        self.next += 1;
        self.log.lock().unwrap().push(format!("tick {}", self.id));
        let ms = tick.now().as_millis() as u64;
        tick.publish(&format!("/sync/{}", self.id), &ms)?;
        Ok(status)
    }

    fn halt(&mut self, tick: &mut Tick<'_>) -> anyhow::Result<()> {
        self.log.lock().unwrap().push(format!("halt {}", self.id));
        self.next = 0;
        tick.publish(&format!("/sync/{}", self.id), "halted")
    }

    fn reset(&mut self) {
        self.log.lock().unwrap().push(format!("reset {}", self.id));
        self.next = 0;
    }
}

/// A sync action whose tick fails.
struct SyncBoom;

impl SyncAction for SyncBoom {
    fn tick(&mut self, _tick: &mut Tick<'_>) -> anyhow::Result<NodeStatus> {
        anyhow::bail!("the sensor is unplugged")
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct WaitConfig {
    ticks: u32,
}

pub(super) fn register(registry: &mut NodeRegistry, log: &Log) {
    let shared = log.clone();
    registry.register_sync("sync_script", move |config: Value| {
        let id = config["id"].as_str().unwrap_or("?").to_owned();
        let statuses: Vec<NodeStatus> = serde_json::from_value(config["statuses"].clone())?;
        anyhow::ensure!(!statuses.is_empty(), "statuses must not be empty");
        Ok(Box::new(SyncScript {
            id,
            statuses,
            next: 0,
            log: shared.clone(),
        }))
    });
    registry.register_sync("sync_boom", |_config: Value| Ok(Box::new(SyncBoom)));
    registry.register_sync_with_config("sync_wait", |config: WaitConfig| {
        anyhow::ensure!(config.ticks > 0, "ticks must be at least 1");
        Ok(Box::new(SyncBoom))
    });
}

fn sync_script(id: &str, statuses: &[&str]) -> Value {
    json!({"type": "node", "node": "sync_script", "config": {"id": id, "statuses": statuses}})
}

/// Everything on `/sync/<id>` so far, as JSON values.
fn received(rx: &mut Receiver<Value>) -> Vec<Value> {
    let mut out = Vec::new();
    while let Some(v) = rx.try_recv() {
        out.push(v.unwrap());
    }
    out
}

#[tokio::test]
async fn sync_and_async_actions_tick_in_order_and_what_a_sync_action_publishes_leaves_with_the_tick(
) {
    let h = Harness::new().await;
    let mut a = h.ctx.subscribe::<Value>("/sync/a").await.unwrap();
    let mut tree = h.load(composite(
        "sequence",
        vec![
            sync_script("a", &["running", "success"]),
            script("b", &["success"]),
            sync_script("c", &["success"]),
        ],
    ));
    h.advance_ms(250);
    assert_eq!(h.tick(&mut tree).await, Running);
    assert_eq!(h.take_log(), log(&["tick a"]));
    assert_eq!(received(&mut a), [json!(250)]);
    h.advance_ms(100);
    assert_eq!(h.tick(&mut tree).await, Success);
    assert_eq!(h.take_log(), log(&["tick a", "tick b", "tick c"]));
    assert_eq!(received(&mut a), [json!(350)]);
    let snapshot = tree.snapshot();
    assert_eq!(snapshot.nodes[1].kind, "node");
    assert_eq!(snapshot.nodes[1].status, Some(Success));
}

#[tokio::test]
async fn a_sync_root_ticks_and_a_running_sync_action_is_halted_with_its_last_word() {
    let h = Harness::new().await;
    let mut root = h.load(sync_script("r", &["success"]));
    assert_eq!(h.tick(&mut root).await, Success);
    assert_eq!(h.take_log(), log(&["tick r"]));

    let mut w = h.ctx.subscribe::<Value>("/sync/w").await.unwrap();
    // A timeout halts its running child once its limit passes.
    let mut tree = h.load(json!({
        "type": "timeout", "timeout_secs": 1.0,
        "child": sync_script("w", &["running"])
    }));
    assert_eq!(h.tick(&mut tree).await, Running);
    h.advance_ms(1000);
    assert_eq!(h.tick(&mut tree).await, Failure);
    assert_eq!(h.take_log(), log(&["tick w", "halt w"]));
    assert_eq!(received(&mut w), [json!(0), json!("halted")]);
    tree.reset();
    assert_eq!(h.take_log(), log(&["reset w"]));
}

#[tokio::test]
async fn a_sync_action_error_names_the_action_and_its_place() {
    let h = Harness::new().await;
    let mut tree = h.load(composite(
        "sequence",
        vec![sync_script("a", &["success"]), node("sync_boom", json!({}))],
    ));
    let error = format!("{:#}", tree.tick(&h.ctx).await.unwrap_err());
    assert_eq!(
        error,
        "action `sync_boom` at root.children[1]: the sensor is unplugged"
    );
}

#[test]
fn a_typed_sync_action_config_is_checked_where_it_is() {
    let log = Log::default();
    let mut registry = NodeRegistry::new();
    register(&mut registry, &log);
    let loader = BehaviorLoader::new(registry);
    let text = r#"{"root": {"type": "node", "node": "sync_wait", "config": {"tick": 2}}}"#;
    let error = loader.load_from_str("w.json", text).unwrap_err();
    assert_eq!(
        error.errors()[0].to_string(),
        "w.json:1:59: root.config.tick: unknown field `tick`; did you mean `ticks`?"
    );
    let text = r#"{"root": {"type": "node", "node": "sync_wait", "config": {"ticks": 0}}}"#;
    let error = loader.load_from_str("w.json", text).unwrap_err();
    assert_eq!(
        error.errors()[0].to_string(),
        "w.json:1:58: root.config: action `sync_wait` rejected its config: ticks must be at least 1"
    );
}
