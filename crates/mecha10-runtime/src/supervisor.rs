//! The supervisor: every node of a mode as its own OS process, restarted when it crashes,
//! stopped cleanly at the end.
//!
//! What happens is reported as [`SupervisorEvent`]s on an [`event_channel`], so a headless
//! console printer and an interactive dashboard can show the same run; [`SupervisorCommand`]s
//! come back the other way (switch mode, stop). Nodes' output is bounded on its way to the
//! console and to the log files (see `output`): a node that floods is never made to wait, and
//! what is dropped is counted and reported.

mod events;
mod output;
mod spawner;

pub use events::{event_channel, EventReceiver, EventSender};

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mecha10_messaging::{Bus, NetworkConfig, NetworkMode};
use tokio::process::{Child, Command};
use tokio::sync::{mpsc, watch};

use crate::error::{Error, Result};
use crate::node_process::{env, EXIT_CONFIG};
use crate::plan::{NodeKind, NodePlan, RunPlan};
use crate::project::Project;
use spawner::Spawner;

/// How to start node processes.
#[derive(Debug, Clone)]
pub struct Launchers {
    /// Program and leading arguments that run a framework node; the node's
    /// `@mecha10/<name>` is appended. Normally the `mecha10` binary itself.
    pub framework: (PathBuf, Vec<OsString>),
    /// The project's node host binary, which runs custom nodes; the node's name is appended.
    pub custom_host: Option<PathBuf>,
}

/// Timing of supervision.
#[derive(Debug, Clone)]
pub struct SupervisorOptions {
    /// Stop everything after this long; run until told otherwise when `None`.
    pub run_for: Option<Duration>,
    /// How long a node has between SIGTERM and SIGKILL.
    pub grace: Duration,
    /// Delay before the first restart of a crashed node; doubles with each crash in a row.
    pub backoff_initial: Duration,
    /// The longest delay between restarts.
    pub backoff_max: Duration,
    /// A node that ran this long before crashing starts its backoff afresh.
    pub healthy_after: Duration,
    /// Environment variables for every node process (e.g. `MECHA10_ENVIRONMENT`).
    pub env: Vec<(String, String)>,
}

impl Default for SupervisorOptions {
    fn default() -> Self {
        Self {
            run_for: None,
            grace: Duration::from_secs(3),
            backoff_initial: Duration::from_millis(500),
            backoff_max: Duration::from_secs(30),
            healthy_after: Duration::from_secs(10),
            env: Vec::new(),
        }
    }
}

/// What the supervisor reports.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum SupervisorEvent {
    /// The zenoh router every node connects to is up.
    RouterUp {
        /// Its endpoint.
        endpoint: String,
    },
    /// A node process started.
    Started {
        /// The node's short name.
        node: String,
        /// Its process id.
        pid: u32,
        /// How many times it has been restarted so far.
        restarts: u32,
    },
    /// A line a node printed.
    Output {
        /// The node's short name.
        node: String,
        /// The line, without its newline.
        line: String,
    },
    /// Output lines of a node were dropped because the receiver did not keep up: at most
    /// one such event per node a second.
    OutputDropped {
        /// The node's short name.
        node: String,
        /// Lines dropped since the last report.
        lines: u64,
    },
    /// A node's log file cannot be written: the first lost line of an episode.
    LogFailing {
        /// The node's short name.
        node: String,
        /// The log file, relative to the project.
        path: String,
        /// What the OS said.
        error: String,
        /// Lines lost so far.
        lost: u64,
    },
    /// A node's log file can be written again after [`SupervisorEvent::LogFailing`].
    LogRecovered {
        /// The node's short name.
        node: String,
        /// The log file, relative to the project.
        path: String,
        /// Lines lost during the episode, in all.
        lost: u64,
    },
    /// A node's log writer ended while its file still could not be written.
    LogLost {
        /// The node's short name.
        node: String,
        /// The log file, relative to the project.
        path: String,
        /// What the OS said.
        error: String,
        /// Lines lost during the episode, in all.
        lost: u64,
    },
    /// A node's log writer did not finish writing within the stop grace (a write to a disk
    /// that does not answer); the supervisor stopped waiting for it.
    LogStuck {
        /// The node's short name.
        node: String,
        /// The log file, relative to the project.
        path: String,
        /// How long it was waited for.
        waited: Duration,
    },
    /// A node process ended on its own.
    Exited {
        /// The node's short name.
        node: String,
        /// How it ended, in words (`exit code 1`, `killed by SIGKILL`).
        status: String,
        /// Whether it ended successfully.
        success: bool,
    },
    /// A node process has run for [`SupervisorOptions::healthy_after`] without ending: once
    /// per process. What its earlier processes said is now history.
    Healthy {
        /// The node's short name.
        node: String,
    },
    /// A node will be started again: it crashed, or a restart was asked for
    /// ([`SupervisorCommand::Restart`], with no delay).
    Restarting {
        /// The node's short name.
        node: String,
        /// The restart about to happen, from 1.
        restart: u32,
        /// The wait before it.
        delay: Duration,
    },
    /// A node exited with [`EXIT_CONFIG`]: its config is wrong, so it is not restarted.
    ConfigFailed {
        /// The node's short name.
        node: String,
        /// What the node said about its config (its last message).
        message: String,
    },
    /// A node will not be restarted for another reason (it could not be started).
    GaveUp {
        /// The node's short name.
        node: String,
        /// Why.
        reason: String,
    },
    /// Now running this mode.
    ModeActive {
        /// The mode.
        mode: String,
        /// Its nodes' short names: the ones that run now (nodes of the previous mode that it
        /// lacks have been stopped).
        nodes: Vec<String>,
    },
    /// Stopping every node.
    Stopping {
        /// Why.
        reason: String,
    },
}

/// What the supervisor can be told while it runs.
#[derive(Debug)]
#[non_exhaustive]
pub enum SupervisorCommand {
    /// Stop nodes that are not in the new plan, start the ones that are missing.
    SwitchMode(Box<RunPlan>),
    /// Stop this node's process (by its short name) and start it again, as a dashboard's
    /// restart key asks. It counts as a restart: [`SupervisorEvent::Restarting`] (no delay),
    /// then [`SupervisorEvent::Started`] with the count one higher.
    Restart(String),
    /// Stop everything and return.
    Stop,
}

/// How each node fared.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Node → restarts.
    pub restarts: BTreeMap<String, u32>,
    /// Nodes that failed on their config ([`EXIT_CONFIG`]), with what they said.
    pub config_failed: BTreeMap<String, String>,
    /// Nodes that were given up on for another reason, with why.
    pub gave_up: BTreeMap<String, String>,
}

/// Runs `plan`'s nodes until `run_for` elapses, a stop command or SIGINT/SIGTERM arrives.
pub async fn supervise(
    project: &Project,
    plan: RunPlan,
    launchers: Launchers,
    options: SupervisorOptions,
    events: EventSender,
    mut commands: mpsc::UnboundedReceiver<SupervisorCommand>,
) -> Result<Summary> {
    // Listened for before anything starts, and for the whole run: a Ctrl-C while the router
    // starts, or while a command is handled, still stops the session cleanly.
    let mut stop_signals = crate::node_process::StopSignals::listen();
    let logs = project.logs_dir();
    std::fs::create_dir_all(&logs).map_err(Error::io(format!("creating {}", logs.display())))?;
    let (router, endpoint) = start_router(project).await?;
    events.send(SupervisorEvent::RouterUp {
        endpoint: endpoint.clone(),
    });
    let mut base_env = options.env.clone();
    base_env.push((env::PROJECT_ROOT.into(), project.root.display().to_string()));
    base_env.push((env::SUPERVISED.into(), "1".into()));
    base_env.push((mecha10_messaging::env::CONNECT.into(), endpoint));
    base_env.push((
        mecha10_messaging::env::LISTEN.into(),
        "tcp/127.0.0.1:0".into(),
    ));
    base_env.push((mecha10_messaging::env::MODE.into(), "peer".into()));
    let ctx = KeeperContext {
        project: project.clone(),
        launchers,
        options: options.clone(),
        env: base_env,
        events: events.clone(),
        spawner: Spawner::start().map_err(Error::io("starting the node spawner thread"))?,
    };

    let mut keepers: BTreeMap<String, Keeper> = BTreeMap::new();
    let mut finished: BTreeMap<String, KeeperResult> = BTreeMap::new();
    let mut plan = plan;
    start_missing(&ctx, &plan, &mut keepers);
    events.send(SupervisorEvent::ModeActive {
        mode: plan.mode.clone(),
        nodes: plan.nodes.iter().map(|n| n.name().to_string()).collect(),
    });

    let deadline = options.run_for.map(|d| tokio::time::Instant::now() + d);
    let reason = loop {
        let until_deadline = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            _ = until_deadline => break "time is up (--for)".to_string(),
            signal = stop_signals.recv() => break format!("received {signal}"),
            command = commands.recv() => match command {
                Some(SupervisorCommand::SwitchMode(next)) => {
                    let wanted: Vec<&str> = next.nodes.iter().map(|n| n.name()).collect();
                    let leaving: Vec<String> = keepers.keys().filter(|k| !wanted.contains(&k.as_str())).cloned().collect();
                    for name in leaving {
                        if let Some(k) = keepers.remove(&name) {
                            finished.insert(name, k.stop().await);
                        }
                    }
                    start_missing(&ctx, &next, &mut keepers);
                    events.send(SupervisorEvent::ModeActive {
                        mode: next.mode.clone(),
                        nodes: wanted.iter().map(|n| n.to_string()).collect(),
                    });
                    plan = *next;
                }
                Some(SupervisorCommand::Restart(name)) => {
                    let Some(k) = keepers.remove(&name) else { continue };
                    let restart = k.restarts.load(Ordering::Acquire) + 1;
                    events.send(SupervisorEvent::Restarting {
                        node: name.clone(),
                        restart,
                        delay: Duration::ZERO,
                    });
                    let before = k.stop().await.restarts + 1;
                    finished.remove(&name);
                    if let Some(node) = plan.nodes.iter().find(|n| n.name() == name) {
                        keepers.insert(name, Keeper::start(&ctx, node, before));
                    }
                }
                Some(SupervisorCommand::Stop) | None => break "asked to stop".to_string(),
            },
        }
    };
    events.send(SupervisorEvent::Stopping { reason });
    let stops = keepers
        .into_iter()
        .map(|(name, k)| async move { (name, k.stop().await) });
    for (name, result) in futures_join_all(stops).await {
        finished.insert(name, result);
    }
    router.close().await;
    // Every node has exited and the router's session is closed: nothing opens its segments
    // again, and zenoh would leave the router's own behind (see the function).
    #[cfg(target_os = "linux")]
    mecha10_messaging::release_zenoh_segments();
    let mut summary = Summary::default();
    for (name, result) in finished {
        summary.restarts.insert(name.clone(), result.restarts);
        if let Some(message) = result.config_failed {
            summary.config_failed.insert(name.clone(), message);
        }
        if let Some(reason) = result.gave_up {
            summary.gave_up.insert(name, reason);
        }
    }
    Ok(summary)
}

async fn futures_join_all<F, T>(futures: impl IntoIterator<Item = F>) -> Vec<T>
where
    F: std::future::Future<Output = T> + Send + 'static,
    T: Send + 'static,
{
    let handles: Vec<_> = futures.into_iter().map(tokio::spawn).collect();
    let mut out = Vec::with_capacity(handles.len());
    for h in handles {
        if let Ok(v) = h.await {
            out.push(v);
        }
    }
    out
}

fn start_missing(ctx: &KeeperContext, plan: &RunPlan, keepers: &mut BTreeMap<String, Keeper>) {
    for node in &plan.nodes {
        if !keepers.contains_key(node.name()) {
            keepers.insert(node.name().to_string(), Keeper::start(ctx, node, 0));
        }
    }
}

/// The zenoh router of this run: on the configured `network.listen` endpoints plus a free
/// loopback port that the nodes connect to.
async fn start_router(project: &Project) -> Result<(Bus, String)> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map_err(Error::io("finding a free loopback port for the router"))?
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let configured = &project.config.network;
    let mut listen = configured.listen.clone();
    listen.push(endpoint.clone());
    let network = NetworkConfig {
        mode: NetworkMode::Router,
        listen,
        ..configured.clone()
    };
    let bus = Bus::connect(&network).await.map_err(|e| Error::Plan {
        message: format!("cannot start the zenoh router on {endpoint}: {e}"),
        hint: None,
    })?;
    Ok((bus, endpoint))
}

#[derive(Clone)]
struct KeeperContext {
    project: Project,
    launchers: Launchers,
    options: SupervisorOptions,
    env: Vec<(String, String)>,
    events: EventSender,
    spawner: Spawner,
}

struct Keeper {
    stop: watch::Sender<bool>,
    /// Its restarts so far, as the task counts them.
    restarts: Arc<AtomicU32>,
    task: tokio::task::JoinHandle<KeeperResult>,
}

impl Keeper {
    /// Keeps `node` running, counting restarts from `restarts`.
    fn start(ctx: &KeeperContext, node: &NodePlan, restarts: u32) -> Keeper {
        let (stop, stop_rx) = watch::channel(false);
        let restarts = Arc::new(AtomicU32::new(restarts));
        let task = tokio::spawn(keep_node(
            ctx.clone(),
            node.clone(),
            stop_rx,
            restarts.clone(),
        ));
        Keeper {
            stop,
            restarts,
            task,
        }
    }

    async fn stop(self) -> KeeperResult {
        let _ = self.stop.send(true);
        self.task.await.unwrap_or_default()
    }
}

#[derive(Debug, Default)]
struct KeeperResult {
    restarts: u32,
    config_failed: Option<String>,
    gave_up: Option<String>,
}

/// Starts one node, restarts it with backoff when it crashes, stops it when told.
async fn keep_node(
    ctx: KeeperContext,
    node: NodePlan,
    stop: watch::Receiver<bool>,
    restarts: Arc<AtomicU32>,
) -> KeeperResult {
    let name = node.name().to_string();
    let log_path = ctx.project.log_file(&name);
    let shown_as = output::shown(&ctx.project.root, &log_path);
    // One log per `mecha10 dev`, written by one writer across restarts, so an episode of
    // not being able to write it is told once however often the node restarts.
    let (log, writer) =
        output::start_log_writer(&name, log_path, shown_as.clone(), ctx.events.clone());
    let result = keep_running(&ctx, &node, stop, &log, &restarts).await;
    drop(log);
    // Unless the disk hangs, the writer ends as soon as it has written what is queued. One
    // whose write does not return is not waited for past a node's own stop grace: its thread
    // is left to the process's exit, and what it still holds is lost, which is said.
    if tokio::time::timeout(crate::STOP_GRACE, writer)
        .await
        .is_err()
    {
        ctx.events.send(SupervisorEvent::LogStuck {
            node: name.clone(),
            path: shown_as,
            waited: crate::STOP_GRACE,
        });
    }
    result
}

async fn keep_running(
    ctx: &KeeperContext,
    node: &NodePlan,
    mut stop: watch::Receiver<bool>,
    log: &output::LogQueue,
    restarts: &AtomicU32,
) -> KeeperResult {
    let name = node.name().to_string();
    let mut result = KeeperResult {
        restarts: restarts.load(Ordering::Acquire),
        ..Default::default()
    };
    let mut crashes_in_a_row = 0u32;
    let console = ctx.events.output(&name);
    let send = |e: SupervisorEvent| ctx.events.send(e);
    loop {
        let mut child = match spawn(ctx, node).await {
            Ok(c) => c,
            Err(e) => {
                let reason = format!("cannot start: {e}");
                send(SupervisorEvent::GaveUp {
                    node: name.clone(),
                    reason: reason.clone(),
                });
                result.gave_up = Some(reason);
                return result;
            }
        };
        let started = Instant::now();
        send(SupervisorEvent::Started {
            node: name.clone(),
            pid: child.id().unwrap_or(0),
            restarts: result.restarts,
        });
        if result.restarts > 0 {
            log.marker(format!("--- restarted (restart {}) ---", result.restarts));
        }
        let tail = output::Tail::default();
        let pumps = start_pumps(&mut child, &console, log, &tail);
        let healthy = tokio::time::sleep(ctx.options.healthy_after);
        tokio::pin!(healthy);
        let mut told_healthy = false;
        let status = loop {
            tokio::select! {
                status = child.wait() => break status,
                _ = stopped(&mut stop) => {
                    terminate(&mut child, ctx.options.grace).await;
                    finish_pumps(pumps).await;
                    return result;
                }
                _ = &mut healthy, if !told_healthy => {
                    told_healthy = true;
                    send(SupervisorEvent::Healthy { node: name.clone() });
                }
            }
        };
        finish_pumps(pumps).await;
        let (words, success, code) = describe(status);
        send(SupervisorEvent::Exited {
            node: name.clone(),
            status: words.clone(),
            success,
        });
        if success {
            return result;
        }
        if code == Some(EXIT_CONFIG as i32) {
            let message = tail.message();
            send(SupervisorEvent::ConfigFailed {
                node: name.clone(),
                message: message.clone(),
            });
            result.config_failed = Some(message);
            return result;
        }
        if started.elapsed() >= ctx.options.healthy_after {
            crashes_in_a_row = 0;
        }
        crashes_in_a_row += 1;
        let delay = backoff(&ctx.options, crashes_in_a_row);
        result.restarts += 1;
        restarts.store(result.restarts, Ordering::Release);
        send(SupervisorEvent::Restarting {
            node: name.clone(),
            restart: result.restarts,
            delay,
        });
        tokio::select! {
            _ = tokio::time::sleep(delay) => {}
            _ = stopped(&mut stop) => return result,
        }
    }
}

/// Resolves once `stop` turns true (or its sender is gone).
async fn stopped(stop: &mut watch::Receiver<bool>) {
    let _ = stop.wait_for(|s| *s).await;
}

/// `initial × 2^(n-1)`, at most `max`.
pub(crate) fn backoff(options: &SupervisorOptions, crashes_in_a_row: u32) -> Duration {
    let factor = 2u32.saturating_pow(crashes_in_a_row.saturating_sub(1).min(16));
    options
        .backoff_initial
        .saturating_mul(factor)
        .min(options.backoff_max)
}

async fn spawn(ctx: &KeeperContext, node: &NodePlan) -> std::io::Result<Child> {
    let (program, args): (PathBuf, Vec<OsString>) = match &node.kind {
        NodeKind::Framework(_) => {
            let (program, prefix) = &ctx.launchers.framework;
            let mut args = prefix.clone();
            args.push(node.node.to_string().into());
            (program.clone(), args)
        }
        NodeKind::Custom(_) => match &ctx.launchers.custom_host {
            Some(host) => (host.clone(), vec![node.node.name.clone().into()]),
            None => {
                return Err(std::io::Error::other(
                    "custom nodes were not built (no node host)",
                ));
            }
        },
    };
    let mut command = Command::new(program);
    command
        .args(args)
        .current_dir(&ctx.project.root)
        .envs(ctx.env.iter().map(|(k, v)| (k, v)))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .kill_on_drop(true);
    let supervisor = std::process::id() as libc::pid_t;
    // SAFETY: the closure runs in the child between fork and exec and only makes
    // async-signal-safe calls (setpgid, prctl, getppid, _exit).
    unsafe {
        command.pre_exec(move || {
            // Own process group: a Ctrl-C in the terminal reaches the supervisor, which stops
            // the nodes in order, rather than every node at once.
            libc::setpgid(0, 0);
            // And if the supervisor dies without stopping them, the kernel stops them: when
            // the thread that forked them ends, which is why `Spawner` forks on a thread that
            // lives as long as the supervisor.
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            // If it died before prctl, nobody is left to send that signal.
            if libc::getppid() != supervisor {
                libc::_exit(EXIT_ORPHANED);
            }
            Ok(())
        });
    }
    ctx.spawner.spawn(command).await
}

/// A node forked after the supervisor died exits at once, with this code.
const EXIT_ORPHANED: i32 = 70;

type Pumps = Vec<tokio::task::JoinHandle<()>>;

fn start_pumps(
    child: &mut Child,
    console: &events::OutputSender,
    log: &output::LogQueue,
    tail: &output::Tail,
) -> Pumps {
    let mut pumps = Vec::new();
    if let Some(out) = child.stdout.take() {
        pumps.push(tokio::spawn(output::pump(
            out,
            console.clone(),
            log.clone(),
            None,
        )));
    }
    if let Some(err) = child.stderr.take() {
        // Node processes report their errors on stderr; its tail is a failure's message.
        pumps.push(tokio::spawn(output::pump(
            err,
            console.clone(),
            log.clone(),
            Some(tail.clone()),
        )));
    }
    pumps
}

/// Waits for the pipes to be read to their end; a pipe still open after the node is gone
/// (a grandchild holding it) is abandoned, so that it cannot keep the run from ending.
async fn finish_pumps(pumps: Pumps) {
    for p in pumps {
        let abort = p.abort_handle();
        if tokio::time::timeout(Duration::from_secs(2), p)
            .await
            .is_err()
        {
            abort.abort();
        }
    }
}

/// SIGTERM, then SIGKILL after `grace`.
async fn terminate(child: &mut Child, grace: Duration) {
    if let Some(pid) = child.id() {
        // SAFETY: sending a signal to our own child's pid.
        unsafe {
            libc::kill(pid as libc::pid_t, libc::SIGTERM);
        }
        if tokio::time::timeout(grace, child.wait()).await.is_ok() {
            return;
        }
    }
    let _ = child.kill().await;
}

fn describe(status: std::io::Result<std::process::ExitStatus>) -> (String, bool, Option<i32>) {
    use std::os::unix::process::ExitStatusExt;
    match status {
        Ok(s) if s.success() => ("exited successfully".into(), true, Some(0)),
        Ok(s) => match (s.code(), s.signal()) {
            (Some(code), _) => (format!("exit code {code}"), false, Some(code)),
            (None, Some(sig)) => (format!("killed by {}", signal_name(sig)), false, None),
            _ => ("ended".into(), false, None),
        },
        Err(e) => (format!("lost: {e}"), false, None),
    }
}

fn signal_name(sig: i32) -> String {
    match sig {
        libc::SIGKILL => "SIGKILL".into(),
        libc::SIGTERM => "SIGTERM".into(),
        libc::SIGSEGV => "SIGSEGV".into(),
        libc::SIGABRT => "SIGABRT".into(),
        libc::SIGINT => "SIGINT".into(),
        other => format!("signal {other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_up_to_the_limit() {
        let o = SupervisorOptions {
            backoff_initial: Duration::from_millis(500),
            backoff_max: Duration::from_secs(4),
            ..Default::default()
        };
        let delays: Vec<_> = (1..=6).map(|n| backoff(&o, n).as_millis()).collect();
        assert_eq!(delays, [500, 1000, 2000, 4000, 4000, 4000]);
    }
}
