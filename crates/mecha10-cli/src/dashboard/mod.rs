//! The `mecha10 dev` dashboard, on a terminal: the node table, a log pane that follows one
//! node or all, the mode and environment, and keys to switch modes (`s`, `t`, `x`), drive
//! (the teleop pane: a held key holds its command, see `hold`; the pane shows teleop's
//! status and `/odom`), restart a node (`r`) and stop (`q`, Ctrl-C).
//!
//! The supervisor stays the owner of the nodes: the dashboard only shows its events and sends
//! it commands, so leaving the dashboard (or its crashing, which restores the terminal) never
//! leaves a node behind. It redraws when something changed, at most 20 times a second.

mod hold;
mod sim;
mod state;
#[cfg(test)]
mod tests;
mod view;

use std::sync::Arc;
use std::time::Duration;

use mecha10_core::messages::{topics, EStop, TeleopCommand};
use mecha10_messaging::{Bus, NetworkConfig, QueueOptions, Subscription, TopicPath};
use mecha10_runtime::{EventReceiver, SupervisorCommand};
use ratatui::crossterm::event::{self, Event};
use tokio::sync::mpsc;

use state::Action;
pub(crate) use state::Dashboard;

use crate::mode::Switcher;
use crate::session::{join_teleop, Recorder, Teleop};

/// The shortest time between two draws: at most 20 a second.
const FRAME: Duration = Duration::from_millis(50);

/// How often the node table's message rates are asked for.
const RATES_EVERY: Duration = Duration::from_secs(1);

/// The next message of `sub`, or never without a subscription.
async fn next<T: serde::de::DeserializeOwned>(sub: Option<&Subscription>) -> Option<T> {
    match sub {
        Some(sub) => sub.recv().await.and_then(|e| e.decode().ok()),
        None => std::future::pending().await,
    }
}

/// A subscription that keeps only the latest message, or none.
async fn latest(bus: &Bus, path: &str) -> Option<Subscription> {
    let topic = TopicPath::new(path).ok()?;
    bus.subscribe_as(topic, QueueOptions::latest(), "dashboard")
        .await
        .ok()
}

/// What the teleop pane reads while it is open: teleop's status and the robot's `/odom`.
struct TeleopReadings {
    status: Option<Subscription>,
    odom: Option<Subscription>,
}

/// Runs the dashboard until the supervisor's events end; gives the recorder back.
pub(crate) fn run(
    runtime: &tokio::runtime::Handle,
    mut events: EventReceiver,
    mut recorder: Recorder,
    mut dashboard: Dashboard,
    switcher: Arc<Switcher>,
    network: NetworkConfig,
    environment: mecha10_core::config::Environment,
) -> Recorder {
    let mut terminal = match ratatui::try_init() {
        Ok(t) => t,
        Err(e) => {
            eprintln!("mecha10: cannot start the dashboard ({e}); printing instead");
            return crate::console::print_events(runtime, events, recorder);
        }
    };
    // Keys come from a thread of their own: crossterm's reading blocks.
    let (keys_tx, mut keys) = mpsc::unbounded_channel();
    let reading = Arc::new(std::sync::atomic::AtomicBool::new(true));
    let still_reading = reading.clone();
    let reader = std::thread::spawn(move || {
        while still_reading.load(std::sync::atomic::Ordering::Acquire) {
            match event::poll(Duration::from_millis(100)) {
                Ok(true) => match event::read() {
                    Ok(e) => {
                        if keys_tx.send(e).is_err() {
                            return;
                        }
                    }
                    Err(_) => return,
                },
                Ok(false) => {}
                Err(_) => return,
            }
        }
    });
    runtime.block_on(async {
        let mut bus: Option<Bus> = None;
        let mut teleop: Option<Teleop> = None;
        let mut sim_state: Option<Subscription> = None;
        let mut readings: Option<TeleopReadings> = None;
        // The teleop pane's holds run on it; `hold`'s tests run them on a simulated one.
        let clock = mecha10_core::Clock::wall();
        // Joined once: a bus that cannot be joined is not tried again at every event.
        let mut joined = false;
        let mut last_draw = tokio::time::Instant::now() - FRAME;
        let mut rates_tick = tokio::time::interval(RATES_EVERY);
        rates_tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let (counts_tx, mut counts) = mpsc::channel(1);
        let mut meter = crate::traffic::RateMeter::default();
        loop {
            if !joined {
                if let Some(router) = dashboard.router.clone() {
                    joined = true;
                    bus = crate::session::join_as_tool(&network, vec![router]).await.ok();
                }
            }
            // The simulation pane: the arena when the mode runs the bridge, and its state.
            if dashboard.wants_sim && dashboard.sim.is_none() {
                match sim::SimView::load(&switcher.project.root, environment) {
                    Ok(view) => dashboard.sim = Some(view),
                    Err(e) => {
                        dashboard.note = format!("simulation pane: {e}");
                        dashboard.wants_sim = false;
                    }
                }
            }
            if dashboard.wants_sim && sim_state.is_none() {
                if let Some(bus) = &bus {
                    sim_state = latest(bus, topics::SIM_STATE).await;
                }
            } else if !dashboard.wants_sim {
                sim_state = None;
            }
            if dashboard.teleop && readings.is_none() {
                if let Some(bus) = &bus {
                    readings = Some(TeleopReadings {
                        status: latest(bus, topics::TELEOP_STATUS).await,
                        odom: latest(bus, topics::ODOM).await,
                    });
                }
            } else if !dashboard.teleop {
                readings = None;
            }
            let draw_at = last_draw + FRAME;
            let tick_at = dashboard.next_tick();
            tokio::select! {
                _ = clock.sleep_until(tick_at.unwrap_or_default()), if tick_at.is_some() => {
                    for action in dashboard.on_tick(clock.now()) {
                        act(action, &mut dashboard, &switcher, teleop.as_ref()).await;
                    }
                }
                Some(state) = next::<mecha10_sim::SimState>(sim_state.as_ref()) => {
                    if let Some(view) = dashboard.sim.as_mut() {
                        view.on_state(&state);
                        dashboard.dirty = true;
                    }
                }
                Some(status) = next(readings.as_ref().and_then(|r| r.status.as_ref())) => {
                    dashboard.on_teleop_status(status);
                }
                Some(odom) = next(readings.as_ref().and_then(|r| r.odom.as_ref())) => {
                    dashboard.on_odom(odom);
                }
                _ = rates_tick.tick() => {
                    // Asked off the loop: a slow answer never holds up keys or drawing.
                    if let (Some(bus), Ok(permit)) = (&bus, counts_tx.clone().try_reserve_owned()) {
                        let bus = bus.clone();
                        tokio::spawn(async move {
                            let answer = crate::traffic::query(&bus, crate::traffic::QUERY_TIMEOUT).await;
                            permit.send(answer);
                        });
                    }
                }
                Some(answer) = counts.recv() => {
                    let rates = meter.update(std::time::Instant::now(), answer);
                    dashboard.on_rates(&rates);
                }
                event = events.recv() => match event {
                    Some(event) => {
                        recorder.observe(&event);
                        dashboard.on_event(&event);
                    }
                    None => break,
                },
                Some(input) = keys.recv() => match input {
                    Event::Key(key) => {
                        for action in dashboard.on_key(key, clock.now()) {
                            if teleop.is_none() && matches!(action, Action::Drive { .. } | Action::EStop(_)) {
                                if let Some(bus) = &bus {
                                    // Declared on the first key that drives, so the dashboard is not a
                                    // publisher of teleop's inputs before it drives.
                                    teleop = join_teleop(bus, "dashboard").await;
                                }
                            }
                            act(action, &mut dashboard, &switcher, teleop.as_ref()).await;
                        }
                    }
                    Event::Resize(..) => dashboard.dirty = true,
                    _ => {}
                },
                _ = tokio::time::sleep_until(draw_at), if dashboard.dirty => {
                    let _ = terminal.draw(|frame| view::draw(frame, &dashboard));
                    dashboard.dirty = false;
                    last_draw = tokio::time::Instant::now();
                }
            }
        }
    });
    reading.store(false, std::sync::atomic::Ordering::Release);
    let _ = reader.join();
    ratatui::restore();
    recorder
}

async fn act(action: Action, d: &mut Dashboard, switcher: &Switcher, teleop: Option<&Teleop>) {
    match action {
        Action::SwitchMode(mode) => {
            d.note = match switcher.switch(&mode) {
                Ok(text) => text,
                Err(text) => text.lines().next().unwrap_or_default().to_owned(),
            };
        }
        Action::Restart(node) => {
            let _ = switcher
                .commands
                .send(SupervisorCommand::Restart(node.clone()));
        }
        Action::Quit => {
            d.note = "stopping every node...".into();
            let _ = switcher.commands.send(SupervisorCommand::Stop);
        }
        Action::Drive { linear, angular } => {
            let Some(t) = teleop else {
                d.note = "teleop: the bus is not reachable".into();
                return;
            };
            let command = TeleopCommand {
                source: "keyboard".into(),
                linear,
                angular,
            };
            if let Err(e) = t.cmd.publish_json(&command).await {
                d.note = format!("teleop: {e}");
            }
        }
        Action::EStop(engaged) => {
            let Some(t) = teleop else {
                d.note = "teleop: the bus is not reachable".into();
                return;
            };
            if let Err(e) = t.estop.publish_json(&EStop { engaged }).await {
                d.note = format!("teleop: {e}");
            }
        }
    }
}
