//! The arbitration itself, without the bus: which source drives at a given time.

use std::time::Duration;

use mecha10_core::messages::{TeleopSourceStatus, TeleopStatus, Twist};

use super::SourceConfig;

/// One source and when it was last heard.
#[derive(Debug)]
struct Source {
    config: SourceConfig,
    last: Option<(Duration, Twist)>,
}

impl Source {
    fn live_at(&self, now: Duration) -> bool {
        self.last
            .is_some_and(|(at, _)| now.saturating_sub(at) < self.config.timeout_secs.duration())
    }
}

/// What the mux says should be on the motor's input now.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Decision {
    /// The velocity to send.
    pub(crate) output: Twist,
    /// The index (into the priority-ordered sources) of the source that drives.
    pub(crate) active: Option<usize>,
    /// Whether the e-stop holds the robot.
    pub(crate) estop: bool,
}

/// Sources in priority order, highest first, with the e-stop latch.
#[derive(Debug)]
pub(crate) struct Mux {
    sources: Vec<Source>,
    estop: bool,
}

impl Mux {
    /// A mux over `sources`, any order; ties in priority were refused by the config check.
    pub(crate) fn new(mut sources: Vec<SourceConfig>) -> Mux {
        sources.sort_by_key(|s| std::cmp::Reverse(s.priority));
        Mux {
            sources: sources
                .into_iter()
                .map(|config| Source { config, last: None })
                .collect(),
            estop: false,
        }
    }

    /// The index of the source called `name`.
    pub(crate) fn index_of(&self, name: &str) -> Option<usize> {
        self.sources.iter().position(|s| s.config.name == name)
    }

    /// The configs, highest priority first.
    pub(crate) fn sources(&self) -> impl Iterator<Item = &SourceConfig> {
        self.sources.iter().map(|s| &s.config)
    }

    /// Source `index` said `twist` at `now`.
    pub(crate) fn command(&mut self, index: usize, now: Duration, twist: Twist) {
        if let Some(source) = self.sources.get_mut(index) {
            source.last = Some((now, twist));
        }
    }

    /// Engages or releases the e-stop. A release forgets every source's last command, so that
    /// the robot moves again only on a command given after the release, never on a stale one.
    pub(crate) fn set_estop(&mut self, engaged: bool) {
        if self.estop && !engaged {
            for source in &mut self.sources {
                source.last = None;
            }
        }
        self.estop = engaged;
    }

    /// Whether the e-stop is engaged.
    pub(crate) fn estop(&self) -> bool {
        self.estop
    }

    /// Who drives at `now`: the e-stop, else the live source with the highest priority, else
    /// nobody (zero).
    pub(crate) fn decide(&self, now: Duration) -> Decision {
        if self.estop {
            return Decision {
                output: Twist::ZERO,
                active: None,
                estop: true,
            };
        }
        let active = self.sources.iter().position(|s| s.live_at(now));
        let output = active
            .and_then(|i| self.sources[i].last)
            .map_or(Twist::ZERO, |(_, twist)| twist);
        Decision {
            output,
            active,
            estop: false,
        }
    }

    /// Which sources are live at `now`, as one bit each (priority order).
    pub(crate) fn liveness(&self, now: Duration) -> Vec<bool> {
        self.sources.iter().map(|s| s.live_at(now)).collect()
    }

    /// The next time after `now` at which a live source times out.
    pub(crate) fn next_expiry(&self, now: Duration) -> Option<Duration> {
        self.sources
            .iter()
            .filter(|s| s.live_at(now))
            .filter_map(|s| s.last.map(|(at, _)| at + s.config.timeout_secs.duration()))
            .min()
    }

    /// The status message at `now`, for a mux whose last output was `output`.
    pub(crate) fn status(&self, now: Duration, output: Twist) -> TeleopStatus {
        let decision = self.decide(now);
        TeleopStatus {
            timestamp: now.as_secs_f64(),
            active: decision.active.map(|i| self.sources[i].config.name.clone()),
            estop: self.estop,
            output,
            sources: self
                .sources
                .iter()
                .map(|s| TeleopSourceStatus {
                    name: s.config.name.clone(),
                    priority: s.config.priority,
                    live: s.live_at(now),
                    last_heard_secs: s.last.map(|(at, _)| now.saturating_sub(at).as_secs_f64()),
                })
                .collect(),
        }
    }
}
