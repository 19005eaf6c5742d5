//! The gateway between Mecha10's bus keys and the public ones, in a router's bus (the router
//! `mecha10 dev` and the supervisor start).
//!
//! Mecha10 processes exchange messages on `m10/@data/<topic>`; programs that are not Mecha10
//! use `mecha10/<topic>`. So a zenoh subscriber on a public key is never a Mecha10 one, and
//! the gateway can tell when one exists: for every topic a Mecha10 publisher announces, it
//! declares a publisher on the public key that never sends, and zenoh's matching status of
//! that publisher (towards other sessions, so not the gateway's own subscriber below) says
//! whether a foreign subscriber listens. While one does, the gateway announces it
//! ([`ForeignListenerKey`]), and the topic's publishers put each message on the public key
//! as well.
//!
//! The other way, the gateway subscribes to `mecha10/**` and forwards each sample that lacks
//! a Mecha10 header to the bus key, as an envelope made by [`ForeignDecoder`]. Samples with
//! the header are Mecha10 publishers' public copies, which Mecha10 subscribers already have.

use std::collections::HashMap;

use tokio::sync::mpsc;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Locality, Sample, SampleKind};

use crate::announce::{hex, unhex};
use crate::envelope::{wall_clock_ns, Envelope, Payload, Wire};
use crate::error::{Error, Result};
use crate::foreign::{ForeignDecoder, ForeignMeta};
use crate::topic::{TopicPath, TopicPattern};

/// The key a gateway announces itself with: `m10/@gateway/<bus hex>`. While one is known,
/// publishers leave the question "does a foreign subscriber listen" to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct GatewayKey {
    pub(crate) bus: u64,
}

impl GatewayKey {
    pub(crate) const SPACE: &'static str = "m10/@gateway/**";

    pub(crate) fn encode(&self) -> String {
        format!("m10/@gateway/{:x}", self.bus)
    }

    pub(crate) fn decode(key: &str) -> Option<Self> {
        let bus = key.strip_prefix("m10/@gateway/")?;
        Some(Self {
            bus: u64::from_str_radix(bus, 16).ok()?,
        })
    }
}

/// The key a gateway announces a foreign subscriber of a topic with:
/// `m10/@foreign/<topic hex>/<gateway bus hex>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ForeignListenerKey {
    pub(crate) topic: TopicPath,
    pub(crate) gateway: u64,
}

impl ForeignListenerKey {
    pub(crate) const SPACE: &'static str = "m10/@foreign/**";

    pub(crate) fn encode(&self) -> String {
        format!(
            "m10/@foreign/{}/{:x}",
            hex(self.topic.as_str()),
            self.gateway
        )
    }

    pub(crate) fn decode(key: &str) -> Option<Self> {
        let (topic, gateway) = key.strip_prefix("m10/@foreign/")?.split_once('/')?;
        Some(Self {
            topic: TopicPath::new(&unhex(topic)?).ok()?,
            gateway: u64::from_str_radix(gateway, 16).ok()?,
        })
    }
}

/// The topic of a publisher's announcement ([`PublicationKey`](crate::announce::PublicationKey)).
fn announced_topic(key: &str) -> Option<TopicPath> {
    crate::announce::PublicationKey::decode(key).map(|k| k.topic)
}

fn transport(e: impl std::fmt::Display) -> Error {
    Error::Transport(e.to_string())
}

enum Event {
    /// A publisher's announcement came (`true`) or went.
    Publisher(String, bool),
    /// Whether a foreign subscriber listens to this topic.
    Foreign(TopicPath, bool),
    /// A sample on a public key from another session.
    Inbound(Box<Sample>),
}

/// A running gateway; it stops when dropped.
pub(crate) struct Gateway {
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Gateway {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl Gateway {
    /// Starts the gateway of `session`, whose bus is `bus`.
    pub(crate) async fn start(session: &zenoh::Session, bus: u64) -> Result<Gateway> {
        // Announced first, so publishers mostly hear of the gateway before its subscriber to
        // every public key below; until they do, they take that subscriber for a foreign one
        // and send public copies, which the gateway drops.
        let token = session
            .liveliness()
            .declare_token(GatewayKey { bus }.encode())
            .await
            .map_err(transport)?;
        let (events, mut incoming) = mpsc::unbounded_channel();
        let on_publisher = events.clone();
        let publishers = session
            .liveliness()
            .declare_subscriber(crate::announce::PublicationKey::SPACE)
            .history(true)
            .callback(move |sample| {
                let put = sample.kind() == SampleKind::Put;
                let _ = on_publisher.send(Event::Publisher(sample.key_expr().to_string(), put));
            })
            .await
            .map_err(transport)?;
        let on_sample = events.clone();
        let inbound = session
            .declare_subscriber(TopicPattern::new("/**")?.key_expr())
            .allowed_origin(Locality::Remote)
            .callback(move |sample| {
                let _ = on_sample.send(Event::Inbound(Box::new(sample)));
            })
            .await
            .map_err(transport)?;
        let mut state = State {
            session: session.clone(),
            bus,
            events,
            announcements: HashMap::new(),
            topics: HashMap::new(),
            decoder: ForeignDecoder::default(),
        };
        let task = tokio::spawn(async move {
            // Held for as long as the task runs.
            let _held = (publishers, inbound, token);
            while let Some(event) = incoming.recv().await {
                state.on(event).await;
            }
        });
        Ok(Gateway { task })
    }
}

struct State {
    session: zenoh::Session,
    bus: u64,
    events: mpsc::UnboundedSender<Event>,
    /// Publisher announcement key → its topic.
    announcements: HashMap<String, TopicPath>,
    topics: HashMap<TopicPath, Watch>,
    decoder: ForeignDecoder,
}

/// A published topic the gateway watches for foreign subscribers.
struct Watch {
    /// How many Mecha10 publishers announce the topic.
    publishers: usize,
    _detector: zenoh::pubsub::Publisher<'static>,
    announced: Option<zenoh::liveliness::LivelinessToken>,
}

impl State {
    async fn on(&mut self, event: Event) {
        let outcome = match event {
            Event::Publisher(key, true) => self.publisher_came(key).await,
            Event::Publisher(key, false) => {
                self.publisher_went(&key);
                Ok(())
            }
            Event::Foreign(topic, listens) => self.foreign(topic, listens).await,
            Event::Inbound(sample) => self.forward(*sample).await,
        };
        if let Err(e) = outcome {
            tracing::warn!("zenoh gateway: {e}");
        }
    }

    async fn publisher_came(&mut self, key: String) -> Result<()> {
        let Some(topic) = announced_topic(&key) else {
            return Ok(());
        };
        if self.announcements.insert(key, topic.clone()).is_some() {
            return Ok(());
        }
        if let Some(watch) = self.topics.get_mut(&topic) {
            watch.publishers += 1;
            return Ok(());
        }
        let detector = self
            .session
            .declare_publisher(topic.key_expr())
            .allowed_destination(Locality::Remote)
            .await
            .map_err(transport)?;
        let events = self.events.clone();
        let watched = topic.clone();
        detector
            .matching_listener()
            .callback(move |status| {
                let _ = events.send(Event::Foreign(watched.clone(), status.matching()));
            })
            .background()
            .await
            .map_err(transport)?;
        self.topics.insert(
            topic,
            Watch {
                publishers: 1,
                _detector: detector,
                announced: None,
            },
        );
        Ok(())
    }

    fn publisher_went(&mut self, key: &str) {
        let Some(topic) = self.announcements.remove(key) else {
            return;
        };
        if let Some(watch) = self.topics.get_mut(&topic) {
            watch.publishers -= 1;
            if watch.publishers == 0 {
                self.topics.remove(&topic);
            }
        }
    }

    async fn foreign(&mut self, topic: TopicPath, listens: bool) -> Result<()> {
        let Some(watch) = self.topics.get_mut(&topic) else {
            return Ok(());
        };
        if !listens {
            watch.announced = None;
        } else if watch.announced.is_none() {
            let key = ForeignListenerKey {
                topic,
                gateway: self.bus,
            };
            let token = self
                .session
                .liveliness()
                .declare_token(key.encode())
                .await
                .map_err(transport)?;
            watch.announced = Some(token);
        }
        Ok(())
    }

    async fn forward(&mut self, sample: Sample) -> Result<()> {
        let Some(topic) = TopicPath::from_key_expr(sample.key_expr().as_str()) else {
            return Ok(());
        };
        if let Some(header) = sample.attachment() {
            let payload = Payload::from(Vec::new());
            if Envelope::decode_header(topic.clone(), &header.to_bytes(), payload).is_ok() {
                return Ok(());
            }
        }
        let meta = ForeignMeta {
            encoding: sample.encoding().to_string(),
            timestamp_ns: sample.timestamp().and_then(|t| {
                let since = t
                    .get_time()
                    .to_system_time()
                    .duration_since(std::time::UNIX_EPOCH);
                since.ok().map(|d| d.as_nanos() as u64)
            }),
            source: sample.source_info().map(|s| {
                let id = s.source_id();
                (
                    format!("{}/{}", id.zid(), id.eid()),
                    u64::from(s.source_sn()),
                )
            }),
        };
        let payload = Payload::from_zbytes(sample.payload().clone());
        let envelope = self
            .decoder
            .envelope(topic, payload, &meta, wall_clock_ns());
        let wire = Wire {
            origin: 0,
            flags: Wire::NOT_IN_RING,
        };
        self.session
            .put(envelope.topic.bus_key_expr(), envelope.payload.to_zbytes())
            .attachment(envelope.encode_header(wire))
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(transport)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn announcement_keys_are_pinned() {
        let key = ForeignListenerKey {
            topic: TopicPath::new("/chatter").unwrap(),
            gateway: 0xab12,
        };
        assert_eq!(key.encode(), "m10/@foreign/2f63686174746572/ab12");
        assert_eq!(ForeignListenerKey::decode(&key.encode()), Some(key));
        assert_eq!(ForeignListenerKey::decode("m10/@foreign/zz/1"), None);
        assert_eq!(ForeignListenerKey::decode("m10/@sub/2f61/1"), None);
        let gateway = GatewayKey { bus: 0xfeed };
        assert_eq!(gateway.encode(), "m10/@gateway/feed");
        assert_eq!(GatewayKey::decode("m10/@gateway/feed"), Some(gateway));
        assert_eq!(GatewayKey::decode("m10/@gateway/x"), None);
    }

    #[test]
    fn a_publishers_announcement_names_its_topic() {
        assert_eq!(
            announced_topic("m10/@pub/-/1f/2f63686174746572/-/9"),
            Some(TopicPath::new("/chatter").unwrap())
        );
        assert_eq!(announced_topic("m10/@pub/-/1f/2f63"), None);
    }
}
