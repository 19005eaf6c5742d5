//! The bus: one per process, shared by every node in it.
//!
//! Messages between nodes of one process take the in-process path (an `Arc` handed to each
//! subscriber's queue, no encoding of the envelope). When the bus is connected to zenoh, the
//! same publication also goes to other processes: through the publisher's shared-memory ring
//! to those on this machine (Linux), through zenoh to the rest. A publisher's
//! [`Fanout`](crate::transport::Fanout) decides once per message which of these it takes.
//! Samples from other processes come in the same two ways; nothing is delivered twice.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Weak};

use parking_lot::RwLock;
use serde::Serialize;

use crate::envelope::{wall_clock_ns, Encoding, Envelope, Payload, PayloadBuf};
use crate::error::{Error, Result};
use crate::qos::Qos;
use crate::queue::BoundedQueue;
use crate::router::{LocalOutlet, LocalRouter};
use crate::topic::{TopicPath, TopicPattern};
use crate::transport::{Fanout, Outlet, Plan};

/// A handle on the process's bus. Cloning it is cheap; all clones are the same bus.
#[derive(Clone)]
pub struct Bus {
    inner: Arc<BusInner>,
}

pub(crate) struct BusInner {
    router: Arc<LocalRouter>,
    /// Topics whose subscribers a first publication waits for, and until when.
    expected: RwLock<Option<(std::collections::HashSet<TopicPath>, std::time::Instant)>>,
    #[cfg(feature = "zenoh")]
    pub(crate) remote: Option<crate::zenoh_link::ZenohLink>,
    /// This machine's rings, when shared memory is on.
    #[cfg(m10_shm)]
    rings: Option<crate::ring::LocalRings>,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus")
            .field("networked", &self.is_networked())
            .finish()
    }
}

impl Bus {
    /// A bus that only reaches nodes of this process: for tests, `mecha10 sim run` and
    /// single-process robots.
    pub fn in_process() -> Bus {
        Bus {
            inner: Arc::new(BusInner {
                router: Arc::default(),
                expected: RwLock::new(None),
                #[cfg(feature = "zenoh")]
                remote: None,
                #[cfg(m10_shm)]
                rings: None,
            }),
        }
    }

    /// A bus that also reaches other processes and machines through zenoh. It needs a
    /// multi-thread tokio runtime (one worker is enough): on a current-thread one it returns
    /// [`Error::Runtime`], saying so, rather than let zenoh panic.
    #[cfg(feature = "zenoh")]
    pub async fn connect(network: &crate::NetworkConfig) -> Result<Bus> {
        // zenoh panics on a current-thread runtime (it blocks in place); say why instead.
        if let Ok(handle) = tokio::runtime::Handle::try_current() {
            if handle.runtime_flavor() == tokio::runtime::RuntimeFlavor::CurrentThread {
                return Err(Error::Runtime(
                    "Bus::connect needs a multi-thread tokio runtime: zenoh cannot run on a current-thread one. Use `#[tokio::main(flavor = \"multi_thread\", worker_threads = 1)]`, or connect on a multi-thread runtime of its own and run your code where you like (a node process of `mecha10 dev` does so); `Bus::in_process()` runs anywhere".into(),
                ));
            }
        }
        #[cfg(m10_shm)]
        let host = network.shared_memory.then(crate::ring::host_id).flatten();
        #[cfg(not(m10_shm))]
        let host: Option<String> = None;
        let remote =
            crate::zenoh_link::ZenohLink::open(network, host.clone().unwrap_or("-".into())).await?;
        #[cfg(m10_shm)]
        let rings = match host {
            Some(host) => Some(
                crate::ring::LocalRings::start(
                    remote.session(),
                    remote.bus(),
                    network.shared_memory_pool_bytes,
                    host,
                )
                .await?,
            ),
            None => None,
        };
        Ok(Bus {
            inner: Arc::new(BusInner {
                router: Arc::default(),
                expected: RwLock::new(None),
                remote: Some(remote),
                #[cfg(m10_shm)]
                rings,
            }),
        })
    }

    /// Says that `topics` have subscribers somewhere (the static topology knows them): a
    /// publisher's first message on one of them waits until the network has matched a
    /// subscriber, for at most `within` from now, instead of going to nobody while routes
    /// form. The supervisor tells node processes so at start-up
    /// ([`env::AWAIT_SUBSCRIBERS`](crate::env::AWAIT_SUBSCRIBERS)).
    pub fn await_subscribers(
        &self,
        topics: impl IntoIterator<Item = TopicPath>,
        within: std::time::Duration,
    ) {
        *self.inner.expected.write() = Some((
            topics.into_iter().collect(),
            std::time::Instant::now() + within,
        ));
    }

    /// How long a first publication on `topic` may still wait for its subscribers: `None`
    /// when none are expected, zero once the bound has passed.
    fn first_wait(&self, topic: &TopicPath) -> Option<std::time::Duration> {
        let expected = self.inner.expected.read();
        let (topics, until) = expected.as_ref()?;
        if !topics.contains(topic) {
            return None;
        }
        Some(until.saturating_duration_since(std::time::Instant::now()))
    }

    /// Whether this bus reaches other processes.
    pub fn is_networked(&self) -> bool {
        #[cfg(feature = "zenoh")]
        {
            self.inner.remote.is_some()
        }
        #[cfg(not(feature = "zenoh"))]
        {
            false
        }
    }

    /// A best-effort, volatile publisher on `topic` in the name of `publisher` (the node's
    /// name).
    pub async fn publisher(&self, topic: &TopicPath, publisher: &str) -> Result<Publisher> {
        self.publisher_with(topic, publisher, Qos::default()).await
    }

    /// A publisher with the quality of service `qos`: see [`Qos`].
    pub async fn publisher_with(
        &self,
        topic: &TopicPath,
        publisher: &str,
        qos: Qos,
    ) -> Result<Publisher> {
        let entry = self.inner.router.add_publisher(topic, publisher, &qos);
        // Dropped on an error below, which takes the publisher out of the router again.
        let local = LocalOutlet::new(self.inner.router.clone(), entry.clone());
        #[cfg(m10_shm)]
        let ring: Option<Box<dyn Outlet>> = match &self.inner.rings {
            Some(rings) => match rings.publisher(topic, publisher, qos.is_reliable()).await {
                Ok(ring) => Some(Box::new(ring)),
                Err(e) => {
                    tracing::warn!(%topic, "no shared-memory ring, using zenoh only: {e}");
                    None
                }
            },
            None => None,
        };
        #[cfg(not(m10_shm))]
        let ring: Option<Box<dyn Outlet>> = None;
        #[cfg(feature = "zenoh")]
        let zenoh: Option<Box<dyn Outlet>> = match &self.inner.remote {
            Some(link) => {
                let (reliable, history) = (qos.is_reliable(), entry.history());
                let outlet = link
                    .declare_publisher(topic, publisher, reliable, history, ring.is_some())
                    .await?;
                Some(Box::new(outlet))
            }
            None => None,
        };
        #[cfg(not(feature = "zenoh"))]
        let zenoh: Option<Box<dyn Outlet>> = None;
        let local: Box<dyn Outlet> = Box::new(local);
        let outlets = ring.into_iter().chain(zenoh).chain([local]).collect();
        Ok(Publisher {
            bus: self.clone(),
            topic: topic.clone(),
            name: Arc::from(publisher),
            seq: AtomicU64::new(0),
            first: std::sync::atomic::AtomicBool::new(true),
            qos,
            fanout: Fanout::new(outlets),
        })
    }

    /// Subscribes to every topic `pattern` names, with a queue of `options`: a
    /// [`QueueOptions`](crate::QueueOptions) for a best-effort one, or a [`Qos`].
    pub async fn subscribe(
        &self,
        pattern: impl Into<TopicPattern>,
        options: impl Into<Qos>,
    ) -> Result<Subscription> {
        self.subscribe_as(pattern, options, "").await
    }

    /// [`subscribe`](Bus::subscribe) in the name of the node `owner`, which the network's
    /// announcement of the subscription carries (for `mecha10 topics list`) and warnings
    /// about it name.
    pub async fn subscribe_as(
        &self,
        pattern: impl Into<TopicPattern>,
        options: impl Into<Qos>,
        owner: &str,
    ) -> Result<Subscription> {
        let pattern = pattern.into();
        let qos = options.into();
        let queue = BoundedQueue::with_qos(&qos);
        let id = self.inner.router.add(&pattern, queue.clone(), owner, &qos);
        // Built first, so that an error below drops it, which removes its route again.
        #[cfg_attr(not(feature = "zenoh"), allow(unused_mut))]
        let mut subscription = Subscription {
            pattern,
            queue,
            id,
            bus: Arc::downgrade(&self.inner),
            #[cfg(m10_shm)]
            ring: None,
            #[cfg(feature = "zenoh")]
            _remote: None,
        };
        // A subscriber that loads history takes zenoh's copies, so that one fence orders its
        // history before its live messages. A reliable one reads rings, and a reliable
        // writer waits for it.
        #[cfg(m10_shm)]
        if !qos.keeps_history() {
            subscription.ring = self.inner.rings.as_ref().and_then(|rings| {
                let queue = subscription.queue.clone();
                rings.reader(&subscription.pattern, queue, qos.is_reliable())
            });
        }
        #[cfg(feature = "zenoh")]
        if let Some(link) = &self.inner.remote {
            let remote = link
                .declare_subscriber(
                    &subscription.pattern,
                    subscription.queue.clone(),
                    owner,
                    &qos,
                    #[cfg(m10_shm)]
                    subscription.ring.clone(),
                )
                .await?;
            subscription._remote = Some(remote);
        }
        Ok(subscription)
    }

    /// Every Mecha10 publisher and subscription the network knows of, in every process it
    /// reaches, waiting at most `timeout` for their announcements; none on an in-process bus.
    pub async fn presence(
        &self,
        timeout: std::time::Duration,
    ) -> Result<Vec<crate::presence::Presence>> {
        #[cfg(feature = "zenoh")]
        if let Some(link) = &self.inner.remote {
            return link.presence(timeout).await;
        }
        let _ = timeout;
        Ok(Vec::new())
    }

    /// Ends the network session, if any; the bus keeps working in-process.
    pub async fn close(&self) {
        #[cfg(feature = "zenoh")]
        if let Some(link) = &self.inner.remote {
            link.close().await;
        }
    }

    #[cfg(feature = "zenoh")]
    pub(crate) fn link(&self) -> Option<&crate::zenoh_link::ZenohLink> {
        self.inner.remote.as_ref()
    }
}

/// Publishes on one topic. Keep it and reuse it: it holds the topic's sequence counter and,
/// on zenoh, a declared publisher.
pub struct Publisher {
    bus: Bus,
    topic: TopicPath,
    name: Arc<str>,
    seq: AtomicU64,
    /// Nothing published yet: the first publication may wait for expected subscribers.
    first: std::sync::atomic::AtomicBool,
    qos: Qos,
    /// Its outlets: the ring, zenoh, this process.
    fanout: Fanout,
}

impl std::fmt::Debug for Publisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Publisher")
            .field("topic", &self.topic)
            .field("name", &self.name)
            .finish()
    }
}

impl Publisher {
    /// The topic this publisher writes.
    pub fn topic(&self) -> &TopicPath {
        &self.topic
    }

    /// The quality of service it publishes with.
    pub fn qos(&self) -> &Qos {
        &self.qos
    }

    /// Publishes `value` encoded as JSON. On an in-process bus with nobody subscribed to the
    /// topic, nothing is encoded (unless the publisher keeps a `transient_local` history): a
    /// simulator can publish every sensor at full rate for free.
    pub async fn publish_json<T: Serialize + ?Sized>(&self, value: &T) -> Result<()> {
        self.settle_first().await;
        let plan = self.fanout.plan();
        if plan.is_empty() {
            self.seq.fetch_add(1, Ordering::Relaxed);
            return Ok(());
        }
        let bytes = serde_json::to_vec(value).map_err(|source| Error::Codec {
            topic: self.topic.to_string(),
            action: "encoded",
            expected: None,
            field: None,
            source,
        })?;
        self.send(Encoding::Json, Payload::from(bytes), plan).await
    }

    /// A buffer of `len` bytes to fill and hand to
    /// [`publish_buffer`](Publisher::publish_buffer): in shared memory when the bus reaches
    /// other processes, the publisher's pool has room and `len` is 1 KiB or more (a smaller
    /// payload is copied into the ring's slot anyway), else on the heap.
    ///
    /// A shared-memory buffer is reused: it may still hold an earlier message's bytes, so
    /// write all of it (a heap buffer starts zeroed).
    pub fn buffer(&self, len: usize) -> PayloadBuf {
        self.fanout
            .buffer(len)
            .unwrap_or_else(|| PayloadBuf::heap(len))
    }

    /// Publishes a filled [`buffer`](Publisher::buffer) as raw bytes, without copying it.
    pub async fn publish_buffer(&self, buf: PayloadBuf) -> Result<()> {
        self.publish(Encoding::Raw, Payload::from(buf)).await
    }

    /// Publishes opaque bytes.
    pub async fn publish_raw(&self, bytes: impl Into<Payload>) -> Result<()> {
        self.publish(Encoding::Raw, bytes.into()).await
    }

    /// Publishes a payload already encoded as `encoding`.
    pub async fn publish(&self, encoding: Encoding, payload: Payload) -> Result<()> {
        self.settle_first().await;
        let plan = self.fanout.plan();
        self.send(encoding, payload, plan).await
    }

    /// Sends one message as `plan` says.
    async fn send(&self, encoding: Encoding, payload: Payload, mut plan: Plan) -> Result<()> {
        let envelope = Envelope {
            topic: self.topic.clone(),
            publisher: self.name.clone(),
            timestamp_ns: wall_clock_ns(),
            seq: self.seq.fetch_add(1, Ordering::Relaxed),
            encoding,
            payload,
        };
        if self.qos.is_reliable() && plan.same_machine {
            self.fanout.room(self.qos.max_block).await;
        }
        self.fanout.send(&envelope, &mut plan)?;
        if plan.full.is_empty() {
            return Ok(());
        }
        // Reliable, and some reliable subscribers have no room: wait for it, bounded.
        let deadline = tokio::time::Instant::now() + self.qos.max_block;
        for (queue, owner) in plan.full {
            if queue.push_within(envelope.clone(), deadline).await.is_err() && !queue.is_closed() {
                return Err(Error::Blocked {
                    topic: self.topic.to_string(),
                    subscriber: crate::router::subscriber_name(&owner),
                    waited: self.qos.max_block,
                    depth: queue.capacity(),
                });
            }
        }
        Ok(())
    }

    /// Before the first publication: waits for the subscribers the bus expects on this topic
    /// ([`Bus::await_subscribers`]), bounded; afterwards one atomic load.
    async fn settle_first(&self) {
        if self.first.load(Ordering::Relaxed) && self.first.swap(false, Ordering::AcqRel) {
            if let Some(wait) = self.bus.first_wait(&self.topic) {
                if !self.wait_until_matched(wait).await {
                    // Said, not silent: the message goes out, and may reach nobody.
                    tracing::warn!(
                        "the first message on {} goes out before the subscribers this session expects were matched (their routes were not up in time); it may be lost",
                        self.topic
                    );
                }
            }
        }
    }

    /// Whether anyone could receive a publication: a subscriber in this process, a reader of
    /// this publisher's ring, or a subscriber zenoh knows of.
    pub fn has_audience(&self) -> bool {
        self.fanout.plan().has_audience()
    }

    /// Waits until someone could receive a publication ([`has_audience`]'s test), at most
    /// `timeout`; whether someone can. A tool that publishes one message (`mecha10 topics
    /// pub`) calls it first: right after a publisher is declared, the network may not know
    /// its subscribers yet.
    ///
    /// [`has_audience`]: Publisher::has_audience
    pub async fn wait_for_audience(&self, timeout: std::time::Duration) -> bool {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            if self.has_audience() {
                return true;
            }
            if tokio::time::Instant::now() >= deadline {
                return false;
            }
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
        }
    }

    /// Waits until a subscriber in this process has a route, or one in another process is
    /// matched on every path it reads (see `fully_matched`), at most `timeout`.
    async fn wait_until_matched(&self, timeout: std::time::Duration) -> bool {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            if self.fanout.matched() {
                return true;
            }
            if tokio::time::Instant::now() >= deadline {
                return false;
            }
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
        }
    }

    /// How many messages this publisher has sent.
    pub fn sent(&self) -> u64 {
        self.seq.load(Ordering::Relaxed)
    }

    /// Which paths this publisher's messages took so far.
    pub fn stats(&self) -> PublisherStats {
        let (shared_memory, network) = self.fanout.counts();
        PublisherStats {
            sent: self.sent(),
            shared_memory,
            network,
        }
    }
}

/// Where a publisher's messages went: see [`Publisher::stats`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub struct PublisherStats {
    /// Messages published.
    pub sent: u64,
    /// Messages written to the publisher's shared-memory ring while subscribers of other
    /// processes on this machine read it.
    pub shared_memory: u64,
    /// Messages sent through zenoh, to other machines or to subscribers that do not read
    /// shared memory.
    pub network: u64,
}

/// A subscriber's end of the bus: a bounded queue of envelopes that drops its oldest message
/// when full and counts the drops.
pub struct Subscription {
    pattern: TopicPattern,
    queue: Arc<BoundedQueue<Envelope>>,
    id: u64,
    bus: Weak<BusInner>,
    /// Its reading of this machine's rings, which its `recv` does.
    #[cfg(m10_shm)]
    ring: Option<Arc<crate::ring::RingReader>>,
    /// Held for its zenoh declarations.
    #[cfg(feature = "zenoh")]
    _remote: Option<crate::zenoh_link::RemoteSubscription>,
}

impl std::fmt::Debug for Subscription {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subscription")
            .field("pattern", &self.pattern)
            .field("queued", &self.queue.len())
            .field("dropped", &self.queue.dropped())
            .finish()
    }
}

impl Subscription {
    /// The topics this subscription receives.
    pub fn pattern(&self) -> &TopicPattern {
        &self.pattern
    }

    /// Waits for the next message.
    pub async fn recv(&self) -> Option<Envelope> {
        #[cfg(m10_shm)]
        if let Some(reader) = &self.ring {
            return reader.recv().await;
        }
        self.queue.pop().await
    }

    /// The next message if one is waiting.
    pub fn try_recv(&self) -> Option<Envelope> {
        self.drain_rings();
        self.queue.try_pop()
    }

    /// The newest waiting message, discarding older ones.
    pub fn latest(&self) -> Option<Envelope> {
        self.drain_rings();
        self.queue.pop_latest()
    }

    /// Moves what waits in publishers' rings into the queue.
    fn drain_rings(&self) {
        #[cfg(m10_shm)]
        if let Some(reader) = &self.ring {
            reader.drain();
        }
    }

    /// How many messages were dropped because this subscriber fell behind.
    pub fn dropped(&self) -> u64 {
        self.drain_rings();
        self.queue.dropped()
    }

    /// How many messages the subscription's queue holds at most.
    pub fn capacity(&self) -> usize {
        self.queue.capacity()
    }

    /// A handle on this subscription's drop count that other code can read without the
    /// subscription (a node's status, a monitor), and that outlives it.
    pub fn drop_counter(&self) -> DropCounter {
        DropCounter(self.queue.drop_count())
    }
}

/// A live view of one subscription's drop count: see [`Subscription::drop_counter`].
///
/// Drops in the subscription's queue are counted as they happen; messages lost in a
/// publisher's shared-memory ring (a reader lapped by its writer) are counted when the
/// subscriber next reads, since only then does it look at the ring.
#[derive(Debug, Clone)]
pub struct DropCounter(Arc<AtomicU64>);

impl DropCounter {
    /// Messages dropped so far.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

impl Drop for Subscription {
    fn drop(&mut self) {
        self.queue.close();
        if let Some(bus) = self.bus.upgrade() {
            bus.router.remove(self.id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::QueueOptions;

    fn topic(s: &str) -> TopicPath {
        TopicPath::new(s).unwrap()
    }

    #[tokio::test]
    async fn an_expected_subscriber_gets_the_first_message_though_it_subscribes_after_it_is_sent() {
        let bus = Bus::in_process();
        bus.await_subscribers([topic("/late")], std::time::Duration::from_secs(30));
        let publisher = bus.publisher(&topic("/late"), "early").await.unwrap();
        let sending = tokio::spawn(async move { publisher.publish_json(&1u32).await });
        // The send is under way, waiting: only now does its subscriber come.
        tokio::task::yield_now().await;
        let sub = bus
            .subscribe(topic("/late"), QueueOptions::default())
            .await
            .unwrap();
        sending.await.unwrap().unwrap();
        assert_eq!(sub.try_recv().map(|e| e.seq), Some(0));
    }

    #[tokio::test]
    async fn past_its_bound_a_first_message_waits_no_longer() {
        let bus = Bus::in_process();
        bus.await_subscribers([topic("/nobody")], std::time::Duration::ZERO);
        assert_eq!(
            bus.first_wait(&topic("/nobody")),
            Some(std::time::Duration::ZERO)
        );
        assert_eq!(bus.first_wait(&topic("/other")), None);
        let publisher = bus.publisher(&topic("/nobody"), "alone").await.unwrap();
        publisher.publish_json(&1u32).await.unwrap();
        assert_eq!(publisher.sent(), 1);
    }

    #[tokio::test]
    async fn in_process_delivery_keeps_order_and_sequence() {
        let bus = Bus::in_process();
        let sub = bus
            .subscribe(topic("/chatter"), QueueOptions::default())
            .await
            .unwrap();
        let publisher = bus.publisher(&topic("/chatter"), "speaker").await.unwrap();
        for i in 0..10 {
            publisher.publish_json(&i).await.unwrap();
        }
        for i in 0..10u64 {
            let e = sub.recv().await.unwrap();
            assert_eq!(e.seq, i);
            assert_eq!(&*e.publisher, "speaker");
            assert_eq!(e.decode::<u64>().unwrap(), i);
        }
        assert!(sub.try_recv().is_none());
    }

    #[tokio::test]
    async fn slow_subscriber_does_not_block_the_publisher_and_drops_are_counted() {
        let bus = Bus::in_process();
        let sub = bus
            .subscribe(topic("/fast"), QueueOptions { capacity: 4 })
            .await
            .unwrap();
        let publisher = bus.publisher(&topic("/fast"), "p").await.unwrap();
        for i in 0..100 {
            publisher.publish_json(&i).await.unwrap();
        }
        assert_eq!(sub.dropped(), 96);
        let counter = sub.drop_counter();
        assert_eq!((counter.get(), sub.capacity()), (96, 4));
        assert_eq!(sub.recv().await.unwrap().decode::<i32>().unwrap(), 96);
        drop(sub);
        assert_eq!(counter.get(), 96, "the count outlives the subscription");
    }

    #[tokio::test]
    async fn wildcard_subscription_sees_every_matching_topic() {
        let bus = Bus::in_process();
        let all = bus
            .subscribe(TopicPattern::new("/**").unwrap(), QueueOptions::default())
            .await
            .unwrap();
        let sensors = bus
            .subscribe(
                TopicPattern::new("/sensors/*").unwrap(),
                QueueOptions::default(),
            )
            .await
            .unwrap();
        for t in ["/odom", "/sensors/obstacle"] {
            bus.publisher(&topic(t), "p")
                .await
                .unwrap()
                .publish_json(&1)
                .await
                .unwrap();
        }
        assert_eq!(all.try_recv().unwrap().topic.as_str(), "/odom");
        assert_eq!(all.try_recv().unwrap().topic.as_str(), "/sensors/obstacle");
        assert_eq!(
            sensors.try_recv().unwrap().topic.as_str(),
            "/sensors/obstacle"
        );
        assert!(sensors.try_recv().is_none());
    }

    #[tokio::test]
    async fn publishing_to_nobody_still_counts_and_a_later_subscriber_gets_later_messages() {
        let bus = Bus::in_process();
        let publisher = bus.publisher(&topic("/quiet"), "p").await.unwrap();
        publisher.publish_json(&1).await.unwrap();
        let sub = bus
            .subscribe(topic("/quiet"), QueueOptions::default())
            .await
            .unwrap();
        publisher.publish_json(&2).await.unwrap();
        let e = sub.try_recv().unwrap();
        assert_eq!((e.seq, e.decode::<i32>().unwrap()), (1, 2));
        assert!(sub.try_recv().is_none());
    }

    #[tokio::test]
    async fn dropped_subscription_is_removed_from_the_router() {
        let bus = Bus::in_process();
        let sub = bus
            .subscribe(topic("/x"), QueueOptions::default())
            .await
            .unwrap();
        drop(sub);
        assert!(!bus.inner.router.has_route(&topic("/x")));
    }
}
