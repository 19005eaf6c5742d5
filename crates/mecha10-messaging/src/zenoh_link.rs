//! The zenoh side of the bus.
//!
//! Mecha10 processes exchange messages on the bus keys (`m10/@data/<topic>`); a message also
//! goes out on the topic's public key (`mecha10/<topic>`) while a program that is not Mecha10
//! subscribes to it, as the router's [gateway](crate::gateway) announces.

use std::collections::HashSet;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;

use parking_lot::Mutex;
use zenoh::qos::CongestionControl;
use zenoh::sample::Locality;
use zenoh::Wait;

use crate::announce::{random_u64, PublicationKey, QosFlags, SubscriberFlags, SubscriptionKey};
use crate::directory::SubscriberDirectory;
use crate::envelope::{Envelope, Payload, PayloadBuf, Wire};
use crate::error::{Error, Result};
use crate::gateway::{ForeignListenerKey, Gateway, GatewayKey};
use crate::network::{NetworkConfig, NetworkMode};
use crate::presence::{Direction, Presence};
use crate::queue::BoundedQueue;
use crate::topic::{TopicPath, TopicPattern};
use crate::transport::{Outlet, Plan};

pub(crate) struct ZenohLink {
    session: zenoh::Session,
    /// This bus's identity in announcements (several buses may share a process).
    bus: u64,
    /// This machine's identity, `-` where shared memory is not used.
    host: String,
    directory: Arc<SubscriberDirectory>,
    _directory_watch: [zenoh::pubsub::Subscriber<()>; 3],
    _gateway: Option<Gateway>,
}

fn transport(e: impl std::fmt::Display) -> Error {
    Error::Transport(e.to_string())
}

impl ZenohLink {
    /// Opens the session. `host` is this machine's identity for the same-machine transport
    /// ([`host_id`](crate::ring::host_id)), `-` without one: announcements carry it, and a
    /// publisher leaves the subscribers of its own host to its ring.
    pub(crate) async fn open(network: &NetworkConfig, host: String) -> Result<Self> {
        if network.shared_memory {
            // A node killed by a signal leaves its shared-memory segments behind; a restart
            // would otherwise add a new set each time. zenoh removes segments no live process
            // maps.
            zenoh::shm::cleanup_orphaned_shm_segments();
        }
        let config = network.zenoh_config()?;
        let session = zenoh::open(config).await.map_err(transport)?;
        let bus = random_u64();
        let directory = Arc::new(SubscriberDirectory::default());
        let watcher = directory.clone();
        let directory_watch = session
            .liveliness()
            .declare_subscriber(SubscriptionKey::SPACE)
            .history(true)
            .callback(move |sample| watcher.on_token(&sample))
            .await
            .map_err(transport)?;
        let watcher = directory.clone();
        let foreign_watch = session
            .liveliness()
            .declare_subscriber(ForeignListenerKey::SPACE)
            .history(true)
            .callback(move |sample| watcher.on_foreign_token(&sample))
            .await
            .map_err(transport)?;
        let watcher = directory.clone();
        let gateway_watch = session
            .liveliness()
            .declare_subscriber(GatewayKey::SPACE)
            .history(true)
            .callback(move |sample| watcher.on_gateway_token(&sample))
            .await
            .map_err(transport)?;
        let gateway = match network.mode {
            NetworkMode::Router => Some(Gateway::start(&session, bus).await?),
            _ => None,
        };
        Ok(Self {
            session,
            bus,
            host,
            directory,
            _directory_watch: [directory_watch, foreign_watch, gateway_watch],
            _gateway: gateway,
        })
    }

    /// This bus's identity in announcements.
    #[cfg(m10_shm)]
    pub(crate) fn bus(&self) -> u64 {
        self.bus
    }

    /// A publisher's zenoh outlet. `beside_ring`: the publisher also has a ring, which
    /// Mecha10 subscribers of this machine read instead.
    pub(crate) async fn declare_publisher(
        &self,
        topic: &TopicPath,
        name: &str,
        reliable: bool,
        history: Option<Arc<crate::router::History>>,
        beside_ring: bool,
    ) -> Result<ZenohOutlet> {
        let (zenoh, matching) = self.declare_zenoh_publisher(topic.bus_key_expr()).await?;
        let qos = QosFlags {
            reliable,
            transient_local: history.is_some(),
        };
        let history = match history {
            Some(history) => {
                let key = crate::history::key(self.bus, random_u64(), topic);
                Some(crate::history::serve(&self.session, key, history).await?)
            }
            None => None,
        };
        let (public, public_matching) = self.declare_zenoh_publisher(topic.key_expr()).await?;
        let presence = self
            .session
            .liveliness()
            .declare_token(
                PublicationKey {
                    host: self.host.clone(),
                    bus: self.bus,
                    topic: topic.clone(),
                    owner: Some(name.to_owned()),
                    id: random_u64(),
                    qos,
                }
                .encode(),
            )
            .await
            .map_err(transport)?;
        Ok(ZenohOutlet {
            session: self.session.clone(),
            beside_ring,
            _presence: presence,
            _history: history,
            name: Arc::from(name),
            reliable,
            warned: Mutex::new(HashSet::new()),
            zenoh,
            public,
            topic: topic.clone(),
            bus: self.bus,
            host: self.host.clone(),
            directory: self.directory.clone(),
            matching,
            public_matching,
            cached_generation: AtomicU64::new(u64::MAX),
            cached_need: AtomicU8::new(0),
        })
    }

    /// A zenoh publisher on `key`, and whether zenoh sees a subscriber of it in another session.
    async fn declare_zenoh_publisher(
        &self,
        key: String,
    ) -> Result<(zenoh::pubsub::Publisher<'static>, Arc<AtomicBool>)> {
        let publisher = self
            .session
            .declare_publisher(key)
            .allowed_destination(Locality::Remote)
            // Block, not Drop: with Drop zenoh discards whole multi-fragment messages (camera
            // frames) under ordinary load. A slow *subscriber* still never slows a publisher:
            // the subscriber's callback only pushes into its own drop-oldest queue. What Block
            // propagates is a saturated link, and zenoh closes a link that stays stuck.
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(transport)?;
        let matching = Arc::new(AtomicBool::new(false));
        let flag = matching.clone();
        publisher
            .matching_listener()
            .callback(move |status| flag.store(status.matching(), Ordering::Release))
            .background()
            .await
            .map_err(transport)?;
        Ok((publisher, matching))
    }

    /// A subscription's zenoh side. `ring_reader`: its reading of this machine's rings, if
    /// it reads them; the zenoh copies of what it reads there are then dropped.
    pub(crate) async fn declare_subscriber(
        &self,
        pattern: &TopicPattern,
        queue: Arc<BoundedQueue<Envelope>>,
        owner: &str,
        qos: &crate::Qos,
        #[cfg(m10_shm)] ring_reader: Option<Arc<crate::ring::RingReader>>,
    ) -> Result<RemoteSubscription> {
        #[cfg(m10_shm)]
        let reads_rings = ring_reader.is_some();
        #[cfg(not(m10_shm))]
        let reads_rings = false;
        let exact = pattern.exact();
        let block = qos.is_reliable().then_some(qos.max_block);
        let fence = qos.keeps_history().then(crate::history::Fence::closed);
        let held = fence.clone();
        let live_queue = queue.clone();
        let zenoh = self
            .session
            .declare_subscriber(pattern.bus_key_expr())
            .allowed_origin(Locality::Remote)
            .callback(move |sample| {
                let topic = match &exact {
                    Some(t) => t.clone(),
                    None => match TopicPath::from_bus_key_expr(sample.key_expr().as_str()) {
                        Some(t) => t,
                        None => return,
                    },
                };
                let Some(header) = sample.attachment() else {
                    tracing::debug!(%topic, "sample without a Mecha10 envelope ignored");
                    return;
                };
                let header = header.to_bytes();
                let payload = Payload::from_zbytes(sample.payload().clone());
                match Envelope::decode_header(topic, &header, payload) {
                    Ok((envelope, wire)) => {
                        #[cfg(m10_shm)]
                        if let Some(reader) = &ring_reader {
                            if wire.flags & Wire::NOT_IN_RING == 0 && wire.origin != 0 {
                                if reader.reads_origin(wire.origin) {
                                    // Delivered from the publisher's ring.
                                    return;
                                }
                                reader.note_zenoh_copy(wire.origin, envelope.seq);
                            }
                        }
                        let _ = wire;
                        let envelope = match &held {
                            Some(fence) => match fence.hold(envelope) {
                                Some(e) => e,
                                None => return,
                            },
                            None => envelope,
                        };
                        let queue = &live_queue;
                        match block {
                            Some(wait) => {
                                let topic = envelope.topic.clone();
                                if queue.push_blocking(envelope, wait) {
                                    tracing::warn!(
                                        "a reliable subscriber of {topic} had no room for {wait:?}: its oldest message was dropped"
                                    );
                                }
                            }
                            None => {
                                queue.push(envelope);
                            }
                        }
                    }
                    Err(e) => tracing::warn!("dropped a message: {e}"),
                }
            })
            .await
            .map_err(transport)?;
        let token = self
            .session
            .liveliness()
            .declare_token(
                SubscriptionKey {
                    host: self.host.clone(),
                    bus: self.bus,
                    flags: SubscriberFlags {
                        reads_rings,
                        reliable: qos.is_reliable(),
                        transient_local: qos.keeps_history(),
                    },
                    pattern: pattern.clone(),
                    id: random_u64(),
                    owner: Some(owner.to_owned()),
                }
                .encode(),
            )
            .await
            .map_err(transport)?;
        if let Some(fence) = fence {
            let history = crate::history::fetch(&self.session, pattern).await;
            fence.open(history, &queue);
        }
        Ok(RemoteSubscription {
            _zenoh: zenoh,
            _token: token,
        })
    }

    /// Every Mecha10 publisher and subscription the network knows of now, from their
    /// liveliness tokens; waits at most `timeout` for the answers.
    pub(crate) async fn presence(&self, timeout: std::time::Duration) -> Result<Vec<Presence>> {
        let mut found = Vec::new();
        for (direction, key) in [
            (Direction::Publishes, PublicationKey::SPACE),
            (Direction::Subscribes, SubscriptionKey::SPACE),
        ] {
            let replies = self
                .session
                .liveliness()
                .get(key)
                .timeout(timeout)
                .await
                .map_err(transport)?;
            while let Ok(reply) = replies.recv_async().await {
                if let Ok(sample) = reply.result() {
                    found.extend(Presence::parse(direction, sample.key_expr().as_str()));
                }
            }
        }
        // The subscriptions this session already knows, from the directory's liveliness
        // subscriber. zenoh (1.10) answers such a query partly from that local knowledge and
        // leaves those tokens out of the router's answer; the local part is queued by the
        // querying thread while the router's final word comes on the network thread, and
        // under load the final word can arrive first, which ends the query without them
        // (seen as `topics list` missing a node's subscription about once in ten runs on a
        // loaded machine). The directory, which a subscriber feeds, loses nothing late.
        let known: Vec<String> = self.directory.entries.lock().keys().cloned().collect();
        found.extend(
            known
                .iter()
                .filter_map(|key| Presence::parse(Direction::Subscribes, key)),
        );
        found.sort();
        found.dedup();
        Ok(found)
    }

    pub(crate) async fn close(&self) {
        if let Err(e) = self.session.close().await {
            tracing::debug!("closing the zenoh session: {e}");
        }
    }

    pub(crate) fn session(&self) -> &zenoh::Session {
        &self.session
    }
}

/// A subscription's network side: its zenoh subscriber and its announcement.
pub(crate) struct RemoteSubscription {
    _zenoh: zenoh::pubsub::Subscriber<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

/// A publisher's zenoh outlet: to Mecha10 subscribers on the bus key that do not read its
/// ring, and to the others on the public key.
pub(crate) struct ZenohOutlet {
    session: zenoh::Session,
    /// The publisher also has a ring, which Mecha10 subscribers of this host read instead.
    beside_ring: bool,
    /// `m10/@pub/<host>/<bus>/<topic hex>/<owner hex>/<id>`, for `mecha10 topics list`.
    _presence: zenoh::liveliness::LivelinessToken,
    /// Answers for a `transient_local` publisher's history.
    _history: Option<zenoh::query::Queryable<()>>,
    /// Its node's name, for warnings.
    name: Arc<str>,
    /// Whether it publishes reliably.
    reliable: bool,
    /// The announcements of reliable subscribers it warned about, being best effort.
    warned: Mutex<HashSet<String>>,
    /// On the topic's bus key, for Mecha10 subscribers.
    zenoh: zenoh::pubsub::Publisher<'static>,
    /// On the topic's public key, for the others.
    public: zenoh::pubsub::Publisher<'static>,
    topic: TopicPath,
    bus: u64,
    host: String,
    directory: Arc<SubscriberDirectory>,
    /// Whether zenoh sees a subscriber of the bus key in another session.
    matching: Arc<AtomicBool>,
    /// Whether zenoh sees a subscriber of the public key in another session: a foreign one,
    /// or a gateway's.
    public_matching: Arc<AtomicBool>,
    cached_generation: AtomicU64,
    /// The `NEED_*` bits of what the announcements say.
    cached_need: AtomicU8,
}

/// A known Mecha10 subscriber needs the copy on the bus key.
const NEED_BUS: u8 = 1;
/// A Mecha10 subscriber's announcement matches at all.
const NEED_KNOWN: u8 = 2;
/// A gateway says a foreign subscriber listens to the topic.
const NEED_PUBLIC: u8 = 4;
/// A gateway is known, so its word decides about foreign subscribers.
const NEED_GATEWAY: u8 = 8;

impl Outlet for ZenohOutlet {
    /// On the bus key: when a matching subscriber is on another machine, does not read
    /// rings or the publisher has none, or when zenoh has a subscriber whose announcement has
    /// not come yet. On the public key: when the gateway says a foreign subscriber listens
    /// or, with no gateway on the network, when zenoh sees any subscriber of the public key
    /// (then none is a Mecha10 one).
    fn reach(&self, plan: &mut Plan) {
        let generation = self.directory.generation.load(Ordering::Acquire);
        let need = if self.cached_generation.load(Ordering::Acquire) == generation {
            self.cached_need.load(Ordering::Acquire)
        } else {
            let need = self.compute_need();
            self.cached_need.store(need, Ordering::Release);
            self.cached_generation.store(generation, Ordering::Release);
            need
        };
        plan.bus = need & NEED_BUS != 0
            || (need & NEED_KNOWN == 0 && self.matching.load(Ordering::Acquire));
        plan.public = need & NEED_PUBLIC != 0
            || (need & NEED_GATEWAY == 0 && self.public_matching.load(Ordering::Acquire));
    }

    fn send(&self, e: &Envelope, plan: &mut Plan) -> Result<()> {
        // Readers of the ring that it could not carry to get the bus copy instead.
        let bus = plan.bus || (plan.same_machine && !plan.in_ring);
        if !bus && !plan.public {
            return Ok(());
        }
        plan.networked = true;
        let wire = Wire {
            origin: plan.origin,
            flags: if plan.in_ring { 0 } else { Wire::NOT_IN_RING },
        };
        let header = e.encode_header(wire);
        let payload = e.payload.to_zbytes();
        // `wait` rather than `.await`: the synchronous path saves a future per message.
        if plan.public {
            self.public
                .put(payload.clone())
                .attachment(header.clone())
                .wait()
                .map_err(transport)?;
        }
        if bus {
            self.zenoh
                .put(payload)
                .attachment(header)
                .wait()
                .map_err(transport)?;
        }
        Ok(())
    }

    /// Whether a Mecha10 subscriber in another process is matched on every path it reads:
    /// its announcement is known, zenoh has a route to it when it needs the zenoh copy, and
    /// when it reads the publisher's ring, it has attached to the ring. Stricter than a
    /// plan's audience, which zenoh's matching status alone satisfies while a ring reader is
    /// still attaching (and would then drop the zenoh copy as one its ring delivers).
    fn matched(&self, plan: &Plan) -> bool {
        let (mut known, mut via_zenoh, mut via_ring) = (false, false, false);
        for ad in self.directory.entries.lock().values() {
            if !self.reaches(ad) {
                continue;
            }
            known = true;
            if self.reads_ring(ad) {
                via_ring = true;
            } else {
                via_zenoh = true;
            }
        }
        let zenoh_ok = !via_zenoh || self.matching.load(Ordering::Acquire);
        known && zenoh_ok && (!via_ring || plan.same_machine)
    }

    /// A buffer from zenoh's shared-memory pool; `None` while the pool is still being set
    /// up, when shared memory is off, or when the pool is full.
    fn buffer(&self, len: usize) -> Option<PayloadBuf> {
        use zenoh::shm::{BlockOn, GarbageCollect};
        let provider = self.session.get_shm_provider().into_option()?;
        provider
            .alloc(len)
            .with_policy::<BlockOn<GarbageCollect>>()
            .wait()
            .ok()
            .map(PayloadBuf::shm)
    }
}

impl ZenohOutlet {
    /// Whether the subscriber `ad` is one of this publisher's: in another bus, and matching
    /// its topic.
    fn reaches(&self, ad: &crate::directory::SubscriberAd) -> bool {
        ad.bus != self.bus && ad.pattern.matches(&self.topic)
    }

    /// Whether the subscriber `ad` reads this publisher's messages from its ring.
    fn reads_ring(&self, ad: &crate::directory::SubscriberAd) -> bool {
        self.beside_ring && ad.reads_rings && ad.host == self.host
    }

    fn compute_need(&self) -> u8 {
        let mut need = 0;
        for (key, ad) in self.directory.entries.lock().iter() {
            if !self.reaches(ad) {
                continue;
            }
            need |= NEED_KNOWN;
            if !self.reads_ring(ad) {
                need |= NEED_BUS;
            }
            if ad.reliable && !self.reliable && self.warned.lock().insert(key.clone()) {
                tracing::warn!(
                    "{} of {} (another process) asks for reliable delivery, but publisher `{}` of {} is best_effort: it gets best effort (messages may be dropped)",
                    crate::router::subscriber_name(ad.owner.as_deref().unwrap_or_default()),
                    ad.pattern,
                    self.name,
                    self.topic
                );
            }
        }
        if self
            .directory
            .foreign
            .lock()
            .values()
            .any(|t| *t == self.topic)
        {
            need |= NEED_PUBLIC;
        }
        if !self.directory.gateways.lock().is_empty() {
            need |= NEED_GATEWAY;
        }
        need
    }
}

impl NetworkConfig {
    /// The zenoh configuration this network configuration stands for: what every Mecha10
    /// process opens its session with (also what benchmarks give raw zenoh, to compare alike).
    pub fn zenoh_config(&self) -> Result<zenoh::Config> {
        zenoh_config(self)
    }
}

fn zenoh_config(network: &NetworkConfig) -> Result<zenoh::Config> {
    let mut config = zenoh::Config::default();
    let mut set = |key: &str, value: serde_json::Value| {
        config
            .insert_json5(key, &value.to_string())
            .map_err(|e| Error::Transport(format!("zenoh configuration `{key}`: {e}")))
    };
    set("mode", network.mode.as_str().into())?;
    set("connect/endpoints", serde_json::json!(network.connect))?;
    set("listen/endpoints", serde_json::json!(network.listen))?;
    set(
        "scouting/multicast/enabled",
        network.multicast_scouting.into(),
    )?;
    set(
        "transport/shared_memory/enabled",
        network.shared_memory.into(),
    )?;
    set(
        "transport/shared_memory/transport_optimization/pool_size",
        network.shared_memory_pool_bytes.into(),
    )?;
    Ok(config)
}
