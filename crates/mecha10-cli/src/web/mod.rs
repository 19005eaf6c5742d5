//! The live web view of `mecha10 dev` and `mecha10 run`: a page on `127.0.0.1` with the node
//! table, the behavior tree as it ticks, the arena from above, the camera with the vision
//! nodes' findings, the topics, the logs, teleop with an e-stop, and the mode buttons.
//!
//! - [`http`]: who may be served (Host, Origin, token) and the answers.
//! - [`server`]: the listener, the static page, and each page's WebSocket.
//! - [`feed`]: the bus side, subscribed only while a page is open.
//! - [`arena`]: the simulation's arena, as the page draws it.
//!
//! The [`Hub`] sits between them. The supervisor's events come in through the session
//! recorder ([`Hub::observe`]); the bus's through the feed. Each page has an [`Outbox`] of
//! the newest message of each kind, so a slow browser gets the latest state, never a queue
//! that grows. The protocol is in `PROTOCOL.md` beside this file.

mod arena;
pub(crate) use arena::godot;
mod feed;
pub(crate) mod http;
pub(crate) mod server;

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::{Arc, Mutex};

use mecha10_runtime::SupervisorEvent;
use serde_json::{json, Value};
use tokio::sync::Notify;

use crate::mode::Switcher;
use crate::session::{apply_to_nodes, Change, NodeState};
use crate::traffic::Rates;

/// The port the view is served on when neither `--web-port` nor mecha10.json's `web.port`
/// says; when it is taken, the next few are tried.
pub(crate) const DEFAULT_PORT: u16 = 8710;

/// Ports tried after [`DEFAULT_PORT`] when it is taken (another session, say).
const PORT_TRIES: u16 = 10;

/// Log lines kept for a page that opens later.
const BACKLOG: usize = 500;

/// Log lines a page may have waiting before the oldest go (and are counted).
const PAGE_LOG_ROOM: usize = 500;

/// Where and whether to serve, from the flags and mecha10.json.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct WebOptions {
    pub(crate) addr: IpAddr,
    pub(crate) port: u16,
    /// Whether the port was asked for (then it is not moved when taken).
    pub(crate) port_asked: bool,
    /// Whether to open the page in the system's browser (the environment's
    /// `godot.headless: false`, on an interactive terminal with a display).
    pub(crate) open_browser: bool,
}

/// What `--web-port`, `--web-listen` and `--no-web` said.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct WebFlags {
    pub(crate) port: Option<u16>,
    pub(crate) listen: Option<IpAddr>,
    pub(crate) off: bool,
}

/// Decides whether and where to serve: `--no-web` serves nothing; an environment whose
/// `godot.headless` is `true` (the template's production) serves nothing unless a flag or
/// mecha10.json's `web` section asks; otherwise the view is served.
pub(crate) fn options(
    flags: WebFlags,
    section: &mecha10_project::WebSection,
    godot_headless: Option<bool>,
    interactive: bool,
) -> Option<WebOptions> {
    if flags.off || section.enabled == Some(false) {
        return None;
    }
    let asked = flags.port.is_some() || flags.listen.is_some() || section.enabled == Some(true);
    if godot_headless == Some(true) && !asked {
        return None;
    }
    let port = flags.port.or(section.port);
    Some(WebOptions {
        addr: flags
            .listen
            .or(section.listen)
            .unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST)),
        port: port.unwrap_or(DEFAULT_PORT),
        port_asked: port.is_some(),
        open_browser: godot_headless == Some(false) && interactive && has_display(),
    })
}

fn has_display() -> bool {
    cfg!(target_os = "macos")
        || std::env::var_os("DISPLAY").is_some_and(|d| !d.is_empty())
        || std::env::var_os("WAYLAND_DISPLAY").is_some_and(|d| !d.is_empty())
}

/// What the session tells the view once, at the start.
pub(crate) struct SessionInfo {
    pub(crate) project: String,
    pub(crate) command: &'static str,
    pub(crate) mode: String,
    pub(crate) default_mode: String,
    pub(crate) modes: BTreeMap<String, Vec<String>>,
    pub(crate) environment: mecha10_core::config::Environment,
    /// The arena view's size in CSS pixels ([`godot`]).
    pub(crate) viewport: (u32, u32),
    pub(crate) nodes: Vec<String>,
    pub(crate) network: mecha10_messaging::NetworkConfig,
    pub(crate) router: tokio::sync::watch::Receiver<Option<String>>,
    pub(crate) switcher: Arc<Switcher>,
}

/// The served view: its URL, and the hub the session feeds.
pub(crate) struct Web {
    pub(crate) url: String,
    pub(crate) hub: Arc<Hub>,
}

/// Starts the view; `Err` says why it could not be (the session goes on without it).
pub(crate) async fn start(options: WebOptions, info: SessionInfo) -> anyhow::Result<Web> {
    let (listener, port) = server::bind(options.addr, options.port, options.port_asked).await?;
    let token = (!options.addr.is_loopback()).then(new_token);
    let shown_host = match options.addr {
        a if a.is_unspecified() => http::hostname().unwrap_or_else(|| "127.0.0.1".into()),
        IpAddr::V6(a) => format!("[{a}]"),
        a => a.to_string(),
    };
    let url = match &token {
        Some(t) => format!("http://{shown_host}:{port}/?token={t}"),
        None => format!("http://{shown_host}:{port}/"),
    };
    let hub = Arc::new(Hub::new(&info));
    let guard = http::Guard {
        port,
        token,
        hostnames: http::hostname().into_iter().collect(),
    };
    tokio::spawn(server::serve(listener, guard, hub.clone()));
    tokio::spawn(feed::run(
        hub.clone(),
        info.network.clone(),
        info.router.clone(),
    ));
    if options.open_browser {
        open_in_browser(&url);
    }
    Ok(Web { url, hub })
}

/// 128 random bits, hex: the token a listener beyond loopback requires.
fn new_token() -> String {
    use std::io::Read as _;
    let mut bytes = [0u8; 16];
    let read = std::fs::File::open("/dev/urandom").and_then(|mut f| f.read_exact(&mut bytes));
    if read.is_err() {
        // Without /dev/urandom (not Linux or macOS): the clock and the pid, hashed.
        use sha2::Digest as _;
        let seed = format!("{:?}{}", std::time::SystemTime::now(), std::process::id());
        bytes.copy_from_slice(&sha2::Sha256::digest(seed.as_bytes())[..16]);
    }
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Opens `url` with the system's opener; says where the page is when there is none.
fn open_in_browser(url: &str) {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else {
        "xdg-open"
    };
    let started = std::process::Command::new(opener)
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    if started.is_err() {
        eprintln!("mecha10: cannot open a browser ({opener} not found); open {url}");
    }
}

/// The newest message of each kind waiting for one page, and its log lines.
#[derive(Debug, Default)]
pub(crate) struct Outbox {
    /// Keyed messages in first-queued order; a newer one of the same key replaces it.
    slots: Vec<(String, String)>,
    logs: VecDeque<(String, String)>,
    dropped_logs: u64,
}

impl Outbox {
    fn put(&mut self, key: &str, message: String) {
        match self.slots.iter_mut().find(|(k, _)| k == key) {
            Some(slot) => slot.1 = message,
            None => self.slots.push((key.to_owned(), message)),
        }
    }

    fn log(&mut self, node: &str, line: &str) {
        if self.logs.len() == PAGE_LOG_ROOM {
            self.logs.pop_front();
            self.dropped_logs += 1;
        }
        self.logs.push_back((node.to_owned(), line.to_owned()));
    }

    /// Everything waiting, as text frames; empties the box.
    pub(crate) fn take(&mut self) -> Vec<String> {
        let mut out: Vec<String> = self.slots.drain(..).map(|(_, m)| m).collect();
        if !self.logs.is_empty() {
            let lines: Vec<&(String, String)> = self.logs.iter().collect();
            out.push(
                json!({"type": "logs", "lines": lines, "dropped": self.dropped_logs}).to_string(),
            );
            self.logs.clear();
            self.dropped_logs = 0;
        }
        out
    }
}

/// One open page.
#[derive(Debug, Default)]
pub(crate) struct Page {
    pub(crate) outbox: Mutex<Outbox>,
    pub(crate) ready: Notify,
    /// The topic this page asked to echo.
    pub(crate) echo: Mutex<Option<String>>,
    /// When its last echo went out, for the 10-a-second cap.
    pub(crate) last_echo: Mutex<Option<std::time::Instant>>,
}

impl Page {
    pub(crate) fn put(&self, key: &str, message: String) {
        if let Ok(mut outbox) = self.outbox.lock() {
            outbox.put(key, message);
        }
        self.ready.notify_one();
    }
}

/// What the session knows, shared by the pages, the feed and the supervisor's printer.
pub(crate) struct Hub {
    hello: Mutex<Value>,
    state: Mutex<HubState>,
    pages: Mutex<Vec<Arc<Page>>>,
    /// Woken when a page opens or closes.
    pub(crate) pages_changed: Notify,
    pub(crate) switcher: Arc<Switcher>,
    root: std::path::PathBuf,
    environment: mecha10_core::config::Environment,
    /// The arena, read when the first page opens (a mode without the bridge shows none).
    arena: Mutex<Option<Value>>,
    /// The bus, once the feed has joined it (for the pages' teleop).
    pub(crate) bus: Mutex<Option<mecha10_messaging::Bus>>,
}

#[derive(Default)]
struct HubState {
    mode: String,
    nodes: BTreeMap<String, NodeState>,
    rates: HashMap<String, Rates>,
    backlog: VecDeque<(String, String)>,
    /// The newest message of each of the view's own topics, for a page that opens later.
    latest: BTreeMap<String, String>,
}

impl Hub {
    fn new(info: &SessionInfo) -> Hub {
        let hello = json!({
            "type": "hello",
            "project": info.project,
            "command": info.command,
            "mode": info.mode,
            "default_mode": info.default_mode,
            "modes": info.modes,
            "environment": info.environment.as_str(),
            "viewport": [info.viewport.0, info.viewport.1],
            "arena": null,
        });
        Hub {
            hello: Mutex::new(hello),
            state: Mutex::new(HubState {
                mode: info.mode.clone(),
                nodes: crate::session::starting_nodes(&info.nodes),
                ..Default::default()
            }),
            pages: Mutex::new(Vec::new()),
            pages_changed: Notify::new(),
            switcher: info.switcher.clone(),
            root: info.switcher.project.root.clone(),
            environment: info.environment,
            arena: Mutex::new(None),
            bus: Mutex::new(None),
        }
    }

    /// Takes in one supervisor event (called by the session recorder, for every event).
    pub(crate) fn observe(&self, event: &SupervisorEvent) {
        let Ok(mut state) = self.state.lock() else {
            return;
        };
        let mut nodes_changed = false;
        match event {
            SupervisorEvent::Output { node, line } => {
                if state.backlog.len() == BACKLOG {
                    state.backlog.pop_front();
                }
                state.backlog.push_back((node.clone(), line.clone()));
                for page in self.pages() {
                    if let Ok(mut outbox) = page.outbox.lock() {
                        outbox.log(node, line);
                    }
                    page.ready.notify_one();
                }
            }
            SupervisorEvent::ModeActive { mode, nodes } => {
                state.mode = mode.clone();
                let message = json!({"type": "mode", "mode": mode, "nodes": nodes}).to_string();
                if let Ok(mut hello) = self.hello.lock() {
                    hello["mode"] = json!(mode);
                }
                self.broadcast("mode", &message);
            }
            _ => {}
        }
        if apply_to_nodes(&mut state.nodes, event) != Change::Nothing {
            nodes_changed = true;
        }
        if nodes_changed {
            let message = nodes_message(&state);
            drop(state);
            self.broadcast("nodes", &message);
        }
    }

    /// Takes in the nodes' message rates.
    pub(crate) fn on_rates(&self, rates: HashMap<String, Rates>) {
        let Ok(mut state) = self.state.lock() else {
            return;
        };
        state.rates = rates;
        let message = nodes_message(&state);
        drop(state);
        self.broadcast("nodes", &message);
    }

    /// The newest message of one of the view's topics, to every page and for later ones.
    pub(crate) fn on_topic(&self, key: &str, message: String) {
        if let Ok(mut state) = self.state.lock() {
            state.latest.insert(key.to_owned(), message.clone());
        }
        self.broadcast(key, &message);
    }

    pub(crate) fn broadcast(&self, key: &str, message: &str) {
        for page in self.pages() {
            page.put(key, message.to_owned());
        }
    }

    pub(crate) fn pages(&self) -> Vec<Arc<Page>> {
        self.pages.lock().map(|p| p.clone()).unwrap_or_default()
    }

    pub(crate) fn page_count(&self) -> usize {
        self.pages.lock().map(|p| p.len()).unwrap_or(0)
    }

    /// A new page, its outbox holding what it needs first: hello, the node table, the log
    /// backlog, and the latest of each of the view's topics.
    pub(crate) fn open_page(&self) -> Arc<Page> {
        let page = Arc::new(Page::default());
        {
            let mut arena = self.arena.lock().unwrap_or_else(|e| e.into_inner());
            if arena.is_none() {
                *arena = Some(arena::load(&self.root, self.environment).unwrap_or(Value::Null));
            }
            let mut hello = self.hello.lock().map(|h| h.clone()).unwrap_or(Value::Null);
            hello["arena"] = arena.clone().unwrap_or(Value::Null);
            page.put("hello", hello.to_string());
        }
        if let Ok(state) = self.state.lock() {
            page.put("nodes", nodes_message(&state));
            if let Ok(mut outbox) = page.outbox.lock() {
                for (node, line) in &state.backlog {
                    outbox.log(node, line);
                }
            }
            for (key, message) in &state.latest {
                page.put(key, message.clone());
            }
            // Registered under the state's lock: no event falls between the snapshot and
            // the page's first update.
            if let Ok(mut pages) = self.pages.lock() {
                pages.push(page.clone());
            }
        }
        self.pages_changed.notify_waiters();
        page
    }

    pub(crate) fn close_page(&self, page: &Arc<Page>) {
        if let Ok(mut pages) = self.pages.lock() {
            pages.retain(|p| !Arc::ptr_eq(p, page));
        }
        self.pages_changed.notify_waiters();
    }
}

fn nodes_message(state: &HubState) -> String {
    let rows: Vec<Value> = state
        .nodes
        .iter()
        .map(|(name, n)| {
            let rates = crate::traffic::for_node(&state.rates, name);
            json!({
                "name": name,
                "state": n.state,
                "pid": n.pid,
                "restarts": n.restarts,
                "rx": rates.map(|r| r.received),
                "tx": rates.map(|r| r.published),
                "blocked": rates.map(|r| r.blocked),
                "error": n.last_error,
            })
        })
        .collect();
    json!({"type": "nodes", "nodes": rows}).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(enabled: Option<bool>, port: Option<u16>) -> mecha10_project::WebSection {
        mecha10_project::WebSection {
            enabled,
            port,
            listen: None,
        }
    }

    #[test]
    fn the_view_is_served_unless_turned_off_or_headless_and_not_asked() {
        let none = WebFlags::default();
        let served = options(none, &section(None, None), None, false).expect("served");
        assert_eq!(served.addr, IpAddr::V4(Ipv4Addr::LOCALHOST));
        assert_eq!((served.port, served.port_asked), (DEFAULT_PORT, false));
        assert!(!served.open_browser);
        let off = WebFlags { off: true, ..none };
        assert_eq!(options(off, &section(None, None), None, true), None);
        assert_eq!(options(none, &section(Some(false), None), None, true), None);
        // production's `godot.headless: true` serves nothing unless asked ...
        assert_eq!(options(none, &section(None, None), Some(true), true), None);
        let asked = WebFlags {
            port: Some(0),
            ..none
        };
        let by_flag = options(asked, &section(None, None), Some(true), true).expect("asked");
        assert_eq!((by_flag.port, by_flag.port_asked), (0, true));
        assert!(options(none, &section(Some(true), None), Some(true), true).is_some());
        // ... and the flag's port wins over the file's.
        let both = options(asked, &section(None, Some(9000)), None, false).unwrap();
        assert_eq!(both.port, 0);
        let file = options(none, &section(None, Some(9000)), None, false).unwrap();
        assert_eq!((file.port, file.port_asked), (9000, true));
        // `headless: false` opens a browser only on an interactive terminal.
        let quiet = options(none, &section(None, None), Some(false), false).unwrap();
        assert!(!quiet.open_browser);
    }

    #[test]
    fn an_outbox_keeps_the_newest_of_each_kind_in_first_queued_order() {
        let mut outbox = Outbox::default();
        outbox.put("hello", "h".into());
        outbox.put("topic /odom", "odom 1".into());
        outbox.put("nodes", "n".into());
        outbox.put("topic /odom", "odom 2".into());
        assert_eq!(outbox.take(), ["h", "odom 2", "n"]);
        assert!(outbox.take().is_empty());
    }

    #[test]
    fn a_slow_page_loses_its_oldest_log_lines_and_is_told_how_many() {
        let mut outbox = Outbox::default();
        for i in 0..PAGE_LOG_ROOM + 3 {
            outbox.log("speaker", &format!("line {i}"));
        }
        let frames = outbox.take();
        assert_eq!(frames.len(), 1);
        let logs: Value = serde_json::from_str(&frames[0]).unwrap();
        assert_eq!(logs["dropped"], 3);
        let lines = logs["lines"].as_array().unwrap();
        assert_eq!(lines.len(), PAGE_LOG_ROOM);
        assert_eq!(lines[0], json!(["speaker", "line 3"]));
    }
}
