//! The zenoh side of the bus.

use std::sync::Arc;

use zenoh::qos::CongestionControl;
use zenoh::sample::Locality;
use zenoh::Wait;

use crate::envelope::{Envelope, Payload, PayloadBuf};
use crate::error::{Error, Result};
use crate::network::NetworkConfig;
use crate::queue::BoundedQueue;
use crate::topic::{TopicPath, TopicPattern};

pub(crate) struct ZenohLink {
    session: zenoh::Session,
}

fn transport(e: impl std::fmt::Display) -> Error {
    Error::Transport(e.to_string())
}

impl ZenohLink {
    pub(crate) async fn open(network: &NetworkConfig) -> Result<Self> {
        if network.shared_memory {
            // A node killed by a signal leaves its shared-memory segments behind; a restart
            // would otherwise add a new set each time. zenoh removes segments no live process
            // maps.
            zenoh::shm::cleanup_orphaned_shm_segments();
        }
        let config = network.zenoh_config()?;
        let session = zenoh::open(config).await.map_err(transport)?;
        Ok(Self { session })
    }

    pub(crate) async fn declare_publisher(
        &self,
        topic: &TopicPath,
    ) -> Result<zenoh::pubsub::Publisher<'static>> {
        self.session
            .declare_publisher(topic.key_expr())
            .allowed_destination(Locality::Remote)
            // Block, not Drop: with Drop zenoh discards whole multi-fragment messages (camera
            // frames) under ordinary load. A slow *subscriber* still never slows a publisher:
            // the subscriber's callback only pushes into its own drop-oldest queue. What Block
            // propagates is a saturated link, and zenoh closes a link that stays stuck.
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(transport)
    }

    pub(crate) async fn declare_subscriber(
        &self,
        pattern: &TopicPattern,
        queue: Arc<BoundedQueue<Envelope>>,
    ) -> Result<zenoh::pubsub::Subscriber<()>> {
        let exact = pattern.exact();
        self.session
            .declare_subscriber(pattern.key_expr())
            .allowed_origin(Locality::Remote)
            .callback(move |sample| {
                let topic = match &exact {
                    Some(t) => t.clone(),
                    None => match TopicPath::from_key_expr(sample.key_expr().as_str()) {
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
                    Ok(envelope) => {
                        queue.push(envelope);
                    }
                    Err(e) => tracing::warn!("dropped a message: {e}"),
                }
            })
            .await
            .map_err(transport)
    }

    pub(crate) async fn close(&self) {
        if let Err(e) = self.session.close().await {
            tracing::debug!("closing the zenoh session: {e}");
        }
    }

    /// A shared-memory buffer from the session's own pool; `None` while the pool is still
    /// being set up, when shared memory is off, or when the pool is full.
    pub(crate) fn alloc_shm(&self, len: usize) -> Option<PayloadBuf> {
        use zenoh::shm::{BlockOn, GarbageCollect};
        let provider = self.session.get_shm_provider().into_option()?;
        provider
            .alloc(len)
            .with_policy::<BlockOn<GarbageCollect>>()
            .wait()
            .ok()
            .map(PayloadBuf::shm)
    }

    pub(crate) fn session(&self) -> &zenoh::Session {
        &self.session
    }
}

pub(crate) async fn put(publisher: &zenoh::pubsub::Publisher<'static>, e: &Envelope) -> Result<()> {
    // `wait` rather than `.await`: with congestion control `Drop` a put never blocks, and the
    // synchronous path saves a future per message.
    publisher
        .put(e.payload.to_zbytes())
        .attachment(e.encode_header())
        .wait()
        .map_err(transport)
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
