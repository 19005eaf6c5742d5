//! [`Context`]: a node's only door to the world.

mod drops;
mod topic_paths;

use std::collections::HashMap;
use std::marker::PhantomData;
use std::sync::Arc;
use std::time::Duration;

use mecha10_messaging::{Bus, Envelope, Payload, Publisher, QueueOptions, Subscription, TopicPath};
use parking_lot::{Mutex, RwLock};
use serde::de::DeserializeOwned;
use serde::Serialize;
use tokio::sync::watch;

use crate::clock::Clock;
use crate::error::Error;
use crate::traffic::{Traffic, TrafficSource};
pub use drops::SubscriptionDrops;
use drops::{DropMonitor, Tracked, DEFAULT_WARNING_INTERVAL};

type Result<T, E = Error> = std::result::Result<T, E>;
use crate::topics::TopicsConfig;

/// What a running node uses to talk to the rest of the robot: publish, receive, read the clock,
/// and learn that it should stop. Cheap to clone; clones are the same context.
#[derive(Clone)]
pub struct Context {
    inner: Arc<ContextInner>,
}

struct ContextInner {
    node: String,
    bus: Bus,
    clock: Clock,
    topics: TopicsConfig,
    inputs: HashMap<String, Input>,
    drops: DropMonitor,
    publishers: RwLock<HashMap<TopicPath, Arc<Publisher>>>,
    watches: RwLock<HashMap<TopicPath, Watch>>,
    shutdown: watch::Receiver<bool>,
    _shutdown_owner: Option<watch::Sender<bool>>,
    traffic: Traffic,
    /// [`Context::warn_limited`]'s keys: when each last warned, and how many it held back
    /// since.
    warnings: Mutex<HashMap<String, (std::time::Instant, u64)>>,
    warning_interval: Duration,
}

impl TrafficSource for ContextInner {
    fn node(&self) -> &str {
        &self.node
    }

    fn published(&self) -> u64 {
        self.publishers.read().values().map(|p| p.sent()).sum()
    }

    fn dropped(&self) -> u64 {
        self.drops.totals().iter().map(|d| d.dropped).sum()
    }
}

impl std::fmt::Debug for Context {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Context")
            .field("node", &self.inner.node)
            .field("topics", &self.inner.topics)
            .finish()
    }
}

/// Builds a [`Context`]; the runtime does this for every node it starts, tests do it by hand.
///
/// ```
/// use mecha10_core::{Clock, Context};
/// # #[tokio::main(flavor = "current_thread")]
/// # async fn main() -> anyhow::Result<()> {
/// let clock = Clock::simulated();
/// let ctx = Context::builder("test-node").clock(clock.clone()).build().await?;
/// clock.advance(std::time::Duration::from_secs(1));
/// assert_eq!(ctx.now().as_secs(), 1);
/// # Ok(())
/// # }
/// ```
pub struct ContextBuilder {
    node: String,
    bus: Option<Bus>,
    clock: Clock,
    topics: TopicsConfig,
    /// The queue the node's code asked for its inputs, over the topics' default QoS.
    queue: Option<QueueOptions>,
    shutdown: Option<watch::Receiver<bool>>,
    drop_warning_interval: Duration,
    traffic: Traffic,
}

/// A subscribed semantic input and the reporting of its drops.
struct Input {
    subscription: Subscription,
    drops: Arc<Tracked>,
}

impl ContextBuilder {
    /// The bus to use; a fresh in-process bus if not given.
    pub fn bus(mut self, bus: Bus) -> Self {
        self.bus = Some(bus);
        self
    }

    /// The clock to read; the wall clock if not given.
    pub fn clock(mut self, clock: Clock) -> Self {
        self.clock = clock;
        self
    }

    /// The node's topic table.
    pub fn topics(mut self, topics: TopicsConfig) -> Self {
        self.topics = topics;
        self
    }

    /// Queue of each subscribed input (a `depth` in its `topics` entry still wins).
    pub fn queue(mut self, queue: QueueOptions) -> Self {
        self.queue = Some(queue);
        self
    }

    /// How often, at most, a warning about one subscription's lost messages is logged
    /// (wall time; 5 s if not given). A warning is logged only when more were lost since
    /// the last one.
    pub fn drop_warning_interval(mut self, interval: Duration) -> Self {
        self.drop_warning_interval = interval;
        self
    }

    /// A signal that turns `true` when the node should stop.
    pub fn shutdown(mut self, shutdown: watch::Receiver<bool>) -> Self {
        self.shutdown = Some(shutdown);
        self
    }

    /// Counts the node's messages in `traffic`, which its launcher reads (see [`Traffic`]).
    pub fn traffic(mut self, traffic: Traffic) -> Self {
        self.traffic = traffic;
        self
    }

    /// Subscribes to every topic under `topics.subscribes` (and every flat named entry) and
    /// returns the context.
    pub async fn build(self) -> Result<Context> {
        let bus = self.bus.unwrap_or_else(Bus::in_process);
        let drops = DropMonitor::new(&self.node, self.drop_warning_interval);
        let warning_interval = self.drop_warning_interval;
        let mut inputs = HashMap::new();
        // Flat named entries may be read too, so they are subscribed like `subscribes`; a
        // node that only publishes on one leaves a bounded queue that drops what it never reads.
        let flat = self.topics.subscribes.len();
        for (i, (name, path)) in self
            .topics
            .subscribes
            .iter()
            .chain(&self.topics.named)
            .enumerate()
        {
            if !inputs.contains_key(name) {
                let mut base = crate::topics::default_qos(path);
                if let Some(queue) = self.queue {
                    base.depth = queue.capacity;
                }
                if i >= flat {
                    // The node may only publish on a flat entry: its own unread input must
                    // not hold reliable publishers back (the entry may still ask for it).
                    base.reliability = mecha10_messaging::Reliability::BestEffort;
                }
                let qos = self
                    .topics
                    .entry_qos(crate::topics::QosSide::Subscribes, name)
                    .apply(base);
                let subscription = bus.subscribe_as(path.clone(), qos, &self.node).await?;
                let input = Input {
                    drops: drops.track(&subscription),
                    subscription,
                };
                inputs.insert(name.clone(), input);
            }
        }
        let (owner, shutdown) = match self.shutdown {
            Some(rx) => (None, rx),
            None => {
                let (tx, rx) = watch::channel(false);
                (Some(tx), rx)
            }
        };
        let inner = Arc::new(ContextInner {
            node: self.node,
            bus,
            clock: self.clock,
            topics: self.topics,
            inputs,
            drops,
            publishers: RwLock::new(HashMap::new()),
            watches: RwLock::new(HashMap::new()),
            shutdown,
            _shutdown_owner: owner,
            traffic: self.traffic,
            warnings: Mutex::new(HashMap::new()),
            warning_interval,
        });
        let source: Arc<dyn TrafficSource> = inner.clone();
        inner.traffic.bind(Arc::downgrade(&source));
        Ok(Context { inner })
    }
}

impl Context {
    /// Starts building a context for the node called `node`.
    pub fn builder(node: impl Into<String>) -> ContextBuilder {
        ContextBuilder {
            node: node.into(),
            bus: None,
            clock: Clock::wall(),
            topics: TopicsConfig::default(),
            queue: None,
            shutdown: None,
            drop_warning_interval: DEFAULT_WARNING_INTERVAL,
            traffic: Traffic::default(),
        }
    }

    /// The node's name, e.g. `speaker`.
    pub fn node_name(&self) -> &str {
        &self.inner.node
    }

    /// The bus the node is on.
    pub fn bus(&self) -> &Bus {
        &self.inner.bus
    }

    /// The node's topic table.
    pub fn topics(&self) -> &TopicsConfig {
        &self.inner.topics
    }

    /// Logs `message()` as a warning at most once per
    /// [`drop_warning_interval`](ContextBuilder::drop_warning_interval) (5 s by default) for
    /// each `key`, as drops are, telling how many it held back since the last one: for a
    /// mistake that arrives with every message, such as a message that does not decode.
    /// `message` is called only when the warning is written. At most 256 keys are tracked;
    /// past them, a new key's warnings are held back alone. Whether it wrote this one.
    pub fn warn_limited(&self, key: &str, message: impl FnOnce() -> String) -> bool {
        let now = std::time::Instant::now();
        let mut warnings = self.inner.warnings.lock();
        let full = warnings.len() >= 256;
        let held = match warnings.get_mut(key) {
            Some((at, held)) if now.duration_since(*at) < self.inner.warning_interval => {
                *held += 1;
                return false;
            }
            Some((at, held)) => {
                *at = now;
                std::mem::take(held)
            }
            None if full => return false,
            None => {
                warnings.insert(key.to_owned(), (now, 0));
                0
            }
        };
        drop(warnings);
        let message = message();
        if held == 0 {
            tracing::warn!(node = %self.inner.node, "{message}");
        } else {
            tracing::warn!(
                node = %self.inner.node,
                "{message} ({held} more like it since the last warning)"
            );
        }
        true
    }

    /// The clock the node lives by.
    pub fn clock(&self) -> &Clock {
        &self.inner.clock
    }

    /// Time since the clock started (simulated time in a simulation).
    pub fn now(&self) -> Duration {
        self.inner.clock.now()
    }

    /// Waits `duration` of the node's clock.
    pub async fn sleep(&self, duration: Duration) {
        self.inner.clock.sleep(duration).await;
    }

    /// Publishes `value` as JSON under the semantic name `semantic`, which
    /// `topics.publishes` maps to a topic path.
    pub async fn publish<T: Serialize + Send>(&self, semantic: &str, value: T) -> Result<()> {
        let path = self.published_topic(semantic)?;
        self.publish_on(path, &value).await
    }

    /// Publishes `msg` as JSON on the topic `path`.
    pub async fn publish_to<T: Serialize + ?Sized>(&self, path: &str, msg: &T) -> Result<()> {
        let publisher = self.publisher_for(path).await?;
        publisher.publish_json(msg).await?;
        Ok(())
    }

    /// Publishes raw bytes (images, point clouds) on the topic `path`.
    pub async fn publish_bytes(&self, path: &str, bytes: impl Into<Payload>) -> Result<()> {
        let publisher = self.publisher_for(path).await?;
        publisher.publish_raw(bytes).await?;
        Ok(())
    }

    /// The reusable publisher for `path`, declared on first use.
    pub async fn publisher_for(&self, path: &str) -> Result<Arc<Publisher>> {
        let topic = TopicPath::new(path)?;
        self.publisher(&topic).await
    }

    /// The reusable publisher for `topic`, declared on first use with the QoS the topic table
    /// gives it ([`TopicsConfig::publish_qos_on`]).
    pub async fn publisher(&self, topic: &TopicPath) -> Result<Arc<Publisher>> {
        if let Some(p) = self.inner.publishers.read().get(topic) {
            return Ok(p.clone());
        }
        let qos = self.inner.topics.publish_qos_on(topic);
        let created = Arc::new(
            self.inner
                .bus
                .publisher_with(topic, &self.inner.node, qos)
                .await?,
        );
        Ok(self
            .inner
            .publishers
            .write()
            .entry(topic.clone())
            .or_insert(created)
            .clone())
    }

    /// The next waiting message on the subscribed semantic name `semantic`, if any, decoded as
    /// `T`. Never waits.
    pub fn try_recv<T: DeserializeOwned>(&self, semantic: &str) -> Result<Option<T>> {
        let input = self.input(semantic)?;
        let received = input.subscription.try_recv();
        input.drops.report();
        match received {
            Some(envelope) => {
                self.inner.traffic.count_received();
                Ok(Some(envelope.decode()?))
            }
            None => Ok(None),
        }
    }

    /// Waits for the next message on the subscribed semantic name `semantic`; `None` when the
    /// node is shutting down.
    pub async fn recv<T: DeserializeOwned>(&self, semantic: &str) -> Result<Option<T>> {
        let input = self.input(semantic)?;
        let mut shutdown = self.inner.shutdown.clone();
        let received = tokio::select! {
            envelope = input.subscription.recv() => envelope,
            _ = shutdown.wait_for(|stop| *stop) => None,
        };
        input.drops.report();
        match received {
            Some(e) => {
                self.inner.traffic.count_received();
                Ok(Some(e.decode()?))
            }
            None => Ok(None),
        }
    }

    /// What each of the node's subscriptions has lost because the node fell behind: its
    /// semantic inputs and the receivers of [`subscribe`](Context::subscribe) that still
    /// exist. (A [`Watch`] is not listed: keeping only the newest message is its purpose.)
    ///
    /// The same losses are logged as warnings from the receive paths, at most once per
    /// [`drop_warning_interval`](ContextBuilder::drop_warning_interval) per subscription.
    pub fn dropped(&self) -> Vec<SubscriptionDrops> {
        self.inner.drops.totals()
    }

    fn input(&self, semantic: &str) -> Result<&Input> {
        self.inner
            .inputs
            .get(semantic)
            .ok_or_else(|| self.unknown(semantic, "subscribes", &self.inner.topics.subscribes))
    }

    /// Subscribes to the topic `path` with a typed receiver of its own.
    pub async fn subscribe<T: DeserializeOwned>(&self, path: &str) -> Result<Receiver<T>> {
        self.subscribe_with(path, QueueOptions::default()).await
    }

    /// [`subscribe`](Context::subscribe) with a chosen queue.
    pub async fn subscribe_with<T: DeserializeOwned>(
        &self,
        path: &str,
        queue: QueueOptions,
    ) -> Result<Receiver<T>> {
        self.subscribe_topic(&TopicPath::new(path)?, queue).await
    }

    /// A handle on the latest message of `path`; the first call for a path subscribes to it,
    /// later calls return the same handle at the cost of one map look-up.
    pub async fn watch(&self, path: &str) -> Result<Watch> {
        self.watch_topic(&TopicPath::new(path)?).await
    }

    /// The latest message seen on `path`, decoded as `T`; `None` until one has arrived.
    pub async fn latest<T: DeserializeOwned>(&self, path: &str) -> Result<Option<T>> {
        let watch = self.watch(path).await?;
        match watch.latest() {
            Some(e) => Ok(Some(e.decode()?)),
            None => Ok(None),
        }
    }

    /// Whether the node has been asked to stop.
    pub fn is_shutdown(&self) -> bool {
        *self.inner.shutdown.borrow()
    }

    /// Resolves when the node is asked to stop.
    pub async fn shutdown_requested(&self) {
        let mut rx = self.inner.shutdown.clone();
        // An error means the sender is gone, which also means: stop.
        let _ = rx.wait_for(|stop| *stop).await;
    }
}

/// A typed stream of messages from one topic.
pub struct Receiver<T> {
    subscription: Subscription,
    drops: Arc<Tracked>,
    shutdown: watch::Receiver<bool>,
    traffic: Traffic,
    _type: PhantomData<fn() -> T>,
}

impl<T: DeserializeOwned> Receiver<T> {
    /// Waits for the next message; `None` when the node is shutting down. A message that does
    /// not decode as `T` is an error, and the next call goes on with the one after it.
    pub async fn recv(&mut self) -> Option<Result<T>> {
        self.recv_envelope()
            .await
            .map(|e| e.decode::<T>().map_err(Error::from))
    }

    /// The next waiting message, if any.
    pub fn try_recv(&mut self) -> Option<Result<T>> {
        let received = self.subscription.try_recv();
        self.drops.report();
        if received.is_some() {
            self.traffic.count_received();
        }
        received.map(|e| e.decode::<T>().map_err(Error::from))
    }

    /// Waits for the next envelope, undecoded.
    pub async fn recv_envelope(&mut self) -> Option<Envelope> {
        let received = tokio::select! {
            envelope = self.subscription.recv() => envelope,
            _ = self.shutdown.wait_for(|stop| *stop) => None,
        };
        self.drops.report();
        if received.is_some() {
            self.traffic.count_received();
        }
        received
    }

    /// Messages dropped because this receiver fell behind.
    pub fn dropped(&self) -> u64 {
        self.subscription.dropped()
    }
}

/// The latest message on one topic, kept as it arrives. Cloning shares the handle.
#[derive(Clone)]
pub struct Watch {
    inner: Arc<WatchInner>,
}

struct WatchInner {
    subscription: Subscription,
    last: Mutex<Option<Envelope>>,
    traffic: Traffic,
}

impl std::fmt::Debug for Watch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Watch")
            .field("topic", self.inner.subscription.pattern())
            .finish()
    }
}

impl Watch {
    /// The newest envelope that has arrived, if any. Its `seq` and `publisher` tell whether it
    /// is the one seen last time, so callers can cache what they decoded.
    pub fn latest(&self) -> Option<Envelope> {
        let mut last = self.inner.last.lock();
        if let Some(newer) = self.inner.subscription.latest() {
            self.inner.traffic.count_received();
            *last = Some(newer);
        }
        last.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Twist;

    /// A context named `n` on `bus` with the topic table `topics` (also for the tests of
    /// `context`'s submodules).
    pub(super) async fn ctx_with(bus: &Bus, topics: serde_json::Value) -> Context {
        Context::builder("n")
            .bus(bus.clone())
            .topics(serde_json::from_value(topics).unwrap())
            .build()
            .await
            .unwrap()
    }

    #[tokio::test]
    async fn a_flat_entry_the_node_only_publishes_on_never_holds_it_back() {
        // `/n/status` is reliable by default; the node's own input of its flat entry is not.
        let bus = Bus::in_process();
        let node = ctx_with(&bus, serde_json::json!({"status": "/n/status"})).await;
        let started = std::time::Instant::now();
        for i in 0..100u32 {
            node.publish("status", i).await.unwrap();
        }
        assert!(started.elapsed() < Duration::from_secs(5));
        assert_eq!(
            node.dropped()[0].dropped,
            90,
            "its unread input drops the oldest"
        );
    }

    #[tokio::test]
    async fn a_warning_that_comes_with_every_message_is_written_once_an_interval_per_key() {
        let node = Context::builder("n")
            .drop_warning_interval(Duration::from_millis(200))
            .build()
            .await
            .unwrap();
        let mut asked = 0;
        let mut written = 0;
        for _ in 0..50 {
            written += u32::from(node.warn_limited("cmd", || {
                asked += 1;
                "ignored a command".into()
            }));
        }
        assert_eq!((written, asked), (1, 1), "once, and built once");
        assert!(node.warn_limited("estop", || "another key".into()));
        std::thread::sleep(Duration::from_millis(250));
        assert!(node.warn_limited("cmd", || "again, with the count held back".into()));
        assert!(!node.warn_limited("cmd", || unreachable!()));
    }

    #[tokio::test]
    async fn a_message_that_does_not_decode_names_the_type_and_the_field() {
        let bus = Bus::in_process();
        let rx = ctx_with(
            &bus,
            serde_json::json!({"subscribes": [{"cmd": "/teleop/cmd"}]}),
        )
        .await;
        let tx = ctx_with(
            &bus,
            serde_json::json!({"publishes": [{"cmd": "/teleop/cmd"}]}),
        )
        .await;
        // ROS's Twist shape where ours is two numbers.
        tx.publish(
            "cmd",
            serde_json::json!({"linear": {"x": 0.4}, "angular": 0.0}),
        )
        .await
        .unwrap();
        let error = rx.try_recv::<Twist>("cmd").unwrap_err().to_string();
        assert!(
            error.contains("message on `/teleop/cmd` could not be decoded as Twist at `linear`: invalid type: map, expected f64"),
            "{error}"
        );
    }

    #[tokio::test]
    async fn semantic_names_resolve_through_the_topic_table() {
        let bus = Bus::in_process();
        let rx = ctx_with(
            &bus,
            serde_json::json!({"subscribes": [{"input": "/wire"}]}),
        )
        .await;
        let tx = ctx_with(
            &bus,
            serde_json::json!({"publishes": [{"output": "/wire"}]}),
        )
        .await;
        tx.publish("output", serde_json::json!({"value": 42}))
            .await
            .unwrap();
        let got: serde_json::Value = rx.try_recv("input").unwrap().unwrap();
        assert_eq!(got["value"], 42);
        assert!(rx.try_recv::<serde_json::Value>("input").unwrap().is_none());
    }

    #[tokio::test]
    async fn flat_named_topics_work_both_ways() {
        let bus = Bus::in_process();
        let llm = ctx_with(
            &bus,
            serde_json::json!({"command_in": "/ai/command", "response_out": "/ai/response"}),
        )
        .await;
        let user = ctx_with(&bus, serde_json::json!({"publishes": [{"cmd": "/ai/command"}], "subscribes": [{"answer": "/ai/response"}]})).await;
        user.publish("cmd", "go forward").await.unwrap();
        assert_eq!(
            llm.try_recv::<String>("command_in").unwrap().as_deref(),
            Some("go forward")
        );
        llm.publish("response_out", "ok").await.unwrap();
        assert_eq!(
            user.try_recv::<String>("answer").unwrap().as_deref(),
            Some("ok")
        );
    }

    #[tokio::test]
    async fn traffic_counts_what_the_code_publishes_and_takes_on_every_path() {
        let bus = Bus::in_process();
        let traffic = Traffic::default();
        let topics: TopicsConfig =
            serde_json::from_value(serde_json::json!({"subscribes": [{"input": "/wire"}]}))
                .unwrap();
        let ctx = Context::builder("counted")
            .bus(bus.clone())
            .topics(topics)
            .traffic(traffic.clone())
            .build()
            .await
            .unwrap();
        let mut typed = ctx.subscribe::<u32>("/wire").await.unwrap();
        let watch = ctx.watch("/wire").await.unwrap();
        ctx.publish_to("/wire", &1u32).await.unwrap();
        let direct = ctx.publisher_for("/wire").await.unwrap();
        direct.publish_json(&2u32).await.unwrap();
        assert_eq!(ctx.try_recv::<u32>("input").unwrap(), Some(1));
        assert_eq!(ctx.recv::<u32>("input").await.unwrap(), Some(2));
        assert_eq!(typed.try_recv().map(Result::unwrap), Some(1));
        assert!(watch.latest().is_some());
        let seen = traffic.snapshot().unwrap();
        assert_eq!(
            (
                seen.node.as_str(),
                seen.published,
                seen.received,
                seen.dropped
            ),
            ("counted", 2, 4, 0)
        );
    }

    #[tokio::test]
    async fn unknown_semantic_name_is_a_clear_error() {
        let bus = Bus::in_process();
        let ctx = ctx_with(&bus, serde_json::json!({"publishes": [{"output": "/o"}]})).await;
        let err = ctx.publish("outptu", 1).await.unwrap_err().to_string();
        assert!(
            err.contains("`outptu`") && err.contains("`output` (/o)"),
            "{err}"
        );
        let err = ctx.try_recv::<i32>("input").unwrap_err().to_string();
        assert!(err.contains("subscribes") && err.contains("none"), "{err}");
    }

    #[tokio::test]
    async fn typed_subscribe_and_latest() {
        let bus = Bus::in_process();
        let ctx = ctx_with(&bus, serde_json::json!({})).await;
        let mut rx = ctx.subscribe::<Twist>("/motor/cmd_vel").await.unwrap();
        assert!(ctx
            .latest::<Twist>("/motor/cmd_vel")
            .await
            .unwrap()
            .is_none());
        for linear in [0.1, 0.2] {
            ctx.publish_to(
                "/motor/cmd_vel",
                &Twist {
                    linear,
                    angular: 0.0,
                },
            )
            .await
            .unwrap();
        }
        assert_eq!(rx.recv().await.unwrap().unwrap().linear, 0.1);
        let latest = ctx
            .latest::<Twist>("/motor/cmd_vel")
            .await
            .unwrap()
            .unwrap();
        assert_eq!(latest.linear, 0.2);
        // Still the latest when nothing newer came.
        assert_eq!(
            ctx.latest::<Twist>("/motor/cmd_vel")
                .await
                .unwrap()
                .unwrap()
                .linear,
            0.2
        );
    }

    #[tokio::test]
    async fn recv_ends_on_shutdown() {
        let (tx, rx) = watch::channel(false);
        let ctx = Context::builder("n")
            .topics(
                serde_json::from_value(serde_json::json!({"subscribes": [{"in": "/i"}]})).unwrap(),
            )
            .shutdown(rx)
            .build()
            .await
            .unwrap();
        let waiter = {
            let ctx = ctx.clone();
            tokio::spawn(async move { ctx.recv::<i32>("in").await })
        };
        tx.send(true).unwrap();
        assert!(waiter.await.unwrap().unwrap().is_none());
        assert!(ctx.is_shutdown());
    }
}
