//! What the dashboard shows and what its keys do, without a terminal: the supervisor's events
//! go in, key presses come out as [`Action`]s.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::time::Duration;

use mecha10_core::messages::{Odometry, TeleopStatus};
use mecha10_runtime::SupervisorEvent;

use crate::session::{Change, NodeState};
use crate::traffic::Rates;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

use super::hold::KeyHold;

/// Log lines kept for the log pane.
const LOG_LINES: usize = 5000;

/// Teleop's speeds for the keys: m/s forward, rad/s turning.
pub(crate) const TELEOP_LINEAR: f64 = 0.3;
pub(crate) const TELEOP_ANGULAR: f64 = 1.0;

/// The key line outside the teleop pane. `s` means backwards inside it, so the line says so.
pub(crate) const KEYS: &str =
    "s simulation  t teleop (its s: backwards)  x default mode  r restart  q quit";
/// The key line while the teleop pane has the keys.
pub(crate) const TELEOP_KEYS: &str =
    "teleop: hold w/a/s/d or arrows to drive (s backwards, not simulation), space stops, e e-stop, Esc leaves";

/// What a key asks for.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Action {
    /// Switch the session to this mode.
    SwitchMode(String),
    /// Restart this node.
    Restart(String),
    /// Drive: a teleop command from the keyboard source.
    Drive { linear: f64, angular: f64 },
    /// Engage (`true`) or release the e-stop.
    EStop(bool),
    /// Stop everything and leave.
    Quit,
}

/// The dashboard's state.
#[derive(Debug, Default)]
pub(crate) struct Dashboard {
    pub(crate) mode: String,
    pub(crate) default_mode: String,
    pub(crate) environment: String,
    pub(crate) router: Option<String>,
    /// The node table, as the session file keeps it.
    pub(crate) nodes: BTreeMap<String, NodeState>,
    /// Each row's messages a second in and out, once its node has answered twice.
    pub(crate) rates: HashMap<String, Rates>,
    pub(crate) logs: VecDeque<(String, String)>,
    /// The row selected in the node table.
    pub(crate) selected: usize,
    /// Whether the log pane follows the selected node only.
    pub(crate) follow_selected: bool,
    /// Whether the teleop pane has the keys.
    pub(crate) teleop: bool,
    pub(crate) estop: bool,
    /// The drive key held, and its command.
    pub(crate) hold: KeyHold,
    /// What teleop last said: who drives, the e-stop.
    pub(crate) teleop_status: Option<TeleopStatus>,
    /// The latest `/odom`: what the motor (or the simulated rover) actually does.
    pub(crate) odom: Option<Odometry>,
    /// The modes of the project and their nodes' short names, for the keys' availability.
    pub(crate) modes: BTreeMap<String, Vec<String>>,
    /// A line for the status bar: what the last key did.
    pub(crate) note: String,
    /// Whether something changed since the last draw.
    pub(crate) dirty: bool,
    /// Whether the mode runs the simulation bridge: the simulation pane is then shown.
    pub(crate) wants_sim: bool,
    /// The simulation pane's content, once loaded.
    pub(crate) sim: Option<super::sim::SimView>,
    /// The web view's URL, when it is served.
    pub(crate) web_url: Option<String>,
}

impl Dashboard {
    pub(crate) fn new(
        mode: &str,
        default_mode: &str,
        environment: &str,
        nodes: &[String],
        modes: BTreeMap<String, Vec<String>>,
    ) -> Dashboard {
        Dashboard {
            mode: mode.to_owned(),
            default_mode: default_mode.to_owned(),
            environment: environment.to_owned(),
            nodes: crate::session::starting_nodes(nodes),
            modes,
            note: KEYS.into(),
            dirty: true,
            ..Default::default()
        }
    }

    /// The selected node's name.
    pub(crate) fn selected_node(&self) -> Option<&str> {
        self.nodes.keys().nth(self.selected).map(String::as_str)
    }

    /// Takes in the nodes' message rates; marks the screen for a redraw when one shows
    /// differently. A row's node is the one of that name, with or without its scope
    /// (`@mecha10/speaker` is the node `speaker`).
    pub(crate) fn on_rates(&mut self, rates: &HashMap<String, Rates>) {
        let shown = |r: Option<&Rates>| {
            r.map(|r| {
                (
                    crate::traffic::show(Some(r.received)),
                    crate::traffic::show(Some(r.published)),
                    r.blocked,
                )
            })
        };
        let mut now = HashMap::new();
        for name in self.nodes.keys() {
            if let Some(r) = crate::traffic::for_node(rates, name) {
                now.insert(name.clone(), *r);
            }
        }
        if self
            .nodes
            .keys()
            .any(|n| shown(now.get(n)) != shown(self.rates.get(n)))
        {
            self.dirty = true;
        }
        self.rates = now;
    }

    /// Takes in one supervisor event.
    pub(crate) fn on_event(&mut self, event: &SupervisorEvent) {
        // Only ever set here: a redraw still owed for something else is not cancelled.
        if crate::session::apply_to_nodes(&mut self.nodes, event) != Change::Nothing {
            self.dirty = true;
        }
        match event {
            SupervisorEvent::RouterUp { endpoint } => {
                self.router = Some(endpoint.clone());
                self.dirty = true;
            }
            SupervisorEvent::ModeActive { mode, nodes } => {
                self.mode = mode.clone();
                self.wants_sim = nodes.iter().any(|n| n == "simulation-bridge");
                if !self.wants_sim {
                    self.sim = None;
                }
                self.selected = self.selected.min(self.nodes.len().saturating_sub(1));
                if !self.nodes.contains_key("teleop") {
                    self.teleop = false;
                    self.hold = KeyHold::default();
                    self.teleop_status = None;
                    self.odom = None;
                }
            }
            SupervisorEvent::ConfigFailed { node, message } => {
                self.log(
                    "mecha10",
                    &format!("{node} failed on its config: {message}"),
                );
            }
            SupervisorEvent::Output { node, line } => {
                self.log(node, line.trim_start());
                self.dirty = true;
            }
            SupervisorEvent::Stopping { reason } => {
                self.log("mecha10", &format!("stopping: {reason}"));
                self.dirty = true;
            }
            _ => {}
        }
    }

    fn log(&mut self, node: &str, line: &str) {
        if self.logs.len() == LOG_LINES {
            self.logs.pop_front();
        }
        self.logs.push_back((node.to_owned(), line.to_owned()));
    }

    /// The log lines the pane shows: every node's, or the selected one's.
    pub(crate) fn visible_logs(&self) -> impl DoubleEndedIterator<Item = &(String, String)> {
        let only = self
            .follow_selected
            .then(|| self.selected_node().map(str::to_owned))
            .flatten();
        self.logs
            .iter()
            .filter(move |(n, _)| only.as_ref().is_none_or(|o| o == n))
    }

    /// What a key does at `now` (on the dashboard's clock). The teleop pane, while it has
    /// focus, takes its keys first (its `s` drives backwards); `Esc` gives them back.
    pub(crate) fn on_key(&mut self, key: KeyEvent, now: Duration) -> Vec<Action> {
        self.dirty = true;
        if key.kind == KeyEventKind::Release {
            // Only terminals that report releases send these: they end a hold at once.
            self.dirty = false;
            return drive_to(self.hold.key_released(key.code));
        }
        let ctrl_c =
            key.code == KeyCode::Char('c') && key.modifiers.contains(KeyModifiers::CONTROL);
        if ctrl_c {
            return vec![Action::Quit];
        }
        if self.teleop {
            return self.teleop_key(key.code, now);
        }
        match key.code {
            KeyCode::Char('q') => vec![Action::Quit],
            KeyCode::Char('s') => self.switch("simulation"),
            KeyCode::Char('t') => match self.teleop_mode() {
                Some(mode) => {
                    let actions = if mode == self.mode {
                        vec![]
                    } else {
                        self.switch(&mode)
                    };
                    self.teleop = true;
                    self.note = TELEOP_KEYS.into();
                    actions
                }
                None => {
                    self.note = "this project has no mode that runs @mecha10/teleop".into();
                    vec![]
                }
            },
            KeyCode::Char('x') => {
                let default = self.default_mode.clone();
                self.switch(&default)
            }
            KeyCode::Char('r') => match self.selected_node() {
                Some(node) => {
                    let node = node.to_owned();
                    self.note = format!("restarting {node}");
                    vec![Action::Restart(node)]
                }
                None => vec![],
            },
            KeyCode::Char('f') => {
                self.follow_selected = !self.follow_selected;
                vec![]
            }
            KeyCode::Up | KeyCode::Char('k') => {
                self.selected = self.selected.saturating_sub(1);
                vec![]
            }
            KeyCode::Down | KeyCode::Char('j') => {
                self.selected = (self.selected + 1).min(self.nodes.len().saturating_sub(1));
                vec![]
            }
            _ => {
                self.dirty = false;
                vec![]
            }
        }
    }

    /// The mode `t` drives in: this one if it runs teleop; from a simulation, a mode that
    /// runs teleop and the simulation bridge both (so the simulated rover is what moves);
    /// else the `teleop` mode, or any that runs teleop.
    fn teleop_mode(&self) -> Option<String> {
        let runs = |mode: &str, node: &str| {
            self.modes
                .get(mode)
                .is_some_and(|nodes| nodes.iter().any(|n| n == node))
        };
        if runs(&self.mode, "teleop") {
            return Some(self.mode.clone());
        }
        let with = |also: Option<&str>| {
            self.modes
                .keys()
                .find(|m| runs(m, "teleop") && also.is_none_or(|other| runs(m, other)))
                .cloned()
        };
        if runs(&self.mode, "simulation-bridge") {
            if let Some(mode) = with(Some("simulation-bridge")) {
                return Some(mode);
            }
        }
        if runs("teleop", "teleop") {
            return Some("teleop".into());
        }
        with(None)
    }

    /// What the teleop pane sends at `now`: a held command renewed, or its release.
    pub(crate) fn on_tick(&mut self, now: Duration) -> Vec<Action> {
        let actions = drive_to(self.hold.due(now));
        if !actions.is_empty() {
            self.dirty = true;
        }
        actions
    }

    /// When [`Dashboard::on_tick`] next has something to do.
    pub(crate) fn next_tick(&self) -> Option<Duration> {
        self.hold.next_wake()
    }

    fn switch(&mut self, mode: &str) -> Vec<Action> {
        if self.mode == mode {
            self.note = format!("already in mode `{mode}`");
            return vec![];
        }
        if !self.modes.contains_key(mode) {
            self.note = format!("this project has no `{mode}` mode");
            return vec![];
        }
        self.note = format!("switching to mode `{mode}`");
        vec![Action::SwitchMode(mode.to_owned())]
    }

    fn teleop_key(&mut self, code: KeyCode, now: Duration) -> Vec<Action> {
        let stop = Action::Drive {
            linear: 0.0,
            angular: 0.0,
        };
        let command = match code {
            KeyCode::Char('w') | KeyCode::Up => (TELEOP_LINEAR, 0.0),
            KeyCode::Char('s') | KeyCode::Down => (-TELEOP_LINEAR, 0.0),
            KeyCode::Char('a') | KeyCode::Left => (0.0, TELEOP_ANGULAR),
            KeyCode::Char('d') | KeyCode::Right => (0.0, -TELEOP_ANGULAR),
            KeyCode::Esc => {
                self.hold.release();
                self.teleop = false;
                self.note = KEYS.into();
                return vec![stop];
            }
            // Stop at once, whether a key was held or not.
            KeyCode::Char(' ') => {
                self.hold.release();
                return vec![stop];
            }
            KeyCode::Char('e') => {
                self.hold.release();
                self.estop = !self.estop;
                return vec![Action::EStop(self.estop)];
            }
            _ => {
                self.dirty = false;
                return vec![];
            }
        };
        drive_to(self.hold.press(code, command, now))
    }

    /// Takes in teleop's status.
    pub(crate) fn on_teleop_status(&mut self, status: TeleopStatus) {
        if self.teleop {
            self.estop = status.estop;
            self.dirty = true;
        }
        self.teleop_status = Some(status);
    }

    /// Takes in one `/odom`; redraws when the pane shows it differently.
    pub(crate) fn on_odom(&mut self, odom: Odometry) {
        let shown = |o: &Odometry| odom_line(Some(o));
        if self.teleop && self.odom.as_ref().map(shown) != Some(shown(&odom)) {
            self.dirty = true;
        }
        self.odom = Some(odom);
    }
}

/// The pane's reading of `/odom`: what the robot actually does.
pub(crate) fn odom_line(odom: Option<&Odometry>) -> String {
    match odom {
        Some(o) => format!(
            "actual (/odom): linear {:+.2} m/s  angular {:+.2} rad/s  x {:+.2} y {:+.2} θ {:+.2}",
            o.linear_vel, o.angular_vel, o.x, o.y, o.theta
        ),
        None => "actual (/odom): nothing yet (the motor or the simulation bridge sends it)".into(),
    }
}

/// A drive action for what the hold says to send.
fn drive_to(velocity: Option<super::hold::Velocity>) -> Vec<Action> {
    velocity
        .map(|(linear, angular)| Action::Drive { linear, angular })
        .into_iter()
        .collect()
}
