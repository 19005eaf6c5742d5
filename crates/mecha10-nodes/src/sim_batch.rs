//! The simulator with a behavior tree in one process: batches as fast as the machine allows
//! ([`run_batch`], `mecha10 sim run --headless`) and live runs in real time ([`run_live`],
//! `mecha10 sim run`).
//!
//! A batch runs the world, the bridge and the tree on one in-process bus and one simulated
//! clock, advanced one physics step at a time; the tree is ticked at `tick_rate_hz` in
//! lockstep with the world, exactly as the behavior executor would tick it against the
//! bridge in real time, so a batch predicts a live run without waiting for it.
//!
//! ```
//! use mecha10_nodes::behavior_executor::OnFinish;
//! use mecha10_nodes::sim_batch::{load_behavior, run_batch, BatchOptions};
//! use mecha10_nodes::simulation_bridge::SimulationSetup;
//!
//! # #[tokio::main(flavor = "current_thread")]
//! # async fn main() -> anyhow::Result<()> {
//! let text = r#"{"name": "forward", "root": {"type": "node", "node": "move",
//!     "config": {"linear": 0.5, "duration_secs": 2.0}}}"#;
//! let tree = mecha10_nodes::sim_batch::behavior_loader(".").load_tree_from_str("forward.json", text)?;
//! let options = BatchOptions { duration_secs: 4.0, on_finish: OnFinish::Stop, ..BatchOptions::default() };
//! let run = run_batch(&SimulationSetup::builtin()?, tree, &options).await?;
//! assert!((run.report.final_pose.x - 1.0).abs() < 0.1, "{:?}", run.report.final_pose);
//! assert_eq!(run.behavior_ticks, 21); // 0 s to 2 s at 10 Hz; then the tree has finished
//! assert_eq!(run.completions.success, 1);
//! # let _ = load_behavior;
//! # Ok(())
//! # }
//! ```

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mecha10_behavior_runtime::{
    register_builtin_actions, BehaviorLoader, BehaviorTree, Completions, NodeRegistry,
};
use mecha10_core::bounded::{ranges, Range};
use mecha10_core::config::{decode_node_config, resolve_node_config, Environment, NodeRef};
use mecha10_core::messaging::{
    wall_clock_ns, Bus, Encoding, Envelope, Payload, Publisher, QueueOptions, Subscription,
    TopicPath, TopicPattern,
};
use mecha10_core::{Clock, Context, Node, NodeImpl, NodeStatus, TopicsConfig};
use mecha10_jsonc::Document;
use mecha10_sim::{Recorder, Report, World};
use serde_json::Value;

use crate::behavior_executor::{BehaviorExecutor, BehaviorExecutorConfig, OnFinish};
use crate::simulation_bridge::{Bridge, SimulationBridge, SimulationBridgeConfig, SimulationSetup};

/// The executor's tick rate when its config does not say, Hz.
pub const DEFAULT_TICK_RATE_HZ: f64 = 10.0;

/// How fast a batch runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// As fast as the machine allows.
    Max,
    /// This many simulated seconds per wall-clock second (1 = real time).
    Factor(f64),
}

/// What a batch runs.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchOptions {
    /// Simulated seconds to run.
    pub duration_secs: f64,
    /// How fast.
    pub speed: Speed,
    /// Noise seed of the world (and of `wander` nodes, through [`load_behavior`]); `None`
    /// keeps the settings' seed.
    pub seed: Option<u64>,
    /// Behavior-tree ticks per simulated second.
    pub tick_rate_hz: f64,
    /// Whether to render the camera (and publish `/camera/rgb`) when it falls due.
    pub camera: bool,
    /// The bridge's safety stop, simulated seconds without a command.
    pub command_timeout_secs: f64,
    /// What happens when the tree's root finishes, as in the behavior executor: restart it
    /// on the next tick (the default) or stop ticking.
    pub on_finish: OnFinish,
}

impl Default for BatchOptions {
    fn default() -> Self {
        BatchOptions {
            duration_secs: 60.0,
            speed: Speed::Max,
            seed: None,
            tick_rate_hz: DEFAULT_TICK_RATE_HZ,
            camera: true,
            command_timeout_secs: SimulationBridgeConfig::default().command_timeout_secs.get(),
            on_finish: OnFinish::default(),
        }
    }
}

/// A message fed into a batch at a simulated time: a recorded command, for a re-simulation
/// (`mecha10 sim run --inputs`).
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// When it is published: simulated ns from the start of the run. It goes out in the first
    /// physics step that starts at or after this time, before the bridge takes its commands.
    pub at_ns: u64,
    /// The topic it is published on.
    pub topic: TopicPath,
    /// How its payload is encoded.
    pub encoding: Encoding,
    /// The payload, byte for byte.
    pub payload: Vec<u8>,
}

/// The topics a re-simulation feeds: the simulation bridge's inputs, its drive command and
/// its e-stop (`/cmd_vel`, `/teleop/estop`).
pub fn command_topics() -> Vec<TopicPath> {
    let topics = SimulationBridge::default_topics();
    ["cmd_vel", "estop"]
        .into_iter()
        .filter_map(|semantic| topics.subscribe_path(semantic).cloned())
        .collect()
}

/// Something that sees every message a simulation's bus carries (`sim run --record`).
pub trait Tap: Send {
    /// One message. `time_ns` is ns since the UNIX epoch: the envelope's own publish time in
    /// a live run; in a batch, the batch's wall-clock start plus the simulated time it was
    /// published at, so that a batch's recording has the simulated clock's spacing.
    fn message(&mut self, envelope: &Envelope, time_ns: u64) -> anyhow::Result<()>;
}

/// The queue of a [`Tap`]'s subscription: a batch drains it twice a physics step, a live
/// run as the messages come.
const TAP_QUEUE: usize = 1 << 14;

async fn tap_subscription(bus: &Bus) -> anyhow::Result<Subscription> {
    let all = TopicPattern::new("/**").map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(bus
        .subscribe(
            all,
            QueueOptions {
                capacity: TAP_QUEUE,
            },
        )
        .await?)
}

/// A batch's tap and its subscription, drained in step with the simulated clock.
struct BatchTap<'a> {
    tap: &'a mut dyn Tap,
    sub: Subscription,
    /// The wall clock at the start of the batch, ns since the UNIX epoch.
    base_ns: u64,
}

impl BatchTap<'_> {
    /// Hands every waiting message to the tap as published at simulated time `sim_ns`.
    fn drain(&mut self, sim_ns: u64) -> anyhow::Result<()> {
        while let Some(envelope) = self.sub.try_recv() {
            self.tap.message(&envelope, self.base_ns + sim_ns)?;
        }
        Ok(())
    }
}

/// A finished batch.
pub struct BatchRun {
    /// The simulator's summary.
    pub report: Report,
    /// The behavior's name; `None` for a re-simulation, which runs no tree.
    pub behavior: Option<String>,
    /// Recorded commands fed in ([`run_batch_with`]'s `inputs` up to the end of the run).
    pub inputs_fed: u64,
    /// Times the tree was ticked.
    pub behavior_ticks: u64,
    /// The tree's last status (`success` or `failure` once it has finished).
    pub behavior_status: Option<NodeStatus>,
    /// How often the root finished, successes and failures apart.
    pub completions: Completions,
    /// What was done when it finished.
    pub on_finish: OnFinish,
    /// The tick rate used, Hz.
    pub tick_rate_hz: f64,
    world: World,
    recorder: Recorder,
}

impl std::fmt::Debug for BatchRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BatchRun")
            .field("report", &self.report)
            .field("behavior_ticks", &self.behavior_ticks)
            .finish()
    }
}

impl BatchRun {
    /// The report as `mecha10 sim run --headless` prints it: the simulator's [`Report`]
    /// (`ticks` counts physics steps) plus `behavior` (null for a re-simulation),
    /// `inputs_fed`, `behavior_ticks`,
    /// `behavior_status`, `completions` (`{"success": N, "failure": N}`), `on_finish` and
    /// `tick_rate_hz`.
    pub fn report_json(&self) -> Value {
        let mut value = serde_json::to_value(&self.report).unwrap_or(Value::Null);
        if let Value::Object(map) = &mut value {
            map.insert("behavior".into(), Value::from(self.behavior.clone()));
            map.insert("inputs_fed".into(), Value::from(self.inputs_fed));
            map.insert("behavior_ticks".into(), Value::from(self.behavior_ticks));
            map.insert(
                "behavior_status".into(),
                serde_json::to_value(self.behavior_status).unwrap_or(Value::Null),
            );
            map.insert(
                "completions".into(),
                serde_json::to_value(self.completions).unwrap_or(Value::Null),
            );
            map.insert("on_finish".into(), Value::from(self.on_finish.to_string()));
            map.insert("tick_rate_hz".into(), Value::from(self.tick_rate_hz));
        }
        value
    }

    /// The run as the pictures draw it: path, start, end, collisions and facts.
    pub fn trace(&self) -> mecha10_sim::Trace {
        self.recorder.trace(&self.world)
    }

    /// The environment as this run's seed made it (objects moved by its `randomize`).
    pub fn environment(&self) -> &mecha10_sim::Environment {
        self.world.environment()
    }

    /// Writes the trajectory figure (arena, path, marks, axes, legend) as a PNG.
    pub fn write_trajectory_png(&self, path: &Path) -> anyhow::Result<()> {
        Ok(self.recorder.write_trajectory_png(&self.world, path)?)
    }
}

/// What a simulation takes over from the behavior executor's config.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutorSettings {
    /// `tick_rate_hz`.
    pub tick_rate_hz: f64,
    /// `behaviors_dir`, relative to the project root.
    pub behaviors_dir: PathBuf,
    /// `on_finish`.
    pub on_finish: OnFinish,
    /// `behavior_name`; `None` without a config file.
    pub behavior_name: Option<String>,
}

/// The behavior executor's `tick_rate_hz`, `behaviors_dir` (relative to `root`),
/// `on_finish` and `behavior_name` from `configs/nodes/@mecha10/behavior-executor/config.json`,
/// read by the executor's own rules (a mistake is the error the node would give, located in
/// the file), or 10 Hz, `behaviors`, `restart` and no behavior without a file.
///
/// Every environment's section is read, so that `sim run` rejects what `dev` and `build`
/// reject: a section without its `behavior_name` is an error at that section, whichever
/// environment runs.
pub fn executor_settings(
    root: &Path,
    environment: Environment,
) -> anyhow::Result<ExecutorSettings> {
    let node = NodeRef::parse("@mecha10/behavior-executor").map_err(anyhow::Error::msg)?;
    let mut active = ExecutorSettings {
        tick_rate_hz: DEFAULT_TICK_RATE_HZ,
        behaviors_dir: PathBuf::from("behaviors"),
        on_finish: OnFinish::default(),
        behavior_name: None,
    };
    for env in Environment::ALL {
        if let Some(file) = resolve_node_config(root, &node, env)? {
            let config: BehaviorExecutorConfig = decode_node_config(&node.name, Some(&file))?;
            if env == environment {
                active = ExecutorSettings {
                    tick_rate_hz: config.tick_rate_hz.get(),
                    behaviors_dir: config.behaviors_dir,
                    on_finish: config.on_finish,
                    behavior_name: Some(config.behavior_name),
                };
            }
        }
    }
    Ok(active)
}

/// `value` if it lies in `range`, else an error naming `what`.
fn in_range(what: &str, range: &Range, value: f64) -> anyhow::Result<f64> {
    range
        .check(value)
        .map_err(|why| anyhow::anyhow!("{what}: {why}"))
}

/// A loader with the built-in actions, looking for behaviors in `dir`.
pub fn behavior_loader(dir: impl Into<PathBuf>) -> BehaviorLoader {
    behavior_loader_with(dir, no_project_actions)
}

/// A loader with the built-in actions and those that `actions` registers (a project's, in
/// the node host), looking for behaviors in `dir`.
pub fn behavior_loader_with(dir: impl Into<PathBuf>, actions: RegisterActions) -> BehaviorLoader {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    actions(&mut registry);
    BehaviorLoader::new(registry).behaviors_dir(dir)
}

/// A function that registers actions beside the built-in ones: the node host's
/// `register_project_actions`, which calls each of the project's `register_custom_behaviors`.
pub type RegisterActions = fn(&mut NodeRegistry);

/// Registers nothing: the built-in actions only.
pub fn no_project_actions(_: &mut NodeRegistry) {}

/// Loads the behavior `name` from `dir`, with the built-in actions and those that `actions`
/// registers. With a `seed`, every `wander` whose config has no `seed` of its own gets one
/// derived from it, so that a seeded batch is repeatable (a `wander` otherwise seeds itself
/// at random).
pub fn load_behavior(
    dir: &Path,
    name: &str,
    seed: Option<u64>,
    actions: RegisterActions,
) -> anyhow::Result<BehaviorTree> {
    let loader = behavior_loader_with(dir, actions);
    // Loading the file as it is first reports its mistakes where they are in it.
    let tree = loader.load_tree_by_name(name)?;
    let Some(seed) = seed else {
        return Ok(tree);
    };
    let path = loader.behavior_path(name);
    let mut value = Document::read(&path)?.into_value();
    let mut index = 0;
    if !seed_wanders(&mut value, seed, &mut index) {
        return Ok(tree);
    }
    let text = serde_json::to_string_pretty(&value)?;
    Ok(loader.load_tree_from_str(&path.display().to_string(), &text)?)
}

/// Gives each `wander` without a seed one; whether any was given.
fn seed_wanders(value: &mut Value, seed: u64, index: &mut u64) -> bool {
    let mut changed = false;
    match value {
        Value::Object(map) => {
            let is_wander = map.get("type").and_then(Value::as_str) == Some("node")
                && map.get("node").and_then(Value::as_str) == Some("wander");
            if is_wander {
                if let Some(Value::Object(config)) = map.get_mut("config") {
                    if !config.contains_key("seed") {
                        let derived = seed
                            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                            .wrapping_add(*index);
                        config.insert("seed".into(), Value::from(derived));
                        changed = true;
                    }
                }
                *index += 1;
            }
            for child in map.values_mut() {
                changed |= seed_wanders(child, seed, index);
            }
        }
        Value::Array(items) => {
            for item in items {
                changed |= seed_wanders(item, seed, index);
            }
        }
        _ => {}
    }
    changed
}

/// Runs `tree` against the simulation for `options.duration_secs` simulated seconds.
///
/// Each physics step: if a behavior tick is due (every `1 / tick_rate_hz` s, from 0), the
/// tree is ticked and publishes its commands; the bridge takes the latest command, steps the
/// world and publishes the sensors that fell due; the clock moves one step on. When the
/// tree returns `success` or `failure` the run is counted and, as in the executor,
/// `on_finish: restart` restarts it on its next tick; with `stop` it is not ticked again
/// and the bridge's safety stop halts the rover.
pub async fn run_batch(
    setup: &SimulationSetup,
    tree: BehaviorTree,
    options: &BatchOptions,
) -> anyhow::Result<BatchRun> {
    run_batch_with(setup, Some(tree), options, &[], None).await
}

/// [`run_batch`] with what a re-simulation and a recording need:
///
/// - `inputs`, sorted by time, are published each in the first step that starts at or after
///   its time, where the tree's commands would be (a re-simulation runs no `tree`). The same
///   seed and the same inputs give the same trajectory, bit for bit
///   ([`Report::trajectory_hash`]); a batch recorded with its tap and fed its own commands
///   back drives the path it drove.
/// - `tap` sees every message on the batch's bus, stamped with the simulated time it was
///   published at: the start's readings and each step's commands at the step's start, the
///   readings a step publishes at its end.
pub async fn run_batch_with(
    setup: &SimulationSetup,
    mut tree: Option<BehaviorTree>,
    options: &BatchOptions,
    inputs: &[Input],
    tap: Option<&mut dyn Tap>,
) -> anyhow::Result<BatchRun> {
    in_range("the duration", &ranges::INTERVAL, options.duration_secs)?;
    in_range("the tick rate", &ranges::RATE, options.tick_rate_hz)?;
    in_range(
        "the command timeout",
        &ranges::DURATION,
        options.command_timeout_secs,
    )?;
    if let Speed::Factor(f) = options.speed {
        in_range("the speed", &ranges::SPEED, f)?;
        anyhow::ensure!(f > 0.0, "the speed: 0 is written `max`");
    }
    anyhow::ensure!(
        inputs.windows(2).all(|w| w[0].at_ns <= w[1].at_ns),
        "the inputs are not in time order"
    );
    let clock = Clock::simulated();
    let bus = Bus::in_process();
    let mut tap = match tap {
        Some(tap) => Some(BatchTap {
            tap,
            sub: tap_subscription(&bus).await?,
            base_ns: wall_clock_ns(),
        }),
        None => None,
    };
    let mut feed = Feed::new(&bus, inputs).await?;
    let (bridge_ctx, ctx) = contexts(bus, &clock, SimulationBridge::default_topics()).await?;
    let world = setup.world(options.seed)?;
    let physics_hz = world.config().physics_hz;
    let mut bridge = Bridge::new(
        &bridge_ctx,
        world,
        options.camera,
        options.command_timeout_secs,
    )
    .await?;
    bridge.publish_all().await?;
    let mut recorder = Recorder::new(bridge.world());
    let steps = (options.duration_secs * physics_hz).round() as u64;
    let step_ns = |k: u64| (k as f64 * 1e9 / physics_hz).round() as u64;
    let tick_ns = 1e9 / options.tick_rate_hz;
    let mut next_tick = 0u64;
    let mut ticks = 0u64;
    let mut status = None;
    let mut completions = Completions::default();
    let mut stopped = false;
    // The runner, not the simulation, looks at the wall clock: to report how long the run
    // took and, at a finite speed, to pace it.
    let started = Instant::now();
    for k in 0..steps {
        let now = step_ns(k);
        feed.publish_due(now).await?;
        if let Some(tree) = tree.as_mut() {
            if !stopped && now >= step_due(next_tick, tick_ns) {
                if status.is_some_and(NodeStatus::is_done) {
                    tree.restart();
                }
                let done = tree.tick(&ctx).await?;
                completions.record(done);
                stopped = done.is_done() && options.on_finish == OnFinish::Stop;
                status = Some(done);
                ticks += 1;
                next_tick += 1;
            }
        }
        if let Some(tap) = tap.as_mut() {
            tap.drain(now)?;
        }
        bridge.step().await?;
        recorder.record(bridge.world());
        if let Some(tap) = tap.as_mut() {
            tap.drain(step_ns(k + 1))?;
        }
        clock.advance_to(Duration::from_nanos(step_ns(k + 1)));
        if let Speed::Factor(factor) = options.speed {
            let due = started + Duration::from_secs_f64(step_ns(k + 1) as f64 / 1e9 / factor);
            tokio::time::sleep_until(due.into()).await;
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let world = bridge.into_world();
    Ok(BatchRun {
        report: recorder.report(&world, wall),
        behavior: tree.as_ref().map(|t| t.name().to_owned()),
        inputs_fed: feed.fed,
        behavior_ticks: ticks,
        behavior_status: status,
        completions,
        on_finish: options.on_finish,
        tick_rate_hz: options.tick_rate_hz,
        world,
        recorder,
    })
}

/// A re-simulation's inputs, published as the simulated clock reaches them, each topic by
/// one publisher.
struct Feed<'a> {
    inputs: &'a [Input],
    publishers: Vec<(TopicPath, Publisher)>,
    next: usize,
    fed: u64,
}

impl<'a> Feed<'a> {
    async fn new(bus: &Bus, inputs: &'a [Input]) -> anyhow::Result<Feed<'a>> {
        let mut publishers: Vec<(TopicPath, Publisher)> = Vec::new();
        for input in inputs {
            if !publishers.iter().any(|(topic, _)| *topic == input.topic) {
                let publisher = bus
                    .publisher_with(
                        &input.topic,
                        "mecha10-resim",
                        mecha10_core::default_qos(&input.topic),
                    )
                    .await?;
                publishers.push((input.topic.clone(), publisher));
            }
        }
        Ok(Feed {
            inputs,
            publishers,
            next: 0,
            fed: 0,
        })
    }

    /// Publishes every input whose time has come by `now_ns`.
    async fn publish_due(&mut self, now_ns: u64) -> anyhow::Result<()> {
        while let Some(input) = self.inputs.get(self.next).filter(|i| i.at_ns <= now_ns) {
            let publisher = self
                .publishers
                .iter()
                .find(|(topic, _)| *topic == input.topic)
                .map(|(_, p)| p)
                .ok_or_else(|| anyhow::anyhow!("no publisher for {}", input.topic))?;
            publisher
                .publish(input.encoding, Payload::from(input.payload.clone()))
                .await?;
            self.next += 1;
            self.fed += 1;
        }
        Ok(())
    }
}

/// The bridge's context, with the topics `bridge`, and the tree's, with the behavior
/// executor's default topics: the two nodes' tables, as `mecha10 dev` would give them, on one
/// bus and one clock.
async fn contexts(
    bus: Bus,
    clock: &Clock,
    bridge: TopicsConfig,
) -> anyhow::Result<(Context, Context)> {
    let bridge_ctx = Context::builder(SimulationBridge::NAME)
        .bus(bus.clone())
        .clock(clock.clone())
        .topics(bridge)
        .build()
        .await?;
    let behavior_ctx = Context::builder_for::<BehaviorExecutor>()
        .bus(bus)
        .clock(clock.clone())
        .build()
        .await?;
    Ok((bridge_ctx, behavior_ctx))
}

/// When behavior tick `n` falls due, ns.
fn step_due(n: u64, tick_ns: f64) -> u64 {
    (n as f64 * tick_ns).round() as u64
}

/// Runs the simulation bridge and, when given, `tree` at `tick_rate_hz`, on one in-process
/// bus and the wall clock, for `duration` or until Ctrl-C. A finished tree restarts or
/// stops as `on_finish` says. A `tap` sees every message the bus carries, at its publish
/// time.
pub async fn run_live(
    setup: SimulationSetup,
    bridge_config: SimulationBridgeConfig,
    tree: Option<BehaviorTree>,
    tick_rate_hz: f64,
    on_finish: OnFinish,
    duration: Option<Duration>,
    tap: Option<&mut dyn Tap>,
) -> anyhow::Result<()> {
    in_range("the tick rate", &ranges::RATE, tick_rate_hz)?;
    let clock = Clock::wall();
    // Laid over the defaults as the node process lays a config's `topics`, so that a table
    // naming only what it moves still has every input and output (the e-stop among them).
    let bridge_topics = bridge_config
        .topics
        .clone()
        .with_defaults(&SimulationBridge::default_topics());
    let bus = Bus::in_process();
    let tapped = match tap {
        Some(tap) => Some((tap, tap_subscription(&bus).await?)),
        None => None,
    };
    let (bridge_ctx, behavior_ctx) = contexts(bus, &clock, bridge_topics).await?;
    let bridge = SimulationBridge::with_setup(bridge_config, setup)?;
    let record = async move {
        let Some((tap, sub)) = tapped else {
            return std::future::pending::<anyhow::Result<()>>().await;
        };
        while let Some(envelope) = sub.recv().await {
            tap.message(&envelope, envelope.timestamp_ns)?;
        }
        Ok(())
    };
    let behavior = async move {
        let Some(mut tree) = tree else {
            return std::future::pending::<anyhow::Result<()>>().await;
        };
        let period = Duration::from_secs_f64(1.0 / tick_rate_hz);
        let mut next = clock.now();
        let mut completions = Completions::default();
        loop {
            let status = tree.tick(&behavior_ctx).await?;
            if status.is_done() {
                completions.record(status);
                tracing::info!(
                    "behavior `{}` finished: {status} (run {}); {}",
                    tree.name(),
                    completions.total(),
                    match on_finish {
                        OnFinish::Restart => "restarting",
                        OnFinish::Stop => "on_finish is `stop`",
                    }
                );
                if on_finish == OnFinish::Stop {
                    return std::future::pending().await;
                }
                tree.restart();
            }
            next += period;
            clock.sleep_until(next).await;
        }
    };
    let stop = async {
        match duration {
            Some(d) => tokio::time::sleep(d).await,
            None => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    };
    tokio::select! {
        result = bridge.run(bridge_ctx) => result,
        result = behavior => result,
        result = record => result,
        () = stop => Ok(()),
    }
}
