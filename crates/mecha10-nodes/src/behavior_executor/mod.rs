//! `@mecha10/behavior-executor`: loads `<behaviors_dir>/<behavior_name>.json` and ticks it
//! `tick_rate_hz` times a second on the context's clock.
//!
//! - Publishes a [`BehaviorStatus`] on `status` (default `/behavior/status`) after every
//!   batch of ticks (every tick up to 10 Hz, every `ceil(rate / 10)` ticks above) and on
//!   every change of state.
//! - Obeys [`BehaviorControl`] commands on `control` (default `/behavior/control`).
//! - The tree's `move`, `wander` and `stop` command `/motor/cmd_vel`, or the topic of a
//!   `cmd_vel` entry in `topics.publishes`
//!   ([`command_topic`](mecha10_behavior_runtime::command_topic)).
//! - Reloads the tree when one of its files changes (polled every 0.5 s of wall time), at a
//!   tick boundary; an invalid new file keeps the old tree running, with the error in the
//!   log and in the status.
//! - When the root returns Success or Failure the run is counted in
//!   [`BehaviorStatus::completions`] and, with `on_finish: "restart"` (the default, the
//!   classic behavior-tree rule), the tree is [restarted](BehaviorTree::restart) and ticked
//!   again on the next tick. With `on_finish: "stop"` it is left finished (state
//!   `finished`) and the node idles, still listening: `resume`, `enable`, `reload`, `load`
//!   or an edit of the file start it again.
//! - When `max_ticks` ticks have been done it halts the tree, reports `finished` and the
//!   node ends (exit code 0; the supervisor does not restart it), whatever `on_finish` says.
//!
//! The semantics and wire format are in `docs/BEHAVIOR_TREES_GUIDE.md`.

mod files;
mod stats;
#[cfg(test)]
mod tests;

use std::path::Path;
use std::time::{Duration, Instant};

use mecha10_behavior_runtime::{
    register_builtin_actions, BehaviorControl, BehaviorLoader, BehaviorStatus, BehaviorTree,
    Completions, ExecutorState, LoadError, NodeRegistry,
};
use mecha10_core::bounded::Hz;
use mecha10_core::config::Environment;
use mecha10_core::messaging::TopicPath;
use mecha10_core::prelude::*;

use files::FileStamps;
use stats::TickStats;

/// How often the tree's files are checked for changes, in wall time (files change in
/// real time, whatever the node's clock does).
const RELOAD_POLL: Duration = Duration::from_millis(500);

/// Status messages are published at most this often per second of the node's clock.
const MAX_STATUS_HZ: f64 = 10.0;

/// What the executor does when the root returns Success or Failure: `on_finish` in its config.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnFinish {
    /// Restart the tree on the next tick, so it runs until stopped or `max_ticks` (the
    /// default).
    #[default]
    Restart,
    /// Leave the tree finished; the executor idles until a control command or an edit of
    /// the file starts it again.
    Stop,
}

impl std::fmt::Display for OnFinish {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            OnFinish::Restart => "restart",
            OnFinish::Stop => "stop",
        })
    }
}

/// Config of the behavior executor.
///
/// `behavior_name` is required, so the struct has no container-level `#[serde(default)]`:
/// each other field has its own default.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BehaviorExecutorConfig {
    /// The behavior to run: a file name of `behaviors_dir` without `.json`. Required.
    pub behavior_name: String,
    /// Directory of behavior files, relative to the project root (the node's current
    /// directory); default `behaviors`.
    #[serde(default = "default_behaviors_dir")]
    pub behaviors_dir: PathBuf,
    /// Ticks per second, 0.001 to 1000; default 10.
    #[serde(default = "default_tick_rate_hz")]
    pub tick_rate_hz: Hz,
    /// Stop after this many ticks; `null` (the default) never stops.
    #[serde(default)]
    pub max_ticks: Option<u64>,
    /// When the root finishes: `restart` (the default) runs it again from the next tick,
    /// `stop` leaves it finished.
    #[serde(default)]
    pub on_finish: OnFinish,
    /// Log tick statistics every 5 s; default true.
    #[serde(default = "default_log_stats")]
    pub log_stats: bool,
    /// `publishes: [{"status": ..}]`, `subscribes: [{"control": ..}]`; default
    /// `/behavior/status` and `/behavior/control`. An optional `publishes` entry `cmd_vel`
    /// moves what the tree's motion actions command on `/motor/cmd_vel`
    /// ([`command_topic`](mecha10_behavior_runtime::command_topic)).
    #[serde(default = "default_topics")]
    pub topics: TopicsConfig,
}

fn default_behaviors_dir() -> PathBuf {
    PathBuf::from("behaviors")
}

fn default_tick_rate_hz() -> Hz {
    Hz::literal(10.0)
}

fn default_log_stats() -> bool {
    true
}

fn default_topics() -> TopicsConfig {
    TopicsConfig::new(
        &[("status", "/behavior/status")],
        &[("control", "/behavior/control")],
    )
}

impl BehaviorExecutorConfig {
    /// The defaults of every field, running `behavior_name`.
    pub fn new(behavior_name: impl Into<String>) -> Self {
        Self {
            behavior_name: behavior_name.into(),
            behaviors_dir: default_behaviors_dir(),
            tick_rate_hz: default_tick_rate_hz(),
            max_ticks: None,
            on_finish: OnFinish::default(),
            log_stats: default_log_stats(),
            topics: default_topics(),
        }
    }
}

/// The config file `mecha10 add` writes: the spec's example, `idle_wander` at 5 Hz with
/// statistics in `dev`, at 20 Hz without in `production`.
pub fn default_config_file() -> serde_json::Value {
    let dev = BehaviorExecutorConfig {
        tick_rate_hz: Hz::literal(5.0),
        ..BehaviorExecutorConfig::new("idle_wander")
    };
    let production = BehaviorExecutorConfig {
        tick_rate_hz: Hz::literal(20.0),
        log_stats: false,
        ..dev.clone()
    };
    json!({
        "dev": serde_json::to_value(dev).unwrap_or_default(),
        "production": serde_json::to_value(production).unwrap_or_default(),
    })
}

/// Runs a behavior tree; see the [module](self) documentation.
#[derive(Debug, Node)]
#[node(name = "behavior-executor")]
pub struct BehaviorExecutor {
    config: BehaviorExecutorConfig,
    loader: BehaviorLoader,
    tree: BehaviorTree,
    /// `None` turns hot reload off (tests that want only the `reload` command).
    reload_poll: Option<Duration>,
}

/// A load error at start, as a config error: the node process prints it with its snippet
/// and exits with the config exit code (no restart: restarting cannot fix a file).
fn load_error_at_start(root: &Path, behavior: &str, error: LoadError) -> anyhow::Error {
    let mut errors: Vec<_> = error
        .into_errors()
        .into_iter()
        .map(|e| e.relative_to(root))
        .collect();
    if errors.len() > 1 {
        tracing::error!("behavior `{behavior}` has {} errors:", errors.len());
        for e in &errors {
            tracing::error!("{}", e.render());
        }
    }
    if errors.is_empty() {
        return anyhow::anyhow!("behavior `{behavior}` did not load");
    }
    mecha10_core::Error::Config(errors.swap_remove(0)).into()
}

/// The loader for `config`'s behaviors directory (under `root`) and the tree it names: what
/// `init` needs, and what `mecha10 build` and `dev` check before starting the node.
fn load(root: &Path, config: &BehaviorExecutorConfig) -> Result<(BehaviorLoader, BehaviorTree)> {
    if config.behavior_name.trim().is_empty() {
        return Err(mecha10_core::invalid_field(
            "behavior_name",
            format!(
                "expected the name of a behavior of `{}` (a file name without `.json`), found an empty string",
                config.behaviors_dir.display()
            ),
        )
        .into());
    }
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let loader = BehaviorLoader::new(registry).behaviors_dir(root.join(&config.behaviors_dir));
    // A name with no file is the config's mistake: say so at `behavior_name`, with the
    // names there are, relative to the project as the user wrote them.
    let file = loader.behavior_path(&config.behavior_name);
    if std::fs::symlink_metadata(&file).is_err() {
        let names = loader.behavior_names();
        let wanted = config.behavior_name.trim_end_matches(".json");
        let guess = mecha10_jsonc::suggest(wanted, names.iter().map(String::as_str))
            .map(|g| format!("; did you mean `{g}`?"))
            .unwrap_or_default();
        let there = match names.is_empty() {
            true => "it holds no behavior files".to_owned(),
            false => format!("behaviors there: {}", names.join(", ")),
        };
        return Err(mecha10_core::invalid_field(
            "behavior_name",
            format!(
                "no behavior `{}` in `{}`{guess} ({there})",
                config.behavior_name,
                config.behaviors_dir.display()
            ),
        )
        .into());
    }
    let tree = loader
        .load_tree_by_name(&config.behavior_name)
        .map_err(|e| load_error_at_start(root, &config.behavior_name, e))?;
    Ok((loader, tree))
}

impl crate::framework::FrameworkNodeImpl for BehaviorExecutor {
    const DESCRIPTION: &'static str =
        "ticks a behavior tree of behaviors/ (status on /behavior/status, commands on /behavior/control)";

    fn config_file() -> serde_json::Value {
        default_config_file()
    }

    fn preflight(root: &Path, _environment: Environment, config: &Self::Config) -> Result<()> {
        load(root, config).map(|_| ())
    }
}

#[async_trait]
impl NodeImpl for BehaviorExecutor {
    type Config = BehaviorExecutorConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        let (loader, tree) = load(Path::new(""), &config)?;
        Ok(Self {
            config,
            loader,
            tree,
            reload_poll: Some(RELOAD_POLL),
        })
    }

    async fn run(self, ctx: Context) -> Result<()> {
        Executor::new(self, &ctx).run(&ctx).await
    }

    fn default_topics() -> TopicsConfig {
        default_topics()
    }
}

/// Where control commands come from: the context's `control` input, when its topic table
/// has one.
enum ControlInput {
    Named,
    None,
}

impl ControlInput {
    fn open(ctx: &Context) -> Self {
        match ctx.topics().subscribe_path("control") {
            Some(_) => ControlInput::Named,
            None => ControlInput::None,
        }
    }

    /// The next command, an error for a message that is not one, or never (no input, or
    /// shutting down: the shutdown branch ends the loop).
    async fn next(&mut self, ctx: &Context) -> Result<BehaviorControl> {
        let received = match self {
            ControlInput::Named => ctx
                .recv::<BehaviorControl>("control")
                .await
                .transpose()
                .map(|r| r.map_err(anyhow::Error::from)),
            ControlInput::None => None,
        };
        match received {
            Some(result) => result,
            None => {
                *self = ControlInput::None;
                std::future::pending().await
            }
        }
    }
}

/// The executor while it runs.
struct Executor {
    config: BehaviorExecutorConfig,
    loader: BehaviorLoader,
    tree: BehaviorTree,
    behavior: String,
    state: ExecutorState,
    error: Option<String>,
    ticks: u64,
    period: Duration,
    /// Ticks per status message.
    batch: u64,
    stamps: FileStamps,
    reload_poll: Option<Duration>,
    stats: TickStats,
    /// The last tick error logged, so a tree failing every tick logs it once.
    last_tick_error: Option<String>,
    /// Where the status goes: the context's `status` topic, if its table has one.
    status_topic: Option<TopicPath>,
    /// Runs the root has finished.
    completions: Completions,
    /// The root finished: the next tick restarts the tree first.
    restart_due: bool,
    /// `ticks` when the current run of the tree began.
    run_started: u64,
    /// When a finished run was last logged at info level, on the node's clock: a tree that
    /// finishes every few ticks logs the rest at debug level.
    last_finish_logged: Option<Duration>,
}

/// What the loop does after a tick.
enum AfterTick {
    Continue,
    Exit,
}

impl Executor {
    fn new(node: BehaviorExecutor, ctx: &Context) -> Self {
        let period = node.config.tick_rate_hz.period();
        let batch = (node.config.tick_rate_hz.get() / MAX_STATUS_HZ)
            .ceil()
            .max(1.0) as u64;
        let status_topic = ctx.topics().publish_path("status").cloned();
        Self {
            behavior: node.config.behavior_name.clone(),
            stamps: FileStamps::of(node.tree.files()),
            config: node.config,
            loader: node.loader,
            tree: node.tree,
            state: ExecutorState::Running,
            error: None,
            ticks: 0,
            period,
            batch,
            reload_poll: node.reload_poll,
            stats: TickStats::starting_at(ctx.now()),
            last_tick_error: None,
            status_topic,
            completions: Completions::default(),
            restart_due: false,
            run_started: 0,
            last_finish_logged: None,
        }
    }

    async fn run(mut self, ctx: &Context) -> Result<()> {
        let mut control = ControlInput::open(ctx);
        let mut poll = tokio::time::interval(self.reload_poll.unwrap_or(RELOAD_POLL));
        poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        tracing::info!(
            "loaded behavior `{}` from {} ({} nodes); ticking at {} Hz{}",
            self.behavior,
            self.loader.behavior_path(&self.behavior).display(),
            self.tree.node_count(),
            self.config.tick_rate_hz,
            match self.config.max_ticks {
                Some(n) => format!(", at most {n} ticks"),
                None => String::new(),
            }
        );
        if self.config.max_ticks == Some(0) {
            return self.stop_at_max_ticks(ctx).await;
        }
        self.publish_status(ctx).await;
        let mut next = ctx.now();
        loop {
            let ticking = self.state == ExecutorState::Running;
            tokio::select! {
                biased;
                _ = ctx.shutdown_requested() => {
                    self.halt(ctx).await;
                    self.log_stats(ctx);
                    return Ok(());
                }
                command = control.next(ctx) => {
                    let was_ticking = ticking;
                    match command {
                        Ok(command) => self.obey(command, ctx).await,
                        Err(e) => tracing::warn!("ignoring a control message: {e:#}"),
                    }
                    if !was_ticking && self.state == ExecutorState::Running {
                        next = ctx.now();
                    }
                }
                _ = poll.tick(), if self.reload_poll.is_some() => {
                    if self.stamps.changed() {
                        let was_ticking = ticking;
                        tracing::info!("behavior `{}` changed on disk; reloading", self.behavior);
                        let name = self.behavior.clone();
                        self.swap(&name, ctx).await;
                        self.publish_status(ctx).await;
                        if !was_ticking && self.state == ExecutorState::Running {
                            next = ctx.now();
                        }
                    }
                }
                _ = ctx.clock().sleep_until(next), if ticking => {
                    if let AfterTick::Exit = self.tick(ctx).await {
                        return Ok(());
                    }
                    next = self.next_deadline(next, ctx.now(), ctx.clock().is_simulated());
                }
            }
        }
    }

    /// The tick after the one due at `due`. On the wall clock, ticks whose time has already
    /// passed are skipped, not caught up in a burst. On a simulated clock (a replay's
    /// `/clock`) none is skipped: the clock, not how fast this process keeps up with it, says
    /// how many ticks there are, so a replay at any rate ticks the tree as often as the
    /// recorded run did.
    fn next_deadline(&self, due: Duration, now: Duration, simulated: bool) -> Duration {
        let next = due + self.period;
        if next > now || simulated {
            return next;
        }
        let behind = (now - next).as_nanos() / self.period.as_nanos().max(1) + 1;
        next + self.period * behind as u32
    }

    async fn tick(&mut self, ctx: &Context) -> AfterTick {
        // The wall clock measures what a tick costs; the tree itself lives by `ctx`'s clock.
        if self.restart_due {
            self.restart_due = false;
            self.tree.restart();
            self.run_started = self.ticks;
        }
        let started = Instant::now();
        let result = self.tree.tick(ctx).await;
        let cost = started.elapsed();
        self.ticks += 1;
        self.stats.record(cost, self.period);
        let mut report = self.ticks % self.batch == 0;
        match result {
            Ok(NodeStatus::Running) => self.last_tick_error = None,
            Ok(done) => {
                self.last_tick_error = None;
                self.finished(done, ctx);
                report = true;
            }
            Err(e) => {
                let text = format!("{e:#}");
                if self.last_tick_error.as_deref() != Some(text.as_str()) {
                    tracing::error!("tick {} of `{}` failed: {text}", self.ticks, self.behavior);
                    self.last_tick_error = Some(text);
                }
            }
        }
        if self.config.max_ticks.is_some_and(|max| self.ticks >= max) {
            let _ = self.stop_at_max_ticks(ctx).await;
            return AfterTick::Exit;
        }
        if report {
            self.publish_status(ctx).await;
        }
        if self.config.log_stats && self.stats.is_due(ctx.now()) {
            self.log_stats(ctx);
        }
        AfterTick::Continue
    }

    /// The root returned `done`: count the run and restart or stop, as `on_finish` says.
    /// Either way the next tick (after a `resume` when stopped) starts the tree over.
    fn finished(&mut self, done: NodeStatus, ctx: &Context) {
        self.completions.record(done);
        self.stats.record_finish(done);
        self.restart_due = true;
        let run = self.ticks - self.run_started;
        match self.config.on_finish {
            OnFinish::Stop => {
                self.state = ExecutorState::Finished;
                tracing::info!(
                    "behavior `{}` finished: {done} after {run} ticks; on_finish is `stop`, so it waits for `resume`",
                    self.behavior
                );
                self.log_stats(ctx);
            }
            OnFinish::Restart => {
                let now = ctx.now();
                let quiet = self
                    .last_finish_logged
                    .is_some_and(|at| now.saturating_sub(at) < stats::STATS_EVERY);
                let line = format!(
                    "behavior `{}` finished: {done} after {run} ticks (run {}); restarting",
                    self.behavior,
                    self.completions.total()
                );
                if quiet {
                    tracing::debug!("{line}");
                } else {
                    self.last_finish_logged = Some(now);
                    tracing::info!("{line}");
                }
            }
        }
    }

    async fn stop_at_max_ticks(&mut self, ctx: &Context) -> Result<()> {
        self.halt(ctx).await;
        self.state = ExecutorState::Finished;
        tracing::info!(
            "behavior `{}` stopped after max_ticks = {} ticks",
            self.behavior,
            self.ticks
        );
        self.log_stats(ctx);
        self.publish_status(ctx).await;
        Ok(())
    }

    async fn obey(&mut self, command: BehaviorControl, ctx: &Context) {
        use ExecutorState::*;
        tracing::info!("control: {}", command_name(&command));
        match command {
            BehaviorControl::Enable => {
                if self.state != Running {
                    self.state = Running;
                }
            }
            BehaviorControl::Disable => {
                self.halt(ctx).await;
                self.log_stats(ctx);
                self.state = Disabled;
            }
            BehaviorControl::Interrupt => {
                self.halt(ctx).await;
                self.log_stats(ctx);
                if self.state != Disabled {
                    self.state = Interrupted;
                }
            }
            BehaviorControl::Resume => match self.state {
                Interrupted | Finished => self.state = Running,
                Disabled => {
                    tracing::warn!("`resume` ignored: the executor is disabled; send `enable`")
                }
                _ => {}
            },
            BehaviorControl::Reload => {
                let name = self.behavior.clone();
                self.swap(&name, ctx).await;
            }
            BehaviorControl::Load { behavior } => self.swap(&behavior, ctx).await,
            other => tracing::warn!("ignoring control command {other:?}"),
        }
        self.publish_status(ctx).await;
    }

    /// Loads `name` and, if it loads, halts the running tree and puts the new one in its
    /// place; if not, keeps the running tree and reports why.
    async fn swap(&mut self, name: &str, ctx: &Context) {
        match self.loader.load_tree_by_name(name) {
            Ok(tree) => {
                self.halt(ctx).await;
                tracing::info!(
                    "loaded behavior `{name}` from {} ({} nodes)",
                    self.loader.behavior_path(name).display(),
                    tree.node_count()
                );
                self.stamps = FileStamps::of(tree.files());
                self.tree = tree;
                self.behavior = name.to_owned();
                self.error = None;
                self.last_tick_error = None;
                self.restart_due = false;
                self.run_started = self.ticks;
                if self.state == ExecutorState::Finished {
                    self.state = ExecutorState::Running;
                }
            }
            Err(e) => {
                // Take the new stamps anyway, so a broken file is reported once per edit.
                self.stamps = FileStamps::of(self.tree.files());
                let text = e.to_string();
                tracing::error!(
                    "behavior `{name}` did not load; `{}` keeps running:\n{text}",
                    self.behavior
                );
                self.error = Some(text);
            }
        }
    }

    /// Halts the tree: running actions stop and motion is commanded to zero.
    async fn halt(&mut self, ctx: &Context) {
        if let Err(e) = self.tree.halt(ctx).await {
            tracing::error!("halting `{}`: {e:#}", self.behavior);
        }
    }

    fn log_stats(&mut self, ctx: &Context) {
        let line = self.stats.take_line(ctx.now(), self.period);
        if let (true, Some(line)) = (self.config.log_stats, line) {
            tracing::info!("{line}");
        }
    }

    fn status(&self, ctx: &Context) -> BehaviorStatus {
        BehaviorStatus {
            behavior: self.behavior.clone(),
            state: self.state,
            status: self.tree.status(),
            tick: self.ticks,
            error: self.error.clone(),
            tree: Some(self.tree.snapshot()),
            dropped: ctx.dropped().iter().map(|d| d.dropped).sum(),
            completions: self.completions,
        }
    }

    // `&mut`: the tree is not `Sync`, so a shared borrow held across the await would make
    // the node's future not `Send`.
    async fn publish_status(&mut self, ctx: &Context) {
        let Some(topic) = &self.status_topic else {
            return;
        };
        if let Err(e) = ctx.publish_on(topic, &self.status(ctx)).await {
            tracing::warn!("cannot publish the behavior status on {topic}: {e}");
        }
    }
}

fn command_name(command: &BehaviorControl) -> String {
    match command {
        BehaviorControl::Load { behavior } => format!("load `{behavior}`"),
        other => serde_json::to_value(other)
            .ok()
            .and_then(|v| v.get("command").and_then(|c| c.as_str()).map(str::to_owned))
            .unwrap_or_else(|| format!("{other:?}")),
    }
}
