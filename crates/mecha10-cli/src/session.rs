//! The running session's file, `.mecha10/session.json`: what `mecha10 dev` and `mecha10 run`
//! are doing, for `mecha10 status`, `mecha10 nodes list` and the `topics` commands (which
//! find the bus router there), and later for a dashboard.
//!
//! The supervisor's printer keeps it up to date from the same events it prints: written
//! whole to a temporary file and renamed, so a reader never sees half of one; removed when
//! the session ends. A session that was killed leaves its file behind; readers tell it by
//! its process being gone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use mecha10_runtime::SupervisorEvent;
use serde::{Deserialize, Serialize};

/// Where the file is, relative to the project.
pub(crate) const SESSION_FILE: &str = ".mecha10/session.json";

/// What a session file says.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct Session {
    /// The `mecha10 dev` / `mecha10 run` process.
    pub(crate) pid: u32,
    /// `dev` or `run`.
    pub(crate) command: String,
    /// The bus router's endpoint, once it is up.
    pub(crate) router: Option<String>,
    /// The mode running.
    pub(crate) mode: String,
    /// `dev` or `production`.
    pub(crate) environment: String,
    /// When the session started, ms since the Unix epoch.
    pub(crate) started_unix_ms: u64,
    /// Node name → what it is doing.
    pub(crate) nodes: BTreeMap<String, NodeState>,
}

/// One node as the supervisor sees it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub(crate) struct NodeState {
    /// `starting`, `running`, `restarting`, `exited`, `failed`, `config failed` or `gave up`.
    pub(crate) state: String,
    /// Its process while it runs.
    pub(crate) pid: Option<u32>,
    /// Restarts so far.
    pub(crate) restarts: u32,
    /// The last error or warning it printed, or why it stopped. One of an earlier process
    /// goes once the process after it is healthy.
    pub(crate) last_error: Option<String>,
    /// Whether `last_error` is an earlier process's.
    #[serde(skip)]
    pub(crate) error_is_earlier: bool,
}

impl NodeState {
    /// A node the supervisor is about to start.
    pub(crate) fn starting() -> NodeState {
        NodeState {
            state: "starting".into(),
            ..Default::default()
        }
    }
}

/// The node table of a session about to start `names`.
pub(crate) fn starting_nodes(names: &[String]) -> BTreeMap<String, NodeState> {
    names
        .iter()
        .map(|n| (n.clone(), NodeState::starting()))
        .collect()
}

/// What an event changed in a node table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Change {
    /// Nothing.
    Nothing,
    /// A node's state, pid or restarts, or the table's nodes.
    State,
    /// Only a node's last error.
    LastError,
}

/// The longest last error kept, in characters.
const LAST_ERROR_CHARS: usize = 300;

/// Applies one supervisor event to a node table: the one reading of the events that the
/// session file and the dashboard share.
pub(crate) fn apply_to_nodes(
    nodes: &mut BTreeMap<String, NodeState>,
    event: &SupervisorEvent,
) -> Change {
    fn row<'a>(nodes: &'a mut BTreeMap<String, NodeState>, name: &str) -> &'a mut NodeState {
        nodes.entry(name.to_owned()).or_default()
    }
    match event {
        SupervisorEvent::ModeActive { nodes: names, .. } => {
            nodes.retain(|name, _| names.contains(name));
            for name in names {
                nodes
                    .entry(name.clone())
                    .or_insert_with(NodeState::starting);
            }
        }
        SupervisorEvent::Started {
            node,
            pid,
            restarts,
        } => {
            let n = row(nodes, node);
            (n.state, n.pid, n.restarts) = ("running".into(), Some(*pid), *restarts);
            n.error_is_earlier = n.last_error.is_some();
        }
        SupervisorEvent::Healthy { node } => {
            let n = row(nodes, node);
            if !n.error_is_earlier {
                return Change::Nothing;
            }
            (n.last_error, n.error_is_earlier) = (None, false);
        }
        SupervisorEvent::Exited {
            node,
            status,
            success,
        } => {
            let n = row(nodes, node);
            n.pid = None;
            n.state = if *success { "exited" } else { "failed" }.into();
            if !success {
                (n.last_error, n.error_is_earlier) = (Some(status.clone()), false);
            }
        }
        SupervisorEvent::Restarting { node, .. } => row(nodes, node).state = "restarting".into(),
        SupervisorEvent::ConfigFailed { node, message } => {
            let n = row(nodes, node);
            n.state = "config failed".into();
            n.last_error = message.lines().last().map(str::to_owned);
            n.error_is_earlier = false;
        }
        SupervisorEvent::GaveUp { node, reason } => {
            let n = row(nodes, node);
            n.state = "gave up".into();
            (n.last_error, n.error_is_earlier) = (Some(reason.clone()), false);
        }
        SupervisorEvent::Output { node, line } => {
            let text = line.trim_start();
            if !(text.starts_with("ERROR") || text.starts_with("WARN")) {
                return Change::Nothing;
            }
            let n = row(nodes, node);
            n.last_error = Some(text.chars().take(LAST_ERROR_CHARS).collect());
            n.error_is_earlier = false;
            return Change::LastError;
        }
        _ => return Change::Nothing,
    }
    Change::State
}

/// Keeps the file of one session.
pub(crate) struct Recorder {
    path: PathBuf,
    router: tokio::sync::watch::Sender<Option<String>>,
    session: Session,
    dirty: bool,
    last_write: Option<Instant>,
    failed: bool,
    /// The web view, which sees every event too.
    web: Option<std::sync::Arc<crate::web::Hub>>,
    /// Where the nodes' lines go to `/log`.
    log: Option<crate::log_topic::LogFeed>,
}

/// The shortest time between two writes for a new last error alone (a node that prints
/// warnings in a loop must not make the printer write a file per line).
const ERROR_WRITE_INTERVAL: Duration = Duration::from_millis(500);

fn unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}

impl Recorder {
    /// Starts the file of a session of `nodes` in `mode` under `root`.
    pub(crate) fn start(
        root: &Path,
        command: &str,
        mode: &str,
        environment: &str,
        nodes: &[String],
    ) -> Recorder {
        let session = Session {
            pid: std::process::id(),
            command: command.to_owned(),
            router: None,
            mode: mode.to_owned(),
            environment: environment.to_owned(),
            started_unix_ms: unix_ms(),
            nodes: starting_nodes(nodes),
        };
        let mut recorder = Recorder {
            web: None,
            log: None,
            path: root.join(SESSION_FILE),
            router: tokio::sync::watch::Sender::new(None),
            session,
            dirty: true,
            last_write: None,
            failed: false,
        };
        recorder.flush();
        recorder
    }

    /// The session's bus router endpoint, once it is up.
    pub(crate) fn router(&self) -> tokio::sync::watch::Receiver<Option<String>> {
        self.router.subscribe()
    }

    /// Hands every event from now on to the web view too.
    pub(crate) fn feed_web(&mut self, hub: std::sync::Arc<crate::web::Hub>) {
        self.web = Some(hub);
    }

    /// Hands every line a node prints to `feed`, for `/log`.
    pub(crate) fn feed_log(&mut self, feed: crate::log_topic::LogFeed) {
        self.log = Some(feed);
    }

    /// Takes in one event; writes the file when the session's state changed.
    pub(crate) fn observe(&mut self, event: &SupervisorEvent) {
        if let Some(web) = &self.web {
            web.observe(event);
        }
        if let (Some(log), SupervisorEvent::Output { node, line }) = (&self.log, event) {
            log.offer(node, line);
        }
        let urgent = self.apply(event);
        if urgent
            || (self.dirty
                && self
                    .last_write
                    .is_none_or(|t| t.elapsed() >= ERROR_WRITE_INTERVAL))
        {
            self.flush();
        }
    }

    /// Updates the session; whether the change must be written at once.
    fn apply(&mut self, event: &SupervisorEvent) -> bool {
        match event {
            SupervisorEvent::RouterUp { endpoint } => {
                self.session.router = Some(endpoint.clone());
                self.router.send_replace(Some(endpoint.clone()));
                self.dirty = true;
                return true;
            }
            SupervisorEvent::ModeActive { mode, .. } => self.session.mode = mode.clone(),
            _ => {}
        }
        match apply_to_nodes(&mut self.session.nodes, event) {
            Change::Nothing => false,
            Change::LastError => {
                self.dirty = true;
                false
            }
            Change::State => {
                self.dirty = true;
                true
            }
        }
    }

    fn flush(&mut self) {
        if !self.dirty {
            return;
        }
        self.dirty = false;
        self.last_write = Some(Instant::now());
        let text = match serde_json::to_string_pretty(&self.session) {
            Ok(text) => text,
            Err(_) => return,
        };
        match mecha10_runtime::write_atomically(&self.path, &text) {
            Ok(()) => self.failed = false,
            // Said once per episode: `status` and `topics` then cannot find the session, the
            // run itself goes on.
            Err(e) if !self.failed => {
                self.failed = true;
                eprintln!(
                    "mecha10: cannot write {SESSION_FILE}: {e} (`mecha10 status` and `mecha10 topics` will not find this session)"
                );
            }
            Err(_) => {}
        }
    }

    /// Ends the session: the file goes.
    pub(crate) fn finish(self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// What a reader finds.
#[derive(Debug)]
pub(crate) enum Found {
    /// A session whose process runs.
    Live(Session),
    /// A file left by a session whose process is gone.
    Stale(Session),
    /// No file.
    None,
}

/// Reads the session file of the project at `root`.
pub(crate) fn read(root: &Path) -> anyhow::Result<Found> {
    let path = root.join(SESSION_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Found::None),
        Err(e) => anyhow::bail!("cannot read {SESSION_FILE}: {e}"),
    };
    let session: Session = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{SESSION_FILE} is not a session file ({e}); remove it"))?;
    Ok(if mecha10_messaging::process_exists(session.pid) {
        Found::Live(session)
    } else {
        Found::Stale(session)
    })
}

/// The live session of the project at `root`, or an error saying there is none (naming a
/// file left by a session that is gone); `start` says how to start one.
pub(crate) fn live(root: &Path, start: &str) -> anyhow::Result<Session> {
    match read(root)? {
        Found::Live(session) => Ok(session),
        Found::Stale(s) => anyhow::bail!(
            "no session is running in {}: {SESSION_FILE} was left by `mecha10 {}` (pid {}), which is gone",
            root.display(),
            s.command,
            s.pid
        ),
        Found::None => anyhow::bail!("no session is running in {}: {start}", root.display()),
    }
}

/// Teleop's two inputs as a tool drives them (the dashboard's teleop pane, the web view):
/// commands for `@mecha10/teleop`'s sources and the e-stop.
pub(crate) struct Teleop {
    pub(crate) cmd: mecha10_messaging::Publisher,
    pub(crate) estop: mecha10_messaging::Publisher,
}

/// Declares [`Teleop`]'s publishers on `bus` as `name`, with the topics' default QoS, as
/// teleop's other sources have (the stop is reliable); `None` when the bus refuses.
pub(crate) async fn join_teleop(bus: &mecha10_messaging::Bus, name: &str) -> Option<Teleop> {
    use mecha10_core::messages::topics;
    let publisher = |path: &'static str| async move {
        let topic = mecha10_messaging::TopicPath::new(path).ok()?;
        let qos = mecha10_core::default_qos(&topic);
        bus.publisher_with(&topic, name, qos).await.ok()
    };
    let cmd = publisher(topics::TELEOP_CMD).await?;
    let estop = publisher(topics::TELEOP_ESTOP).await?;
    Some(Teleop { cmd, estop })
}

/// What [`viewer_bus`] found.
pub(crate) enum ViewerBus {
    /// The bus, joined now or before.
    Joined(mecha10_messaging::Bus),
    /// The join failed (said, after a second's pause): try again later.
    NotYet,
    /// The session's router is gone: nothing more to join.
    SessionOver,
}

/// The bus a viewer of the session (the web view's feed, the Foxglove server) reads: the one
/// kept in `slot`, else joined as a tool once the router is up, and kept there for next time.
/// `who` names the viewer in the warning a failed join gives.
pub(crate) async fn viewer_bus(
    slot: &std::sync::Mutex<Option<mecha10_messaging::Bus>>,
    network: &mecha10_messaging::NetworkConfig,
    router: &mut tokio::sync::watch::Receiver<Option<String>>,
    who: &str,
) -> ViewerBus {
    let endpoint = loop {
        if let Some(endpoint) = router.borrow().clone() {
            break endpoint;
        }
        if router.changed().await.is_err() {
            return ViewerBus::SessionOver;
        }
    };
    if let Some(bus) = slot.lock().ok().and_then(|b| b.clone()) {
        return ViewerBus::Joined(bus);
    }
    match join_as_tool(network, vec![endpoint]).await {
        Ok(bus) => {
            if let Ok(mut kept) = slot.lock() {
                *kept = Some(bus.clone());
            }
            ViewerBus::Joined(bus)
        }
        Err(e) => {
            tracing::warn!("{who}: cannot join the bus: {e}");
            tokio::time::sleep(Duration::from_secs(1)).await;
            ViewerBus::NotYet
        }
    }
}

/// Waits until `ready` holds, checking it whenever `changed` is notified (`notify_waiters`).
pub(crate) async fn until_notified(changed: &tokio::sync::Notify, ready: impl Fn() -> bool) {
    loop {
        let notified = changed.notified();
        tokio::pin!(notified);
        // Registered before `ready` is asked, so a change in between is not missed.
        notified.as_mut().enable();
        if ready() {
            return;
        }
        notified.await;
    }
}

/// Joins the bus at `endpoints` as the tools do (`topics`, `mode`, the dashboard): a zenoh
/// client, listening nowhere (the project's `listen` endpoints are the router's), without
/// shared memory, the rest of `network` as configured.
pub(crate) async fn join_as_tool(
    network: &mecha10_messaging::NetworkConfig,
    endpoints: Vec<String>,
) -> mecha10_messaging::Result<mecha10_messaging::Bus> {
    let network = mecha10_messaging::NetworkConfig {
        mode: mecha10_messaging::NetworkMode::Client,
        connect: endpoints,
        listen: Vec::new(),
        shared_memory: false,
        ..network.clone()
    };
    mecha10_messaging::Bus::connect(&network).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_become_the_node_table_and_the_file_goes_at_the_end() {
        let dir = tempfile::tempdir().unwrap();
        let mut recorder = Recorder::start(
            dir.path(),
            "dev",
            "dev",
            "dev",
            &["speaker".into(), "listener".into()],
        );
        recorder.observe(&SupervisorEvent::RouterUp {
            endpoint: "tcp/127.0.0.1:4000".into(),
        });
        recorder.observe(&SupervisorEvent::Started {
            node: "speaker".into(),
            pid: 42,
            restarts: 0,
        });
        recorder.observe(&SupervisorEvent::Output {
            node: "speaker".into(),
            line: " WARN something odd".into(),
        });
        recorder.observe(&SupervisorEvent::ConfigFailed {
            node: "listener".into(),
            message: "configs/x.json:1:2: bad\nthe last line".into(),
        });
        let Found::Live(session) = read(dir.path()).unwrap() else {
            panic!("a live session");
        };
        assert_eq!(session.router.as_deref(), Some("tcp/127.0.0.1:4000"));
        let speaker = &session.nodes["speaker"];
        assert_eq!((speaker.state.as_str(), speaker.pid), ("running", Some(42)));
        assert_eq!(speaker.last_error.as_deref(), Some("WARN something odd"));
        let listener = &session.nodes["listener"];
        assert_eq!(listener.state, "config failed");
        assert_eq!(listener.last_error.as_deref(), Some("the last line"));
        recorder.finish();
        assert!(matches!(read(dir.path()).unwrap(), Found::None));
    }

    #[test]
    fn a_file_whose_process_is_gone_is_stale() {
        let dir = tempfile::tempdir().unwrap();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        let session = Session {
            pid,
            command: "dev".into(),
            router: None,
            mode: "dev".into(),
            environment: "dev".into(),
            started_unix_ms: 0,
            nodes: BTreeMap::new(),
        };
        std::fs::create_dir_all(dir.path().join(".mecha10")).unwrap();
        std::fs::write(
            dir.path().join(SESSION_FILE),
            serde_json::to_string(&session).unwrap(),
        )
        .unwrap();
        assert!(matches!(read(dir.path()).unwrap(), Found::Stale(_)));
    }

    #[test]
    fn one_reading_of_the_events_gives_the_node_table() {
        let mut nodes = BTreeMap::new();
        let mode = SupervisorEvent::ModeActive {
            mode: "dev".into(),
            nodes: vec!["a".into(), "b".into()],
        };
        assert_eq!(apply_to_nodes(&mut nodes, &mode), Change::State);
        assert_eq!(nodes["a"].state, "starting");
        let started = SupervisorEvent::Started {
            node: "a".into(),
            pid: 7,
            restarts: 1,
        };
        assert_eq!(apply_to_nodes(&mut nodes, &started), Change::State);
        assert_eq!((nodes["a"].pid, nodes["a"].restarts), (Some(7), 1));
        let info = SupervisorEvent::Output {
            node: "a".into(),
            line: " INFO fine".into(),
        };
        assert_eq!(apply_to_nodes(&mut nodes, &info), Change::Nothing);
        let warning = SupervisorEvent::Output {
            node: "a".into(),
            line: " WARN hot".into(),
        };
        assert_eq!(apply_to_nodes(&mut nodes, &warning), Change::LastError);
        assert_eq!(nodes["a"].last_error.as_deref(), Some("WARN hot"));
        let config = SupervisorEvent::ConfigFailed {
            node: "b".into(),
            message: "configs/b.json:1:2\nexpected a number".into(),
        };
        apply_to_nodes(&mut nodes, &config);
        assert_eq!(nodes["b"].state, "config failed");
        assert_eq!(nodes["b"].last_error.as_deref(), Some("expected a number"));
        let only_a = SupervisorEvent::ModeActive {
            mode: "other".into(),
            nodes: vec!["a".into()],
        };
        apply_to_nodes(&mut nodes, &only_a);
        assert_eq!(nodes.keys().collect::<Vec<_>>(), ["a"]);
        assert_eq!(
            nodes["a"].pid,
            Some(7),
            "a node in both modes keeps its row"
        );
    }

    #[test]
    fn a_restarted_node_that_runs_healthy_clears_the_last_error_of_the_process_before() {
        let mut nodes = BTreeMap::new();
        let event =
            |e: SupervisorEvent, nodes: &mut BTreeMap<String, NodeState>| apply_to_nodes(nodes, &e);
        let started = |pid, restarts| SupervisorEvent::Started {
            node: "a".into(),
            pid,
            restarts,
        };
        let healthy = || SupervisorEvent::Healthy { node: "a".into() };
        let warn = |line: &str| SupervisorEvent::Output {
            node: "a".into(),
            line: line.into(),
        };
        event(started(7, 0), &mut nodes);
        event(warn(" WARN e-stop engaged"), &mut nodes);
        // Its own process's error stays through its being healthy.
        assert_eq!(event(healthy(), &mut nodes), Change::Nothing);
        assert_eq!(
            nodes["a"].last_error.as_deref(),
            Some("WARN e-stop engaged")
        );
        event(
            SupervisorEvent::Restarting {
                node: "a".into(),
                restart: 1,
                delay: Duration::ZERO,
            },
            &mut nodes,
        );
        event(started(8, 1), &mut nodes);
        assert_eq!(nodes["a"].restarts, 1);
        assert_eq!(
            nodes["a"].last_error.as_deref(),
            Some("WARN e-stop engaged"),
            "shown until the new process is healthy"
        );
        assert_eq!(event(healthy(), &mut nodes), Change::State);
        assert_eq!(nodes["a"].last_error, None);
        // An error the new process prints before it is healthy is its own: it stays.
        event(started(9, 2), &mut nodes);
        event(warn(" ERROR lost the port"), &mut nodes);
        event(healthy(), &mut nodes);
        assert_eq!(
            nodes["a"].last_error.as_deref(),
            Some("ERROR lost the port")
        );
    }
}
