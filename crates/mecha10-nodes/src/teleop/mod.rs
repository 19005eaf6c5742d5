//! `@mecha10/teleop`: arbitrates velocity commands from several sources, in the manner of
//! ROS 2's `twist_mux`.
//!
//! Every source has a name, a priority and a timeout. Commands arrive on `cmd`
//! (`/teleop/cmd`) as [`TeleopCommand`]s naming their source, or as plain [`Twist`]s on a
//! source's own `topic` when its config gives one. The source with the highest priority that
//! was heard within its timeout drives `cmd_vel` (`/motor/cmd_vel`):
//!
//! - while a source drives, a new command of it is forwarded at once, and the latest is
//!   repeated every `1 / rate_hz` so a motor watchdog stays fed between commands;
//! - when no source is live any more, zero is sent once, then nothing until a source speaks,
//!   so that another controller may drive the motor while teleop is idle;
//! - `estop` (`/teleop/estop`, [`EStop`]) `{"engaged": true}` sends zero at once and every
//!   `1 / rate_hz` until `{"engaged": false}`, whatever the sources say. A release forgets
//!   every source's last command: the robot moves again only on a command sent after it.
//!
//! `status` (`/teleop/status`, [`TeleopStatus`]) is published whenever the driving source, the
//! e-stop or any source's liveness changes, and every `status_interval_secs`.

mod mux;
#[cfg(test)]
mod tests;

use std::collections::BTreeSet;
use std::path::Path;

use mecha10_core::bounded::{Hz, Interval};
use mecha10_core::config::Environment;
use mecha10_core::messages::{topics, EStop, TeleopCommand, Twist};
use mecha10_core::messaging::TopicPath;
use mecha10_core::prelude::*;
use tokio::sync::mpsc;

use self::mux::Mux;

/// One velocity source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SourceConfig {
    /// The name commands on `/teleop/cmd` give as `source`.
    pub name: String,
    /// The highest live priority drives; no two sources share one.
    pub priority: u32,
    /// Seconds after its last command that a source stops driving, 0.001 to 604800;
    /// default 0.5.
    #[serde(default = "default_source_timeout")]
    pub timeout_secs: Interval,
    /// A topic of plain [`Twist`]s that count as this source's commands, beside `/teleop/cmd`
    /// (e.g. `/teleop/behavior` for a behavior tree's `move` and `wander` nodes); default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topic: Option<String>,
}

fn default_source_timeout() -> Interval {
    Interval::literal(0.5)
}

impl SourceConfig {
    fn new(name: &str, priority: u32, timeout_secs: f64) -> SourceConfig {
        SourceConfig {
            name: name.to_owned(),
            priority,
            timeout_secs: Interval::new(timeout_secs).unwrap_or_else(|_| default_source_timeout()),
            topic: None,
        }
    }
}

/// Config of teleop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeleopConfig {
    /// The sources; default keyboard (100), joystick (80), llm (50, 1 s timeout), behavior
    /// (10), each with a 0.5 s timeout unless said.
    pub sources: Vec<SourceConfig>,
    /// How often the driving command (or the e-stop's zero) is repeated, 0.001 to 1000 Hz;
    /// default 20.
    pub rate_hz: Hz,
    /// Seconds between status messages when nothing changes, 0.001 to 604800; default 1.
    pub status_interval_secs: Interval,
    /// `subscribes: cmd, estop`; `publishes: cmd_vel, status`.
    pub topics: TopicsConfig,
}

impl Default for TeleopConfig {
    fn default() -> Self {
        TeleopConfig {
            sources: vec![
                SourceConfig::new("keyboard", 100, 0.5),
                SourceConfig::new("joystick", 80, 0.5),
                SourceConfig::new("llm", 50, 1.0),
                SourceConfig::new("behavior", 10, 0.5),
            ],
            rate_hz: Hz::literal(20.0),
            status_interval_secs: Interval::literal(1.0),
            topics: TopicsConfig::new(
                &[
                    ("cmd_vel", topics::CMD_VEL),
                    ("status", topics::TELEOP_STATUS),
                ],
                &[("cmd", topics::TELEOP_CMD), ("estop", topics::TELEOP_ESTOP)],
            ),
        }
    }
}

impl TeleopConfig {
    /// What decoding cannot see: no sources, a name or a priority twice, a bad topic.
    fn check(&self) -> Result<()> {
        if self.sources.is_empty() {
            return Err(mecha10_core::invalid_field("sources", "needs at least one source").into());
        }
        let mut names = BTreeSet::new();
        let mut priorities = BTreeSet::new();
        for (i, source) in self.sources.iter().enumerate() {
            if source.name.trim().is_empty() {
                return Err(
                    mecha10_core::invalid_field(format!("sources.{i}.name"), "is empty").into(),
                );
            }
            if !names.insert(source.name.as_str()) {
                return Err(mecha10_core::invalid_field(
                    format!("sources.{i}.name"),
                    format!("a second source called `{}`", source.name),
                )
                .into());
            }
            if !priorities.insert(source.priority) {
                return Err(mecha10_core::invalid_field(
                    format!("sources.{i}.priority"),
                    format!(
                        "priority {} is taken by another source; each source needs its own",
                        source.priority
                    ),
                )
                .into());
            }
            if let Some(topic) = &source.topic {
                if let Err(e) = TopicPath::new(topic) {
                    return Err(mecha10_core::invalid_field(
                        format!("sources.{i}.topic"),
                        e.to_string(),
                    )
                    .into());
                }
            }
        }
        Ok(())
    }
}

/// Arbitrates velocity sources onto the motor's input.
#[derive(Debug, Node)]
#[node(name = "teleop")]
pub struct Teleop {
    config: TeleopConfig,
}

impl crate::framework::FrameworkNodeImpl for Teleop {
    const DESCRIPTION: &'static str =
        "arbitrates velocity sources (keyboard, joystick, llm, behavior) by priority onto /motor/cmd_vel, with an e-stop";

    fn config_file() -> serde_json::Value {
        crate::framework::both_environments(TeleopConfig::default())
    }

    fn preflight(_root: &Path, _environment: Environment, config: &Self::Config) -> Result<()> {
        config.check()
    }
}

/// Something the loop reacts to.
enum Event {
    Command(usize, Twist),
    EStop(bool),
    Wake,
    Stop,
}

#[async_trait]
impl NodeImpl for Teleop {
    type Config = TeleopConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        config.check()?;
        Ok(Teleop { config })
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let mut mux = Mux::new(self.config.sources.clone());
        let (own_tx, mut own_rx) = mpsc::channel::<(usize, Twist)>(64);
        for source in mux.sources() {
            let Some(topic) = &source.topic else { continue };
            let Some(index) = mux.index_of(&source.name) else {
                continue;
            };
            let mut rx = ctx.subscribe::<Twist>(topic).await?;
            let tx = own_tx.clone();
            let name = source.name.clone();
            let warn = ctx.clone();
            tokio::spawn(async move {
                while let Some(message) = rx.recv().await {
                    match message {
                        Ok(twist) => {
                            if tx.send((index, twist)).await.is_err() {
                                return;
                            }
                        }
                        Err(e) => {
                            warn.warn_limited(&format!("source {name}"), || {
                                format!("ignored a message of source `{name}`: {e}")
                            });
                        }
                    }
                }
            });
        }
        drop(own_tx);
        tracing::info!(
            "arbitrating {}",
            mux.sources()
                .map(|s| format!("{} ({})", s.name, s.priority))
                .collect::<Vec<_>>()
                .join(", ")
        );

        let clock = ctx.clock().clone();
        let repeat = self.config.rate_hz.period();
        let status_every = self.config.status_interval_secs.duration();
        let mut unknown = BTreeSet::new();
        let mut sent: Option<mux::Decision> = None;
        let mut next_repeat = clock.now();
        let mut next_status = clock.now();
        let mut liveness = Vec::new();
        loop {
            let now = clock.now();
            let decision = mux.decide(now);
            let driving = decision.estop || decision.active.is_some();
            let changed = sent.as_ref() != Some(&decision);
            // Idle and already said so: stay quiet. Otherwise send on a change or when due.
            if (changed && (driving || sent.is_some())) || (driving && now >= next_repeat) {
                ctx.publish("cmd_vel", decision.output).await?;
                next_repeat = now + repeat;
            }
            let live = mux.liveness(now);
            if changed || live != liveness || now >= next_status {
                ctx.publish("status", mux.status(now, decision.output))
                    .await?;
                next_status = now + status_every;
            }
            liveness = live;
            let mut wake = next_status;
            if driving {
                wake = wake.min(next_repeat);
            }
            if let Some(expiry) = mux.next_expiry(now) {
                wake = wake.min(expiry);
            }
            sent = Some(decision);

            let event = tokio::select! {
                biased;
                message = ctx.recv::<EStop>("estop") => match message {
                    Ok(Some(estop)) => Event::EStop(estop.engaged),
                    Ok(None) => Event::Stop,
                    Err(e) => {
                        ctx.warn_limited("estop", || format!("ignored an e-stop message: {e}"));
                        Event::Wake
                    }
                },
                message = ctx.recv::<TeleopCommand>("cmd") => match message {
                    Ok(Some(command)) => match mux.index_of(&command.source) {
                        Some(index) => Event::Command(
                            index,
                            Twist { linear: command.linear, angular: command.angular },
                        ),
                        None => {
                            if unknown.len() < 64 && unknown.insert(command.source.clone()) {
                                tracing::warn!(
                                    "ignored commands of `{}`, which is not one of the sources",
                                    command.source
                                );
                            }
                            Event::Wake
                        }
                    },
                    Ok(None) => Event::Stop,
                    Err(e) => {
                        ctx.warn_limited("cmd", || format!("ignored a command: {e}"));
                        Event::Wake
                    }
                },
                Some((index, twist)) = own_rx.recv() => Event::Command(index, twist),
                _ = clock.sleep_until(wake) => Event::Wake,
            };
            match event {
                Event::Command(index, twist) => {
                    if twist.linear.is_finite() && twist.angular.is_finite() {
                        mux.command(index, clock.now(), twist);
                    }
                }
                Event::EStop(engaged) => {
                    if engaged != mux.estop() {
                        tracing::warn!("e-stop {}", if engaged { "engaged" } else { "released" });
                    }
                    mux.set_estop(engaged);
                }
                Event::Wake => {}
                Event::Stop => return Ok(()),
            }
        }
    }

    fn default_topics() -> TopicsConfig {
        TeleopConfig::default().topics
    }
}
