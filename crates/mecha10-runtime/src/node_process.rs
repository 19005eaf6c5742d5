//! The inside of a node process: find the config, join the bus, run the node, stop on a signal.
//!
//! The supervisor starts a node process with the environment below; the same code runs a node
//! by hand (`mecha10 node run @mecha10/speaker`) from inside a project.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use mecha10_core::config::{resolve_node_config, Environment, NodeRef};
use mecha10_core::{Clock, NodeEntry, NodeLaunch};
use mecha10_messaging::Bus;
use tokio::sync::watch;

use crate::project::Project;

/// Environment variables a supervisor sets for its node processes.
pub mod env {
    /// The project directory.
    pub const PROJECT_ROOT: &str = "MECHA10_PROJECT_ROOT";
    /// Set to `1` by the supervisor: logs go to its pipes, so no colour and no timestamps of
    /// our own (the supervisor stamps lines).
    pub const SUPERVISED: &str = "MECHA10_SUPERVISED";
    /// Which clock the node's context has: `wall` (the default) or `bus`, a simulated clock
    /// that follows the recorded time a replay publishes on `/clock`
    /// (`mecha10 replay --clock`), starting at 0 with the first message and standing still
    /// between them.
    pub const CLOCK: &str = "MECHA10_CLOCK";
}

/// The clock `MECHA10_CLOCK` asks for; a value that is neither `wall` nor `bus` is an error
/// that says so.
fn clock_choice() -> Result<bool, String> {
    match std::env::var(env::CLOCK) {
        Err(_) => Ok(false),
        Ok(v) if v.is_empty() || v == "wall" => Ok(false),
        Ok(v) if v == "bus" => Ok(true),
        Ok(v) => Err(format!("{}={v:?}: expected `wall` or `bus`", env::CLOCK)),
    }
}

/// A simulated clock that follows `/clock` on `bus`: the first message is its 0, and each
/// later one moves it to its time since the first. Time that goes back (a replay started
/// again) is ignored, so the clock never runs backwards. Returns the clock and the task that
/// moves it.
async fn bus_clock(bus: &Bus) -> mecha10_messaging::Result<(Clock, tokio::task::JoinHandle<()>)> {
    let clock = Clock::simulated();
    let path = mecha10_messaging::TopicPath::new(mecha10_core::messages::topics::CLOCK)
        .map_err(|e| mecha10_messaging::Error::Envelope(e.to_string()))?;
    // Reliable, as the replay publishes it: every recorded moment is applied, in order.
    let sub = bus
        .subscribe_as(path.clone(), mecha10_core::default_qos(&path), "clock")
        .await?;
    let follower = clock.clone();
    let task = tokio::spawn(async move {
        let mut origin = None;
        let mut warned = false;
        while let Some(envelope) = sub.recv().await {
            match envelope.decode::<mecha10_core::messages::ClockTime>() {
                Ok(t) => {
                    let origin = *origin.get_or_insert(t.time_ns);
                    let at = Duration::from_nanos(t.time_ns.saturating_sub(origin));
                    if at > follower.now() {
                        follower.advance_to(at);
                    }
                }
                Err(e) if !warned => {
                    warned = true;
                    tracing::warn!("ignoring a /clock message that is not a ClockTime: {e}");
                }
                Err(_) => {}
            }
        }
    });
    Ok((clock, task))
}

/// Exit code of a node whose config is wrong: the supervisor does not restart it, since
/// restarting cannot help. (`EX_CONFIG` from BSD's sysexits.)
pub const EXIT_CONFIG: u8 = 78;

/// How long a node has to finish after being asked to stop.
pub const STOP_GRACE: Duration = Duration::from_secs(3);

/// How long a node process waits for its node to end after a stop signal, before closing
/// the bus: well inside [`STOP_GRACE`], which includes the bus's goodbye.
const NODE_STOP_GRACE: Duration = Duration::from_secs(1);

/// Sets up `tracing` for a node process: `RUST_LOG` filters (default `info`, zenoh at `warn`).
pub fn init_logging() {
    let supervised = std::env::var_os(env::SUPERVISED).is_some();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        // zenoh's own INFO lines (session ids, locators) are noise to a robot developer.
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,zenoh=warn"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false);
    let result = if supervised {
        builder.with_ansi(false).without_time().try_init()
    } else {
        // Colours on a terminal only: not in a pipe, a file or journald.
        let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
        builder.with_ansi(terminal).try_init()
    };
    // Already initialised (a test harness, an embedding program): keep theirs.
    let _ = result;
}

/// Runs the node `name` out of `entries` in this process, as a supervisor asked; returns the
/// process's exit code.
pub fn node_process_main(entries: &[NodeEntry], name: &str) -> ExitCode {
    init_logging();
    // Two runtimes. The bus (zenoh, which refuses to be opened or closed from a
    // current-thread runtime, and the bus's own tasks) runs on a multi-thread one. The node's
    // code runs on a current-thread runtime in this thread: a message for it then wakes this
    // thread's own event loop, where on a multi-thread runtime it would wake another worker
    // first. That halved the 8 B latency from one process to the next (17 µs against 33,
    // docs/PERFORMANCE.md).
    let runtimes = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("mecha10-bus")
        .enable_all()
        .build()
        .and_then(|bus| {
            let node = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()?;
            Ok((bus, node))
        });
    let (bus_runtime, node_runtime) = match runtimes {
        Ok(runtimes) => runtimes,
        Err(e) => {
            eprintln!("mecha10: cannot start the async runtime: {e}");
            return ExitCode::from(1);
        }
    };
    run_node_process(entries, name, bus_runtime, node_runtime)
}

/// The flag of the node host that checks a node's config instead of running the node.
pub const CHECK_CONFIG_FLAG: &str = "--check-config";

/// The node host's `main`, running the nodes that the library crates `crates` register
/// (`mecha10_core::registered_nodes`): `<node>` runs the node ([`node_process_main`]);
/// `--check-config <node>` checks its config in every environment, as the node will read
/// it, and exits with 0, or with [`EXIT_CONFIG`] after printing the located error.
///
/// `actions` registers the project's behavior actions (the generated
/// `register_project_actions`); with `--validate-behaviors`, `--list-actions` or `--sim-run`
/// the host checks or simulates behavior files with them (see `behavior_host`).
pub fn node_host_main(
    crates: &[&str],
    actions: mecha10_nodes::sim_batch::RegisterActions,
    args: &[String],
) -> ExitCode {
    if let Some(code) = crate::behavior_host::behavior_main(actions, args) {
        return code;
    }
    let entries = match mecha10_core::registered_nodes(crates) {
        Ok(entries) => entries,
        Err(e) => {
            eprintln!("mecha10: {e}");
            return ExitCode::from(1);
        }
    };
    match args {
        [flag, node] if flag == CHECK_CONFIG_FLAG => check_config_main(&entries, node),
        [node] => node_process_main(&entries, node),
        _ => {
            eprintln!("mecha10: usage: mecha10-node-host <NODE> | {CHECK_CONFIG_FLAG} <NODE>");
            ExitCode::from(2)
        }
    }
}

fn find_entry<'a>(
    entries: &'a [NodeEntry],
    name: &str,
) -> Result<(NodeRef, &'a NodeEntry), ExitCode> {
    let node = NodeRef::parse(name).map_err(|why| {
        eprintln!("mecha10: {why}");
        ExitCode::from(2)
    })?;
    let Some(entry) = entries.iter().find(|e| e.name == node.name) else {
        let known: Vec<_> = entries.iter().map(|e| e.name).collect();
        eprintln!(
            "mecha10: this binary has no node `{}` (it has: {})",
            node.name,
            known.join(", ")
        );
        return Err(ExitCode::from(2));
    };
    Ok((node, entry))
}

/// The project root a node process works in: `MECHA10_PROJECT_ROOT`, else the current
/// directory.
fn process_root() -> PathBuf {
    std::env::var_os(env::PROJECT_ROOT)
        .map(PathBuf::from)
        .or_else(|| std::env::current_dir().ok())
        .unwrap_or_else(|| PathBuf::from("."))
}

/// `--check-config <node>`: the node's config in each environment through
/// [`NodeEntry::check`].
fn check_config_main(entries: &[NodeEntry], name: &str) -> ExitCode {
    let (node, entry) = match find_entry(entries, name) {
        Ok(found) => found,
        Err(code) => return code,
    };
    let root = process_root();
    let root = match Project::discover(&root) {
        Ok(project) => project.root,
        Err(e) => {
            eprintln!("{}", render(&e));
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    for environment in Environment::ALL {
        let config = match resolve_node_config(&root, &node, environment) {
            Ok(config) => config,
            Err(e) => {
                eprintln!("{}", render(&crate::Error::from(e)));
                return ExitCode::from(EXIT_CONFIG);
            }
        };
        if let Err(e) = (entry.check)(config.as_ref()) {
            match mecha10_core::config_error(&e) {
                Some(located) => eprintln!("mecha10: {}", located.render()),
                None => eprintln!("mecha10: node {} ({environment}): {e:#}", node.name),
            }
            return ExitCode::from(EXIT_CONFIG);
        }
    }
    ExitCode::SUCCESS
}

fn run_node_process(
    entries: &[NodeEntry],
    name: &str,
    bus_runtime: tokio::runtime::Runtime,
    node_runtime: tokio::runtime::Runtime,
) -> ExitCode {
    let (node, entry) = match find_entry(entries, name) {
        Ok(found) => found,
        Err(code) => return code,
    };
    let root = process_root();
    let (project, launch_config) = match load_config(&root, &node) {
        Ok(v) => v,
        Err(message) => {
            eprintln!("{message}");
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    // The project's network settings, with the endpoints the supervisor handed out (if any)
    // in place of the project's own, which are the router's business.
    let network = project
        .as_ref()
        .map(|p| p.config.network.clone())
        .unwrap_or_default()
        .with_env_overrides();
    if let Err(why) = network.check() {
        eprintln!(
            "mecha10: node {}: {why} (from {} / {} or mecha10.json)",
            node.name,
            mecha10_messaging::env::CONNECT,
            mecha10_messaging::env::LISTEN
        );
        return ExitCode::from(EXIT_CONFIG);
    }
    let on_bus_clock = match clock_choice() {
        Ok(choice) => choice,
        Err(why) => {
            eprintln!("mecha10: node {}: {why}", node.name);
            return ExitCode::from(EXIT_CONFIG);
        }
    };
    let bus = match bus_runtime.block_on(Bus::connect(&network)) {
        Ok(bus) => bus,
        Err(e) => {
            eprintln!("mecha10: node {}: cannot join the bus: {e}", node.name);
            return ExitCode::from(1);
        }
    };
    let (clock, _following) = if on_bus_clock {
        match bus_runtime.block_on(bus_clock(&bus)) {
            Ok((clock, task)) => (clock, Some(task)),
            Err(e) => {
                eprintln!("mecha10: node {}: cannot follow /clock: {e}", node.name);
                // Dropped on the bus's runtime, as at the end below.
                bus_runtime.block_on(async move { drop(bus) });
                return ExitCode::from(1);
            }
        }
    } else {
        (Clock::wall(), None)
    };
    await_subscribers(&bus);
    let (stop_tx, stop_rx) = watch::channel(false);
    let traffic = mecha10_core::Traffic::default();
    let _answering = bus_runtime.block_on(crate::traffic::serve(&bus, vec![traffic.clone()]));
    let launch = NodeLaunch {
        config: launch_config
            .as_ref()
            .map(|c| c.value())
            .unwrap_or_default(),
        config_source: launch_config,
        bus: bus.clone(),
        clock,
        shutdown: stop_rx,
        traffic: traffic.clone(),
    };
    tracing::debug!(node = entry.name, "starting");
    // Watches the node's thread while its code runs there; gone before the bus closes,
    // when nothing beats any more.
    let watchdog =
        crate::watchdog::Watchdog::start(entry.name, node_runtime.handle(), traffic.clone());
    let code = node_runtime.block_on(async {
        let mut run = tokio::spawn((entry.run)(launch));
        tokio::select! {
            joined = &mut run => exit_code_of(entry.name, joined),
            signal = stop_signal() => {
                tracing::debug!("received {signal}, stopping");
                let _ = stop_tx.send(true);
                // The node sees the stop and ends (or is dropped at its next await, which
                // is how most nodes stop) while the bus is still up, so what it sends on
                // its way out (a halted tree's status, a driver's stop) goes out.
                let _ = tokio::time::timeout(NODE_STOP_GRACE, run).await;
                ExitCode::SUCCESS
            }
        }
    });
    drop(watchdog);
    // Give zenoh a moment to say goodbye, but never hang the stop on it.
    let _ = bus_runtime
        .block_on(async { tokio::time::timeout(Duration::from_millis(500), bus.close()).await });
    // The node's task, if it is still there, goes with its runtime, and its clones of the
    // bus with it. This one is the last, dropped on the bus's runtime: zenoh's session, when
    // dropped, closes itself in a way a current-thread runtime is not allowed to.
    drop(node_runtime);
    bus_runtime.block_on(async move { drop(bus) });
    code
}

fn exit_code_of(
    name: &str,
    joined: Result<mecha10_core::Result<()>, tokio::task::JoinError>,
) -> ExitCode {
    match joined {
        Ok(Ok(())) => {
            tracing::info!("finished");
            ExitCode::SUCCESS
        }
        Ok(Err(e)) => {
            if let Some(c) = mecha10_core::config_error(&e) {
                eprintln!("mecha10: node {name}: bad config: {}", c.render());
                return ExitCode::from(EXIT_CONFIG);
            }
            eprintln!("mecha10: node {name} failed: {e:#}");
            ExitCode::from(1)
        }
        Err(join) => {
            eprintln!("mecha10: node {name} panicked: {join}");
            ExitCode::from(101)
        }
    }
}

type Loaded = (
    Option<Project>,
    Option<mecha10_core::config::ResolvedConfig>,
);

fn load_config(root: &std::path::Path, node: &NodeRef) -> Result<Loaded, String> {
    let environment = Environment::from_env().map_err(|e| format!("mecha10: {e}"))?;
    let project = match Project::discover(root) {
        Ok(p) => Some(p),
        Err(crate::Error::NotAProject(_)) => None,
        Err(e) => return Err(render(&e)),
    };
    let config_root = project
        .as_ref()
        .map(|p| p.root.clone())
        .unwrap_or_else(|| root.to_path_buf());
    let config = resolve_node_config(&config_root, node, environment)
        .map_err(|e| render(&crate::Error::from(e)))?;
    Ok((project, config))
}

/// Renders an error the way the CLI prints it: `mecha10: ...` plus snippet and hint.
pub fn render(e: &crate::Error) -> String {
    match e.located() {
        Some(f) => format!("mecha10: {}", f.render()),
        None => match e.hint() {
            Some(h) => format!("mecha10: {e}\n  = hint: {h}"),
            None => format!("mecha10: {e}"),
        },
    }
}

/// SIGTERM and SIGINT, listened for from [`StopSignals::listen`] on: unlike a
/// [`stop_signal`] made afresh on each turn of a loop, it misses none that comes while the
/// loop body runs.
pub(crate) struct StopSignals {
    signals: Option<(tokio::signal::unix::Signal, tokio::signal::unix::Signal)>,
}

impl StopSignals {
    /// Starts listening (on a tokio runtime). When signals cannot be listened for,
    /// [`StopSignals::recv`] waits forever.
    pub(crate) fn listen() -> StopSignals {
        use tokio::signal::unix::{signal, SignalKind};
        let signals = match (
            signal(SignalKind::terminate()),
            signal(SignalKind::interrupt()),
        ) {
            (Ok(term), Ok(int)) => Some((term, int)),
            _ => None,
        };
        StopSignals { signals }
    }

    /// The next SIGTERM or SIGINT, naming which.
    pub(crate) async fn recv(&mut self) -> &'static str {
        match &mut self.signals {
            Some((term, int)) => tokio::select! {
                _ = term.recv() => "SIGTERM",
                _ = int.recv() => "SIGINT",
            },
            None => std::future::pending().await,
        }
    }
}

/// Resolves on SIGTERM or SIGINT, naming which.
pub async fn stop_signal() -> &'static str {
    use tokio::signal::unix::{signal, SignalKind};
    let (Ok(mut term), Ok(mut int)) = (
        signal(SignalKind::terminate()),
        signal(SignalKind::interrupt()),
    ) else {
        // Cannot listen for signals: wait forever; the supervisor's SIGKILL still ends us.
        std::future::pending::<()>().await;
        return "nothing";
    };
    tokio::select! {
        _ = term.recv() => "SIGTERM",
        _ = int.recv() => "SIGINT",
    }
}

/// How long a first publication waits, at most, for the subscribers the session expects.
/// Long enough for the slowest node of a mode to start and subscribe on a loaded 2-core machine
/// (5 s ran out once in 20 start-ups beside a release build of zenoh).
const FIRST_MESSAGE_WAIT: std::time::Duration = std::time::Duration::from_secs(10);

/// The topics the supervisor says have subscribers ([`mecha10_messaging::env::AWAIT_SUBSCRIBERS`]):
/// the first message on each waits until one is matched, so a fresh `mecha10 dev` does not
/// lose it while routes form.
fn await_subscribers(bus: &Bus) {
    let Ok(list) = std::env::var(mecha10_messaging::env::AWAIT_SUBSCRIBERS) else {
        return;
    };
    let topics = list
        .split(',')
        .filter_map(|t| mecha10_messaging::TopicPath::new(t.trim()).ok());
    bus.await_subscribers(topics, FIRST_MESSAGE_WAIT);
}
