//! The bus side of the view. With no page open it holds nothing: no subscription, no query.
//! While a page is open it has one subscription to every topic (`/**`, best effort, as
//! `mecha10 topics list` does), which feeds the view's own topics, the topic table's rates,
//! the camera and the echoes, plus the nodes' message counts once a second and the topics'
//! endpoints every two seconds. The last page closing ends them, after a grace period that
//! a page reload does not outlast.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mecha10_core::messages::topics;
use mecha10_core::messages::{Image, ImageDecodeError, ImageEncoding};
use mecha10_messaging::{
    Bus, Direction, Encoding, Envelope, NetworkConfig, QueueOptions, TopicPath, TopicPattern,
};
use serde_json::{json, Value};
use tokio::sync::watch;

use super::Hub;
use crate::session::{Teleop, ViewerBus};

/// The name the view's subscription and publishers go by.
pub(crate) const NAME: &str = "web";

/// Topics whose newest message every page gets as `topic`.
const VIEW_TOPICS: &[&str] = &[
    topics::BEHAVIOR_STATUS,
    topics::SIM_STATE,
    topics::SCAN,
    topics::ODOM,
    topics::TELEOP_STATUS,
    topics::VISION_CLASSIFICATION,
    topics::VISION_DETECTIONS,
];

/// The fewest milliseconds between two camera frames (10 a second).
const CAMERA_EVERY: Duration = Duration::from_millis(100);

/// The fewest milliseconds between two echoes to one page.
const ECHO_EVERY: Duration = Duration::from_millis(100);

/// The JPEG quality of raw frames sent to pages.
const JPEG_QUALITY: u8 = 75;

/// How long the subscription outlives the last page (a reload reopens within it).
const GRACE: Duration = Duration::from_secs(5);

/// Echoes larger than this are cut, with a note of the size.
const ECHO_MAX_BYTES: usize = 16 * 1024;

/// The publishers for a page's teleop, declared on its first drive or e-stop (once per page);
/// `None` while the bus is not joined.
pub(crate) async fn teleop<'a>(hub: &Hub, teleop: &'a mut Option<Teleop>) -> Option<&'a Teleop> {
    if teleop.is_none() {
        let bus = hub.bus.lock().ok()?.clone()?;
        *teleop = Some(crate::session::join_teleop(&bus, NAME).await?);
    }
    teleop.as_ref()
}

/// Runs for the session: joins the bus once the router is up and a page is open, and
/// follows the pages coming and going.
pub(super) async fn run(
    hub: Arc<Hub>,
    network: NetworkConfig,
    mut router: watch::Receiver<Option<String>>,
) {
    loop {
        crate::session::until_notified(&hub.pages_changed, || hub.page_count() > 0).await;
        let bus =
            match crate::session::viewer_bus(&hub.bus, &network, &mut router, "web view").await {
                ViewerBus::Joined(bus) => bus,
                ViewerBus::NotYet => continue,
                ViewerBus::SessionOver => return,
            };
        follow(&hub, &bus).await;
    }
}

/// The topic table's counts since the last report.
#[derive(Default)]
struct TopicCounts {
    since: Option<Instant>,
    counts: HashMap<String, u64>,
}

/// Feeds the pages until none has been open for [`GRACE`].
async fn follow(hub: &Arc<Hub>, bus: &Bus) {
    let Ok(all) = TopicPattern::new("/**") else {
        return;
    };
    let sub = match bus
        .subscribe_as(all, QueueOptions { capacity: 1024 }, NAME)
        .await
    {
        Ok(sub) => sub,
        Err(e) => {
            tracing::warn!("web view: cannot subscribe: {e}");
            tokio::time::sleep(Duration::from_secs(1)).await;
            return;
        }
    };
    let mut rates_tick = tokio::time::interval(Duration::from_secs(1));
    rates_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut topics_tick = tokio::time::interval(Duration::from_secs(2));
    topics_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let (answers_tx, mut answers) = tokio::sync::mpsc::channel::<Answer>(2);
    let mut meter = crate::traffic::RateMeter::default();
    let mut counts = TopicCounts::default();
    let mut camera = Camera::default();
    let mut alone_since: Option<tokio::time::Instant> = None;
    loop {
        if hub.page_count() == 0 {
            let since = *alone_since.get_or_insert_with(tokio::time::Instant::now);
            if since.elapsed() >= GRACE {
                return;
            }
        } else {
            alone_since = None;
        }
        let alone_end = alone_since.map(|s| s + GRACE);
        tokio::select! {
            envelope = sub.recv() => match envelope {
                Some(envelope) => dispatch(hub, &envelope, &mut counts, &mut camera),
                None => return,
            },
            _ = rates_tick.tick() => {
                if let Ok(permit) = answers_tx.clone().try_reserve_owned() {
                    let bus = bus.clone();
                    tokio::spawn(async move {
                        let answer = crate::traffic::query(&bus, crate::traffic::QUERY_TIMEOUT).await;
                        permit.send(Answer::Traffic(answer));
                    });
                }
            }
            _ = topics_tick.tick() => {
                if let Ok(permit) = answers_tx.clone().try_reserve_owned() {
                    let bus = bus.clone();
                    tokio::spawn(async move {
                        let presence = bus.presence(Duration::from_secs(1)).await.unwrap_or_default();
                        permit.send(Answer::Presence(presence));
                    });
                }
            }
            Some(answer) = answers.recv() => match answer {
                Answer::Traffic(snapshots) => {
                    hub.on_rates(meter.update(Instant::now(), snapshots));
                }
                Answer::Presence(presence) => {
                    hub.broadcast("topics", &topics_message(&presence, &mut counts));
                }
            },
            Some(frame) = camera.done.recv() => {
                camera.encoding = false;
                hub.broadcast("camera", &frame);
            }
            _ = hub.pages_changed.notified() => {}
            _ = tokio::time::sleep_until(alone_end.unwrap_or_else(tokio::time::Instant::now)), if alone_end.is_some() => {}
        }
    }
}

enum Answer {
    Traffic(Vec<mecha10_core::TrafficSnapshot>),
    Presence(Vec<mecha10_messaging::Presence>),
}

/// The camera's JPEGs: one encoding at a time, at most every [`CAMERA_EVERY`].
struct Camera {
    last: Option<Instant>,
    encoding: bool,
    done_tx: tokio::sync::mpsc::Sender<String>,
    done: tokio::sync::mpsc::Receiver<String>,
}

impl Default for Camera {
    fn default() -> Self {
        let (done_tx, done) = tokio::sync::mpsc::channel(1);
        Camera {
            last: None,
            encoding: false,
            done_tx,
            done,
        }
    }
}

impl Camera {
    fn offer(&mut self, topic: &str, payload: Vec<u8>) {
        if self.encoding || self.last.is_some_and(|t| t.elapsed() < CAMERA_EVERY) {
            return;
        }
        self.last = Some(Instant::now());
        self.encoding = true;
        let done = self.done_tx.clone();
        let topic = topic.to_owned();
        tokio::task::spawn_blocking(move || {
            let message = camera_message(&topic, &payload).unwrap_or_else(|e| {
                json!({"type": "note", "text": format!("camera: {e}")}).to_string()
            });
            let _ = done.try_send(message);
        });
    }
}

/// A camera frame (our `M10I` layout) as the page's `camera` message, JPEG in base64.
fn camera_message(topic: &str, frame: &[u8]) -> Result<String, ImageDecodeError> {
    use base64::Engine as _;
    let image = Image::from_bytes(frame)?;
    let jpeg = match image.encoding {
        ImageEncoding::Jpeg => image,
        _ => image.encode(ImageEncoding::Jpeg, JPEG_QUALITY)?,
    };
    Ok(json!({
        "type": "camera",
        "topic": topic,
        "width": jpeg.width,
        "height": jpeg.height,
        "jpeg": base64::engine::general_purpose::STANDARD.encode(&jpeg.data),
    })
    .to_string())
}

fn dispatch(hub: &Hub, envelope: &Envelope, counts: &mut TopicCounts, camera: &mut Camera) {
    let topic = envelope.topic.as_str();
    *counts.counts.entry(topic.to_owned()).or_default() += 1;
    let is_camera = topic == topics::CAMERA_RGB;
    if is_camera && envelope.encoding == Encoding::Raw {
        camera.offer(topic, envelope.payload.bytes().to_vec());
    }
    let pages = hub.pages();
    let echoing: Vec<_> = pages
        .iter()
        .filter(|p| p.echo.lock().is_ok_and(|e| e.as_deref() == Some(topic)))
        .collect();
    let viewed = VIEW_TOPICS.contains(&topic);
    if !viewed && echoing.is_empty() {
        return;
    }
    let data: Value = match envelope.encoding {
        Encoding::Json => match serde_json::from_slice(&envelope.payload.bytes()) {
            Ok(v) => v,
            Err(_) => json!({"undecodable_bytes": envelope.payload.len()}),
        },
        _ => json!({"raw_bytes": envelope.payload.len()}),
    };
    if viewed && envelope.encoding == Encoding::Json {
        let message = json!({"type": "topic", "topic": topic, "data": data}).to_string();
        hub.on_topic(&format!("topic {topic}"), message);
    }
    for page in echoing {
        let due = page.last_echo.lock().is_ok_and(|mut last| {
            let due = last.is_none_or(|t| t.elapsed() >= ECHO_EVERY);
            if due {
                *last = Some(Instant::now());
            }
            due
        });
        if !due {
            continue;
        }
        let mut message = json!({
            "type": "echo", "topic": topic, "publisher": &*envelope.publisher,
            "seq": envelope.seq, "timestamp_ns": envelope.timestamp_ns, "data": data,
        })
        .to_string();
        if message.len() > ECHO_MAX_BYTES {
            message = json!({
                "type": "echo", "topic": topic, "publisher": &*envelope.publisher,
                "seq": envelope.seq, "timestamp_ns": envelope.timestamp_ns,
                "data": {"too_large_bytes": message.len()},
            })
            .to_string();
        }
        page.put("echo", message);
    }
}

/// The topic table: every topic heard or declared, its rate since the last table, and who
/// publishes and subscribes it (the view's own subscription left out).
fn topics_message(presence: &[mecha10_messaging::Presence], counts: &mut TopicCounts) -> String {
    let now = Instant::now();
    let secs = counts
        .since
        .map(|s| now.duration_since(s).as_secs_f64())
        .filter(|s| *s > 0.0);
    counts.since = Some(now);
    let heard = std::mem::take(&mut counts.counts);
    let mut rows: BTreeMap<String, (Vec<String>, Vec<String>)> = BTreeMap::new();
    for topic in heard.keys() {
        rows.entry(topic.clone()).or_default();
    }
    let others = presence.iter().filter(|p| p.node.as_deref() != Some(NAME));
    for p in others.clone() {
        if p.direction == Direction::Publishes || !p.topic.contains('*') {
            rows.entry(p.topic.clone()).or_default();
        }
    }
    for (topic, (publishers, subscribers)) in rows.iter_mut() {
        let path = TopicPath::new(topic).ok();
        for p in others.clone() {
            let name = p.node.clone().unwrap_or_else(|| "(unnamed)".into());
            match p.direction {
                Direction::Publishes if &p.topic == topic => publishers.push(name),
                Direction::Subscribes => {
                    let matches = match &path {
                        Some(path) => {
                            TopicPattern::new(&p.topic).is_ok_and(|pat| pat.matches(path))
                        }
                        None => &p.topic == topic,
                    };
                    if matches {
                        subscribers.push(name);
                    }
                }
                _ => {}
            }
        }
        publishers.sort();
        publishers.dedup();
        subscribers.sort();
        subscribers.dedup();
    }
    let table: Vec<Value> = rows
        .into_iter()
        .map(|(topic, (publishers, subscribers))| {
            let hz = secs.map(|s| heard.get(&topic).copied().unwrap_or(0) as f64 / s);
            json!({"topic": topic, "hz": hz, "publishers": publishers, "subscribers": subscribers})
        })
        .collect();
    json!({"type": "topics", "topics": table}).to_string()
}
