//! Running one node in a test: [`NodeHarness`] (feature `testing`).
//!
//! The harness starts a node as the node process does, on an in-process bus and a
//! simulated clock, without the transport: its config is decoded by the same code (`topics`
//! laid over the node's defaults, config mistakes located), its context is built the same way.
//! The test then plays the rest of the robot:
//!
//! - **inputs**: [`input`](NodeHarness::input) sends a message on one of the node's
//!   subscribed names now, [`script`](NodeHarness::script) at a simulated time;
//! - **time**: [`advance`](NodeHarness::advance) moves the clock, stopping at every instant a
//!   sleep of the node (or a scripted input) is due, as a real clock would pass them, and lets
//!   the node run after each;
//! - **outputs**: everything the node publishes under its `publishes` names (and under flat
//!   entries) is recorded from before it starts; [`outputs`](NodeHarness::outputs) decodes all
//!   of it, [`take`](NodeHarness::take) what is new, [`next`](NodeHarness::next) waits for the
//!   next one, and [`recorded`](NodeHarness::recorded) gives the envelopes with the simulated
//!   time each arrived at.
//!
//! Nothing sleeps on the wall clock to let the node settle. After every step the harness
//! yields to the runtime until the node has stopped making progress (it no longer publishes,
//! takes messages or goes back to sleep on the clock): the node is then waiting for time or
//! for a message. The wall clock bounds only a wait that fails ([`next`](NodeHarness::next)
//! with nothing coming, 10 s by default), so a broken test fails instead of hanging.
//!
//! That settling is exact when the node's work runs as tasks of the test's own runtime on one
//! thread, which is what `#[tokio::test]` gives by default. Work on other threads (a
//! `spawn_blocking` inference, a device thread) is not seen: wait for its result with
//! [`next`](NodeHarness::next). A node must wait with its context's clock
//! ([`Context::sleep`](crate::Context::sleep), [`Clock::sleep_until`]) for the harness to
//! move its time: a `tokio::time::interval` ticks on the wall clock whatever the harness does.
//!
//! ```
//! use mecha10_core::prelude::*;
//! use mecha10_core::testing::NodeHarness;
//!
//! // The spec's custom node, waiting on its context's clock.
//! #[derive(Debug, Clone, Serialize, Deserialize)]
//! pub struct MyNodeConfig {
//!     pub rate_hz: f32,
//!     pub topics: TopicsConfig,
//! }
//!
//! #[derive(Debug, Node)]
//! #[node(name = "my-custom-node")]
//! pub struct MyCustomNode {
//!     config: MyNodeConfig,
//! }
//!
//! #[async_trait]
//! impl NodeImpl for MyCustomNode {
//!     type Config = MyNodeConfig;
//!
//!     async fn init(config: Self::Config) -> Result<Self> {
//!         Ok(Self { config })
//!     }
//!
//!     async fn run(self, ctx: Context) -> Result<()> {
//!         let period = Duration::from_secs_f64(1.0 / f64::from(self.config.rate_hz));
//!         loop {
//!             ctx.publish("output", json!({"value": 42})).await?;
//!             if let Some(msg) = ctx.try_recv::<serde_json::Value>("input")? {
//!                 ctx.publish("output", json!({"echo": msg})).await?;
//!             }
//!             ctx.sleep(period).await;
//!         }
//!     }
//! }
//!
//! # #[tokio::main(flavor = "current_thread")]
//! # async fn main() -> anyhow::Result<()> {
//! // The `dev` section of configs/nodes/@local/my-custom-node/config.json.
//! let mut node = NodeHarness::<MyCustomNode>::start(json!({
//!     "rate_hz": 10.0,
//!     "topics": {
//!         "publishes": [{"output": "/my-node/output"}],
//!         "subscribes": [{"input": "/some/input"}]
//!     }
//! }))
//! .await?;
//!
//! // It published once as it started, at time 0.
//! assert_eq!(node.take::<serde_json::Value>("output")?, [json!({"value": 42})]);
//!
//! // One second at 10 Hz: ten more, the input echoed at the tick after it arrived.
//! node.script(Duration::from_millis(250), "input", json!("hello"))?;
//! node.advance(Duration::from_secs(1)).await?;
//! let out = node.take::<serde_json::Value>("output")?;
//! assert_eq!(out.len(), 11);
//! assert_eq!(out[2], json!({"value": 42}), "at 300 ms");
//! assert_eq!(out[3], json!({"echo": "hello"}), "then, at 300 ms too, the echo");
//! let at: Vec<_> = node.recorded("output")?.iter().map(|r| r.at.as_millis()).collect();
//! assert_eq!(at[..4], [0, 100, 200, 300]);
//!
//! node.stop().await?;
//! # Ok(())
//! # }
//! ```
//!
//! Errors are the node API's [`Result`]: a test meets the node's own errors
//! (`anyhow`) through the harness, and `?` or `unwrap` are all it does with them.

use std::marker::PhantomData;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context as _};
use mecha10_messaging::{Bus, Envelope, Qos, TopicPath};
use parking_lot::Mutex;
use serde::de::DeserializeOwned;
use serde::Serialize;
use tokio::sync::{watch, Notify};
use tokio::task::JoinHandle;

use crate::clock::Clock;
use crate::config::ResolvedConfig;
use crate::context::Context;
use crate::error::{Error, Result};
use crate::node::{drive_node, node_context, start_node, Node, NodeImpl, NodeLaunch};
use crate::topics::TopicsConfig;
use crate::traffic::{Traffic, TrafficSnapshot};

/// The name the harness publishes inputs under; its recorders skip what it sent itself.
const HARNESS: &str = "test-harness";

/// How long [`NodeHarness::next`] and [`NodeHarness::stop`] wait, in wall time, before they
/// fail, unless [`NodeHarnessBuilder::wall_limit`] says otherwise.
const DEFAULT_WALL_LIMIT: Duration = Duration::from_secs(10);

/// Scheduler rounds without progress after which the node counts as waiting. One round
/// already runs every task that is ready on a current-thread runtime; the margin covers chains
/// of wake-ups that count nothing on the way (a task handing a message to another).
const QUIET_ROUNDS: u32 = 16;

/// Scheduler rounds with progress in every few after which settling gives up: a node that
/// never waits (a busy loop publishing) would otherwise hang the test.
const MAX_ROUNDS: u32 = 1_000_000;

/// Room in a recorder's queue; it is reliable, so a node's reliable publisher waits for it
/// rather than lose a message to a test.
const RECORD_DEPTH: usize = 65_536;

/// One node under test: its bus, its simulated clock, what it published, and its task.
///
/// Made by [`NodeHarness::start`] (a config as JSON) or [`NodeHarness::builder`]; see the
/// [module docs](self) for an example. Dropping it stops the node.
pub struct NodeHarness<N> {
    launch: NodeLaunch,
    stop: watch::Sender<bool>,
    driver: Context,
    topics: TopicsConfig,
    recorders: Vec<Recorder>,
    /// Inputs not yet sent, by time (in the order given at one time).
    script: Vec<Scripted>,
    task: Option<JoinHandle<Result<()>>>,
    /// The node's result once it has ended.
    ended: Option<Result<()>>,
    wall_limit: Duration,
    _node: PhantomData<fn() -> N>,
}

/// A message the node published, as the harness received it.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The simulated time it arrived at, which is when the node published it: the clock moves
    /// only between the node's steps.
    pub at: Duration,
    /// The message.
    pub envelope: Envelope,
}

impl Recorded {
    /// The message decoded as `T`.
    pub fn decode<T: DeserializeOwned>(&self) -> Result<T> {
        self.envelope.decode().with_context(|| {
            format!(
                "the message on {} at {:?} is not a {}",
                self.envelope.topic,
                self.at,
                std::any::type_name::<T>()
            )
        })
    }
}

/// One recorded topic.
struct Recorder {
    /// The semantic names of the node's table that go to it (none for [`record`]ed paths).
    ///
    /// [`record`]: NodeHarnessBuilder::record
    names: Vec<String>,
    topic: TopicPath,
    log: Arc<Log>,
    /// How many of the log's messages [`NodeHarness::take`] and [`NodeHarness::next`] have
    /// handed out.
    taken: usize,
    task: JoinHandle<()>,
}

#[derive(Default)]
struct Log {
    messages: Mutex<Vec<Recorded>>,
    arrived: Notify,
}

impl Log {
    fn len(&self) -> usize {
        self.messages.lock().len()
    }
}

struct Scripted {
    at: Duration,
    topic: TopicPath,
    value: serde_json::Value,
}

/// What moves when the node works; equal twice means nothing happened in between.
#[derive(Debug, PartialEq, Eq)]
struct Progress {
    published: u64,
    received: u64,
    sleeps: u64,
    recorded: usize,
    running: bool,
}

/// Builds a [`NodeHarness`] with more than a config: a config file, a node built by hand,
/// topics to record beyond the node's table.
#[must_use = "a builder does nothing until `start`ed"]
pub struct NodeHarnessBuilder<N> {
    config: serde_json::Value,
    config_source: Option<ResolvedConfig>,
    node: Option<N>,
    record: Vec<String>,
    wall_limit: Duration,
}

impl<N: NodeImpl + Node> NodeHarnessBuilder<N> {
    /// The node's config, as the active environment's section of its file would hold it
    /// (`null`, the default, for none: the node's defaults).
    pub fn config(mut self, config: serde_json::Value) -> Self {
        self.config = config;
        self
    }

    /// The node's config as [`resolve_node_config`](crate::config::resolve_node_config)
    /// found it in a project, so that errors point into the file, as they do when the node
    /// process reads it.
    pub fn config_file(mut self, config: ResolvedConfig) -> Self {
        self.config = config.value();
        self.config_source = Some(config);
        self
    }

    /// Runs `node` instead of one `init` makes from the config (which then gives only the
    /// topics): for a node built in code, such as a motor on a driver of the test's own.
    pub fn node(mut self, node: N) -> Self {
        self.node = Some(node);
        self
    }

    /// Records the topic `path` too, although the node's table does not name it (a topic the
    /// node publishes on by path). Read it by its path: `outputs::<T>("/path")`.
    pub fn record(mut self, path: impl Into<String>) -> Self {
        self.record.push(path.into());
        self
    }

    /// How long a wait for a message or for the node to stop may take in wall time before it
    /// fails; 10 s if not given.
    pub fn wall_limit(mut self, limit: Duration) -> Self {
        self.wall_limit = limit;
        self
    }

    /// Decodes the config, builds the node's context and `init`s the node, as the node
    /// process does, then starts it and lets it run until it waits. A config the node
    /// refuses is the error the node process would report, located in the config.
    pub async fn start(self) -> Result<NodeHarness<N>> {
        let (stop, shutdown) = watch::channel(false);
        let launch = NodeLaunch {
            config: self.config,
            config_source: self.config_source,
            bus: Bus::in_process(),
            clock: Clock::simulated(),
            shutdown,
            traffic: Traffic::default(),
        };
        let (node, ctx) = match self.node {
            Some(node) => (node, node_context::<N>(&launch).await?),
            None => start_node::<N>(&launch).await?,
        };
        let topics = ctx.topics().clone();
        let driver = Context::builder(HARNESS)
            .bus(launch.bus.clone())
            .clock(launch.clock.clone())
            .build()
            .await?;
        // Recording starts before the node runs, so nothing it says at start is missed.
        let mut recorders: Vec<Recorder> = Vec::new();
        let named = topics.publishes.iter().chain(&topics.named);
        let extra = self.record.iter().map(|path| (None, path.as_str()));
        for (name, path) in named
            .map(|(name, path)| (Some(name), path.as_str()))
            .chain(extra)
        {
            let topic = TopicPath::new(path)?;
            match recorders.iter_mut().find(|r| r.topic == topic) {
                Some(recorder) => recorder.names.extend(name.cloned()),
                None => {
                    let recorder = Recorder::start(&launch, topic, name.cloned()).await?;
                    recorders.push(recorder);
                }
            }
        }
        let task = {
            let launch = launch.clone();
            tokio::spawn(async move { drive_node(node, ctx, &launch).await })
        };
        let mut harness = NodeHarness {
            launch,
            stop,
            driver,
            topics,
            recorders,
            script: Vec::new(),
            task: Some(task),
            ended: None,
            wall_limit: self.wall_limit,
            _node: PhantomData,
        };
        harness.settle().await?;
        Ok(harness)
    }
}

impl Recorder {
    async fn start(launch: &NodeLaunch, topic: TopicPath, name: Option<String>) -> Result<Self> {
        let subscription = launch
            .bus
            .subscribe_as(topic.clone(), Qos::reliable().depth(RECORD_DEPTH), HARNESS)
            .await?;
        let log = Arc::new(Log::default());
        let task = {
            let log = log.clone();
            let clock = launch.clock.clone();
            tokio::spawn(async move {
                while let Some(envelope) = subscription.recv().await {
                    if &*envelope.publisher == HARNESS {
                        continue;
                    }
                    let at = clock.now();
                    log.messages.lock().push(Recorded { at, envelope });
                    log.arrived.notify_waiters();
                }
            })
        };
        Ok(Recorder {
            names: name.into_iter().collect(),
            topic,
            log,
            taken: 0,
            task,
        })
    }

    fn describe(&self) -> String {
        match self.names.as_slice() {
            [] => self.topic.to_string(),
            names => format!("`{}` ({})", names.join("`, `"), self.topic),
        }
    }
}

impl<N: NodeImpl + Node> NodeHarness<N> {
    /// Starts node type `N` on `config`, the JSON of its config's active section (`null` for
    /// none), decoded as the node process decodes it. See [`NodeHarness::builder`] for more.
    pub async fn start(config: serde_json::Value) -> Result<Self> {
        Self::builder().config(config).start().await
    }

    /// A builder, for a config file, a node built by hand or topics to record.
    pub fn builder() -> NodeHarnessBuilder<N> {
        NodeHarnessBuilder {
            config: serde_json::Value::Null,
            config_source: None,
            node: None,
            record: Vec::new(),
            wall_limit: DEFAULT_WALL_LIMIT,
        }
    }

    /// The node's simulated time.
    pub fn now(&self) -> Duration {
        self.launch.clock.now()
    }

    /// The node's clock; moving it by hand skips the steps [`advance`](Self::advance) stops
    /// at, as a simulator that jumps does.
    pub fn clock(&self) -> &Clock {
        &self.launch.clock
    }

    /// The bus the node is on, for a test that talks to it beyond its table.
    pub fn bus(&self) -> &Bus {
        &self.launch.bus
    }

    /// The node's topic table, as its context has it.
    pub fn topics(&self) -> &TopicsConfig {
        &self.topics
    }

    /// What the node's code has published and taken so far.
    pub fn traffic(&self) -> Option<TrafficSnapshot> {
        self.launch.traffic.snapshot()
    }

    /// Whether the node is still running (its `run` has not returned).
    pub fn is_running(&self) -> bool {
        self.ended.is_none() && self.task.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Sends `value` to the node now, on the topic its subscribed name `name` comes from
    /// (`subscribes`, then flat entries; a name starting with `/` is a topic path), and lets
    /// the node take it.
    pub async fn input<T: Serialize + ?Sized>(&mut self, name: &str, value: &T) -> Result<()> {
        let topic = self.input_topic(name)?;
        self.driver.publish_on(&topic, value).await?;
        self.settle().await
    }

    /// Schedules `value` to be sent on `name` (as [`input`](Self::input)) when the clock
    /// reaches `at`; [`advance`](Self::advance) sends it then. An input scheduled for now or
    /// earlier goes out at the start of the next `advance`.
    pub fn script<T: Serialize>(&mut self, at: Duration, name: &str, value: T) -> Result<()> {
        let topic = self.input_topic(name)?;
        let value = serde_json::to_value(value)?;
        let index = self.script.partition_point(|s| s.at <= at);
        self.script.insert(index, Scripted { at, topic, value });
        Ok(())
    }

    /// Moves the clock forward by `by`. On the way it stops at every instant the node sleeps
    /// until and at every scripted input, in time order, and lets the node run after each,
    /// so a node ticking at 10 Hz ticks ten times in a second, as on a real clock.
    pub async fn advance(&mut self, by: Duration) -> Result<()> {
        let until = self.now() + by;
        self.advance_to(until).await
    }

    /// [`advance`](Self::advance) to the simulated time `until` (nothing when it has passed).
    pub async fn advance_to(&mut self, until: Duration) -> Result<()> {
        self.send_due().await?;
        self.settle().await?;
        loop {
            let input = self.script.first().map(|s| s.at);
            let wake = self.launch.clock.next_wake();
            let Some(next) = [input, wake].into_iter().flatten().min() else {
                break;
            };
            if next > until {
                break;
            }
            self.launch.clock.advance_to(next);
            self.send_due().await?;
            self.settle().await?;
        }
        self.launch.clock.advance_to(until);
        self.settle().await
    }

    /// Lets the node run until it waits for time or for a message (see the
    /// [module docs](self)); an error when the node has failed, or never waits.
    pub async fn settle(&mut self) -> Result<()> {
        let mut last = self.progress();
        let mut quiet = 0;
        let mut rounds = 0;
        while quiet < QUIET_ROUNDS {
            tokio::task::yield_now().await;
            let now = self.progress();
            if now == last {
                quiet += 1;
            } else {
                quiet = 0;
                last = now;
            }
            rounds += 1;
            if rounds == MAX_ROUNDS {
                bail!(
                    "node `{}` never waited: it kept working for {MAX_ROUNDS} scheduler rounds at \
                     {:?} without sleeping on its clock or waiting for a message",
                    N::NAME,
                    self.now()
                );
            }
        }
        self.reap().await;
        match &self.ended {
            Some(Err(e)) => Err(anyhow!("node `{}` failed: {e:#}", N::NAME)),
            _ => Ok(()),
        }
    }

    /// Every message the node has published under `name` so far (a `publishes` or flat
    /// name, or a recorded topic path), decoded as `T`.
    pub fn outputs<T: DeserializeOwned>(&self, name: &str) -> Result<Vec<T>> {
        let recorder = &self.recorders[self.recorder(name)?];
        let messages = recorder.log.messages.lock();
        messages.iter().map(Recorded::decode).collect()
    }

    /// The messages under `name` that neither `take` nor [`next`](Self::next) has handed out
    /// yet, decoded as `T`: what the node said since the test last looked.
    pub fn take<T: DeserializeOwned>(&mut self, name: &str) -> Result<Vec<T>> {
        let index = self.recorder(name)?;
        let recorder = &mut self.recorders[index];
        let messages = recorder.log.messages.lock();
        let new = messages[recorder.taken..]
            .iter()
            .map(Recorded::decode)
            .collect();
        recorder.taken = messages.len();
        new
    }

    /// Every message published under `name` so far, with the simulated time of each.
    pub fn recorded(&self, name: &str) -> Result<Vec<Recorded>> {
        let recorder = &self.recorders[self.recorder(name)?];
        let messages = recorder.log.messages.lock();
        Ok(messages.clone())
    }

    /// The next message under `name` that [`take`](Self::take) has not handed out, decoded as
    /// `T`; when there is none, lets the node run and waits for one. The clock does not
    /// move: a node that answers only later in simulated time needs an
    /// [`advance`](Self::advance) first. Fails after the wall limit (10 s by default), or
    /// when the node ends without one.
    pub async fn next<T: DeserializeOwned>(&mut self, name: &str) -> Result<T> {
        self.next_where(name, |_: &T| true).await
    }

    /// The next message under `name` for which `wanted` holds, as [`next`](Self::next);
    /// the ones before it are taken too.
    pub async fn next_where<T: DeserializeOwned>(
        &mut self,
        name: &str,
        wanted: impl Fn(&T) -> bool,
    ) -> Result<T> {
        let index = self.recorder(name)?;
        let deadline = Instant::now() + self.wall_limit;
        let mut settled = false;
        loop {
            let log = self.recorders[index].log.clone();
            let arrived = log.arrived.notified();
            while let Some(message) = self.untaken(index) {
                self.recorders[index].taken += 1;
                let value = message.decode::<T>()?;
                if wanted(&value) {
                    return Ok(value);
                }
            }
            if !settled {
                self.settle().await?;
                settled = true;
                continue;
            }
            if !self.is_running() {
                bail!(
                    "node `{}` ended without publishing the message waited for on {}",
                    N::NAME,
                    self.recorders[index].describe()
                );
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if tokio::time::timeout(left, arrived).await.is_err() {
                let waits = match self.launch.clock.next_wake() {
                    Some(at) => format!("; it sleeps until {at:?}: `advance` the clock"),
                    None => String::new(),
                };
                bail!(
                    "node `{}` published nothing wanted on {} within {:?} of wall time at \
                     simulated {:?}{waits}",
                    N::NAME,
                    self.recorders[index].describe(),
                    self.wall_limit,
                    self.now()
                );
            }
            settled = false;
        }
    }

    /// Asks the node to stop, as the supervisor does, and returns how its `run` ended.
    pub async fn stop(mut self) -> Result<()> {
        let _ = self.stop.send(true);
        if let Some(task) = self.task.take() {
            let joined = tokio::time::timeout(self.wall_limit, task)
                .await
                .map_err(|_| {
                    anyhow!(
                        "node `{}` did not stop within {:?} of wall time after it was asked to",
                        N::NAME,
                        self.wall_limit
                    )
                })?;
            self.ended = Some(flatten(joined));
        }
        self.ended.take().unwrap_or(Ok(()))
    }

    fn untaken(&self, index: usize) -> Option<Recorded> {
        let recorder = &self.recorders[index];
        recorder.log.messages.lock().get(recorder.taken).cloned()
    }

    /// Sends the scripted inputs that are due.
    async fn send_due(&mut self) -> Result<()> {
        let now = self.now();
        let due = self.script.partition_point(|s| s.at <= now);
        for input in self.script.drain(..due).collect::<Vec<_>>() {
            self.driver.publish_on(&input.topic, &input.value).await?;
        }
        Ok(())
    }

    /// Takes the node's result if its task has ended.
    async fn reap(&mut self) {
        if self.task.as_ref().is_some_and(JoinHandle::is_finished) {
            if let Some(task) = self.task.take() {
                self.ended = Some(flatten(task.await));
            }
        }
    }

    fn progress(&self) -> Progress {
        let traffic = self.launch.traffic.snapshot();
        Progress {
            published: traffic.as_ref().map_or(0, |t| t.published),
            received: traffic.as_ref().map_or(0, |t| t.received),
            sleeps: self.launch.clock.sleeps_started(),
            recorded: self.recorders.iter().map(|r| r.log.len()).sum(),
            running: self.task.as_ref().is_some_and(|t| !t.is_finished()),
        }
    }

    fn input_topic(&self, name: &str) -> Result<TopicPath> {
        if name.starts_with('/') {
            return Ok(TopicPath::new(name)?);
        }
        self.topics.subscribe_path(name).cloned().ok_or_else(|| {
            Error::UnknownTopicName {
                node: N::NAME.to_string(),
                name: name.to_string(),
                direction: "subscribes",
                configured: TopicsConfig::names(&self.topics.subscribes),
            }
            .into()
        })
    }

    fn recorder(&self, name: &str) -> Result<usize> {
        let by_name = self
            .recorders
            .iter()
            .position(|r| r.names.iter().any(|n| n == name));
        let by_path = || self.recorders.iter().position(|r| r.topic.as_str() == name);
        by_name.or_else(by_path).ok_or_else(|| {
            let recorded: Vec<String> = self.recorders.iter().map(Recorder::describe).collect();
            anyhow!(
                "node `{}` has no output `{name}`; recorded: {} (record another topic with \
                 `NodeHarness::builder().record(\"/path\")`)",
                N::NAME,
                if recorded.is_empty() {
                    "none".to_string()
                } else {
                    recorded.join(", ")
                }
            )
        })
    }
}

impl<N> Drop for NodeHarness<N> {
    fn drop(&mut self) {
        let _ = self.stop.send(true);
        if let Some(task) = &self.task {
            task.abort();
        }
        for recorder in &self.recorders {
            recorder.task.abort();
        }
    }
}

impl<N: Node> std::fmt::Debug for NodeHarness<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeHarness")
            .field("node", &N::NAME)
            .field("now", &self.launch.clock.now())
            .field("topics", &self.topics)
            .finish_non_exhaustive()
    }
}

fn flatten(joined: std::result::Result<Result<()>, tokio::task::JoinError>) -> Result<()> {
    match joined {
        Ok(result) => result,
        Err(e) if e.is_panic() => Err(anyhow!("the node panicked: {e}")),
        Err(e) => Err(anyhow!("the node's task was cancelled: {e}")),
    }
}

#[cfg(test)]
mod tests;
