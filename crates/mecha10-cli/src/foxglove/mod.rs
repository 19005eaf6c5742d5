//! `mecha10 dev --foxglove [PORT]`: the session's topics, live, for Foxglove, over its
//! WebSocket protocol, on `127.0.0.1` (docs/VISUALIZE.md, "Foxglove, live").
//!
//! Every topic is a channel in the shape `mecha10 record` writes it (`record::shape`):
//! `/camera/rgb` as `foxglove.RawImage` or `foxglove.CompressedImage`, the lidar as
//! `foxglove.LaserScan`, `/odom` as `foxglove.PoseInFrame` with a `foxglove.FrameTransform` on
//! `/tf`, the rest under our own schemas. Messages that are not JSON and not images have no
//! schema Foxglove could read and are left out.
//!
//! Clients may publish (`clientPublish`): a `geometry_msgs/Twist` in JSON, which is what
//! Foxglove's Teleop panel sends, drives the rover through teleop's `keyboard` source, with its
//! priority and its latching e-stop, as the web view's pad does. Nothing else a client sends
//! reaches the bus.
//!
//! It listens on loopback only, and takes a connection only with a `Host` naming this server
//! (no DNS rebinding) and an `Origin` that is Foxglove's or absent (a tool, not a page), so that
//! a web page the user happens to open cannot watch the camera or drive the robot. The
//! official `foxglove` crate's server has no hook for either check, which is why this module
//! speaks the protocol itself (docs/PERFORMANCE.md, "Foxglove, live").

mod client;
mod protocol;

use std::collections::HashMap;
use std::net::Ipv4Addr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::Context as _;
use mecha10_messaging::{Bus, Envelope, NetworkConfig, QueueOptions, TopicPattern};
use tokio::net::TcpListener;
use tokio::sync::{mpsc, watch, Notify};
use tokio_tungstenite::tungstenite::Message;

use crate::record::format::ChannelKey;
use crate::record::shape::{self, Shape};
use crate::session::ViewerBus;

/// The name this server's subscriptions and teleop publishers have on the bus.
const NAME: &str = "mecha10-foxglove";

/// Frames waiting for one client, and their bytes: past either, a slow client loses the
/// newest messages (counted and reported to it), and nothing else waits for it. A camera
/// frame in JSON is a few hundred kilobytes, so the bytes are the bound that counts.
const CLIENT_QUEUE: usize = 256;
const CLIENT_QUEUE_BYTES: usize = 16 << 20;

/// At most this many clients at once.
const MAX_CLIENTS: usize = 8;

/// How long the bus subscription outlives the last client (a page reloading keeps it).
const GRACE: Duration = Duration::from_secs(5);

/// What `--foxglove` and `--foxglove-origin` ask for.
#[derive(Debug, Clone)]
pub(crate) struct FoxgloveOptions {
    pub(crate) port: u16,
    /// Origins accepted beside Foxglove's own.
    pub(crate) origins: Vec<String>,
}

/// The running server: where to connect.
pub(crate) struct Foxglove {
    pub(crate) url: String,
}

/// Starts the server; `Err` says why it could not be (the session goes on without it).
pub(crate) async fn start(
    options: FoxgloveOptions,
    network: NetworkConfig,
    router: watch::Receiver<Option<String>>,
) -> anyhow::Result<Foxglove> {
    let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, options.port))
        .await
        .with_context(|| {
            format!(
                "cannot listen on 127.0.0.1:{} (in use? --foxglove PORT picks another, 0 any)",
                options.port
            )
        })?;
    let port = listener.local_addr().context("no local address")?.port();
    let server = Arc::new(Server::new(port, options.origins));
    tokio::spawn(client::serve(listener, server.clone()));
    tokio::spawn(feed(server.clone(), network, router));
    Ok(Foxglove {
        url: format!("ws://127.0.0.1:{port}"),
    })
}

/// A client's place on the server.
pub(crate) struct Joined {
    pub(crate) id: u64,
    /// Its frames, in order.
    pub(crate) queue: mpsc::Receiver<Message>,
    /// The bytes in `queue`: the client subtracts each frame's once it is written.
    pub(crate) queued: Arc<AtomicUsize>,
    /// The channels advertised before it came.
    pub(crate) channels: Vec<protocol::Channel>,
}

/// What the clients and the bus side share.
pub(crate) struct Server {
    /// The web view's `Host` check, for this server's port (no token: loopback only).
    pub(crate) guard: crate::web::http::Guard,
    pub(crate) origins: Vec<String>,
    /// Woken when a client comes or goes.
    pub(crate) clients_changed: Notify,
    state: Mutex<State>,
    /// The bus, once joined (the teleop publishers need it).
    bus: Mutex<Option<Bus>>,
    /// Declared on the first drive.
    teleop: tokio::sync::Mutex<Option<crate::session::Teleop>>,
}

#[derive(Default)]
struct State {
    /// Every channel advertised so far, in order.
    channels: Vec<protocol::Channel>,
    /// Each bus topic's channels, by shape (a topic has one or two: `/odom` and its `/tf`).
    by_source: HashMap<String, Vec<(Shape, u32)>>,
    clients: HashMap<u64, ClientSlot>,
    next_client: u64,
}

struct ClientSlot {
    tx: mpsc::Sender<Message>,
    /// Bytes queued and not yet written to the client's socket (the client subtracts).
    queued: Arc<AtomicUsize>,
    /// Channel id → the client's subscription id.
    subscriptions: HashMap<u32, u32>,
    /// Messages the queue had no room for since the client was last told.
    dropped: u64,
    /// Whether an advertisement found the queue full: the client is sent every channel again.
    readvertise: bool,
}

impl Server {
    fn new(port: u16, origins: Vec<String>) -> Self {
        Self {
            guard: crate::web::http::Guard {
                port,
                token: None,
                hostnames: crate::web::http::hostname().into_iter().collect(),
            },
            origins,
            clients_changed: Notify::new(),
            state: Mutex::new(State::default()),
            bus: Mutex::new(None),
            teleop: tokio::sync::Mutex::new(None),
        }
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        // A panic while holding it leaves plain data behind: keep serving.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A new client's id and its queue, with the channels known so far to advertise; `None`
    /// when the server has its fill of clients.
    pub(crate) fn join(&self) -> Option<Joined> {
        let (tx, rx) = mpsc::channel(CLIENT_QUEUE);
        let queued = Arc::new(AtomicUsize::new(0));
        let mut state = self.state();
        if state.clients.len() >= MAX_CLIENTS {
            return None;
        }
        let id = state.next_client;
        state.next_client += 1;
        state.clients.insert(
            id,
            ClientSlot {
                tx,
                queued: queued.clone(),
                subscriptions: HashMap::new(),
                dropped: 0,
                readvertise: false,
            },
        );
        let channels = state.channels.clone();
        drop(state);
        self.clients_changed.notify_waiters();
        Some(Joined {
            id,
            queue: rx,
            queued,
            channels,
        })
    }

    pub(crate) fn leave(&self, client: u64) {
        self.state().clients.remove(&client);
        self.clients_changed.notify_waiters();
    }

    fn client_count(&self) -> usize {
        self.state().clients.len()
    }

    /// Subscribes `client` to `channel` as `subscription`; `false` for a channel not
    /// advertised.
    pub(crate) fn subscribe(&self, client: u64, subscription: u32, channel: u32) -> bool {
        let mut state = self.state();
        if !state.channels.iter().any(|c| c.id == channel) {
            return false;
        }
        if let Some(slot) = state.clients.get_mut(&client) {
            slot.subscriptions.insert(channel, subscription);
        }
        true
    }

    pub(crate) fn unsubscribe(&self, client: u64, subscription: u32) {
        if let Some(slot) = self.state().clients.get_mut(&client) {
            slot.subscriptions.retain(|_, s| *s != subscription);
        }
    }

    /// How many messages `client` lost to a full queue since last asked, and every channel
    /// when an advertisement was among them.
    pub(crate) fn take_losses(&self, client: u64) -> (u64, Option<Vec<protocol::Channel>>) {
        let mut state = self.state();
        let state = &mut *state;
        match state.clients.get_mut(&client) {
            Some(slot) => {
                let channels =
                    std::mem::take(&mut slot.readvertise).then(|| state.channels.clone());
                (std::mem::take(&mut slot.dropped), channels)
            }
            None => (0, None),
        }
    }

    /// One bus message to every client subscribed to its channels, advertising a channel the
    /// first time it is seen.
    fn publish(&self, envelope: &Envelope) {
        let payload = envelope.payload.bytes();
        let topic = envelope.topic.as_str();
        let encoded = shape::encode(topic, envelope.encoding, envelope.timestamp_ns, &payload);
        let mut state = self.state();
        for message in &encoded.messages {
            if message.shape == Shape::Bytes {
                continue;
            }
            // Looked up by the topic as it is: a message of a known channel allocates nothing.
            let known = state
                .by_source
                .get(topic)
                .and_then(|c| c.iter().find(|(shape, _)| *shape == message.shape));
            let id = match known {
                Some((_, id)) => *id,
                None => {
                    let channel = advertised(&state, topic, envelope, message.shape);
                    let id = channel.id;
                    let text = advertise_text(std::slice::from_ref(&channel));
                    state.channels.push(channel);
                    state
                        .by_source
                        .entry(topic.to_owned())
                        .or_default()
                        .push((message.shape, id));
                    for slot in state.clients.values_mut() {
                        if !send(slot, Message::text(text.clone())) {
                            slot.readvertise = true;
                        }
                    }
                    id
                }
            };
            for slot in state.clients.values_mut() {
                if let Some(subscription) = slot.subscriptions.get(&id).copied() {
                    let frame =
                        protocol::message_data(subscription, envelope.timestamp_ns, &message.data);
                    send(slot, Message::binary(frame));
                }
            }
        }
    }

    /// Publishes a client's velocity as a `keyboard` teleop command.
    pub(crate) async fn drive(&self, linear: f64, angular: f64) -> Result<(), String> {
        /// The fastest a client may ask for: well past teleop's own limits, which clamp again.
        const LIMIT: f64 = 10.0;
        let bus = self
            .bus
            .lock()
            .ok()
            .and_then(|b| b.clone())
            .ok_or("the bus is not reachable yet")?;
        let mut teleop = self.teleop.lock().await;
        if teleop.is_none() {
            *teleop = crate::session::join_teleop(&bus, NAME).await;
        }
        let teleop = teleop
            .as_ref()
            .ok_or("the bus refused the teleop publisher")?;
        let command = mecha10_core::messages::TeleopCommand {
            source: "keyboard".into(),
            linear: linear.clamp(-LIMIT, LIMIT),
            angular: angular.clamp(-LIMIT, LIMIT),
        };
        teleop
            .cmd
            .publish_json(&command)
            .await
            .map_err(|e| e.to_string())
    }
}

/// The channel for `topic`'s messages of `shape`, numbered after the last one.
fn advertised(state: &State, topic: &str, envelope: &Envelope, shape: Shape) -> protocol::Channel {
    let key = ChannelKey {
        topic: topic.to_owned(),
        publisher: envelope.publisher.to_string(),
        encoding: envelope.encoding,
    };
    let record = key.encode(shape);
    let (schema_name, schema_encoding, schema) = match record.schema {
        Some(s) => (
            s.name,
            s.encoding,
            String::from_utf8_lossy(&s.data).into_owned(),
        ),
        None => (String::new(), String::new(), String::new()),
    };
    protocol::Channel {
        id: state.channels.last().map_or(1, |c| c.id + 1),
        topic: record.topic,
        encoding: record.message_encoding,
        schema_name,
        schema_encoding,
        schema,
    }
}

pub(crate) fn advertise_text(channels: &[protocol::Channel]) -> String {
    serde_json::to_string(&protocol::Advertise { channels }).unwrap_or_default()
}

/// Queues a frame for a client; `false`, counted, when the client is behind.
fn send(slot: &mut ClientSlot, message: Message) -> bool {
    let len = message.len();
    if slot.queued.load(Ordering::Acquire) + len > CLIENT_QUEUE_BYTES
        || slot.tx.try_send(message).is_err()
    {
        slot.dropped += 1;
        return false;
    }
    slot.queued.fetch_add(len, Ordering::AcqRel);
    true
}

/// Runs for the session: joins the bus once the router is up, and subscribes to every topic
/// while a client is connected (and `GRACE` after the last leaves).
async fn feed(
    server: Arc<Server>,
    network: NetworkConfig,
    mut router: watch::Receiver<Option<String>>,
) {
    let Ok(all) = TopicPattern::new("/**") else {
        return;
    };
    loop {
        crate::session::until_notified(&server.clients_changed, || server.client_count() > 0).await;
        let bus = match crate::session::viewer_bus(&server.bus, &network, &mut router, "foxglove")
            .await
        {
            ViewerBus::Joined(bus) => bus,
            ViewerBus::NotYet => continue,
            ViewerBus::SessionOver => return,
        };
        let sub = match bus
            .subscribe_as(all.clone(), QueueOptions { capacity: 4096 }, NAME)
            .await
        {
            Ok(sub) => sub,
            Err(e) => {
                tracing::warn!("foxglove: cannot subscribe: {e}");
                tokio::time::sleep(Duration::from_secs(1)).await;
                continue;
            }
        };
        let mut idle_since = None;
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        loop {
            tokio::select! {
                envelope = sub.recv() => match envelope {
                    Some(envelope) => server.publish(&envelope),
                    None => break,
                },
                _ = tick.tick() => {
                    if server.client_count() > 0 {
                        idle_since = None;
                    } else if idle_since.get_or_insert_with(tokio::time::Instant::now).elapsed() >= GRACE {
                        break;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_messaging::{Encoding, TopicPath};

    fn chatter(seq: u64, topic: &str) -> Envelope {
        Envelope {
            topic: TopicPath::new(topic).expect("a topic"),
            publisher: Arc::from("speaker"),
            timestamp_ns: 1_000 + seq,
            seq,
            encoding: Encoding::Json,
            payload: br#"{"data": "hello"}"#.to_vec().into(),
        }
    }

    #[test]
    fn a_client_behind_loses_frames_counted_and_gets_lost_advertisements_again() {
        let server = Server::new(0, Vec::new());
        let mut joined = server.join().expect("room for a client");
        assert!(joined.channels.is_empty());
        server.publish(&chatter(0, "/chatter"));
        assert!(server.subscribe(joined.id, 5, 1), "/chatter is channel 1");
        assert!(!server.subscribe(joined.id, 6, 99), "no channel 99");
        // Nobody reads the client's queue: it fills, then frames are dropped and counted.
        for seq in 1..=CLIENT_QUEUE as u64 + 10 {
            server.publish(&chatter(seq, "/chatter"));
        }
        // A new topic's advertisement finds the queue full too.
        server.publish(&chatter(0, "/other"));
        let (dropped, channels) = server.take_losses(joined.id);
        assert!(dropped >= 11, "{dropped}");
        let channels = channels.expect("the lost advertisement is owed");
        let topics: Vec<&str> = channels.iter().map(|c| c.topic.as_str()).collect();
        assert_eq!(topics, ["/chatter", "/other"]);
        assert_eq!(server.take_losses(joined.id), (0, None), "told once");
        // What did fit is in order: the advertisement first, then message data on the
        // subscription, sequence after sequence.
        let first = joined.queue.try_recv().expect("the first advertisement");
        assert!(first.to_text().expect("text").contains("\"/chatter\""));
        let frame = joined.queue.try_recv().expect("a frame").into_data();
        assert_eq!(&frame[..5], &[1, 5, 0, 0, 0]);
        assert_eq!(u64::from_le_bytes(frame[5..13].try_into().unwrap()), 1_001);
        server.leave(joined.id);
        assert_eq!(server.client_count(), 0);
    }
}
