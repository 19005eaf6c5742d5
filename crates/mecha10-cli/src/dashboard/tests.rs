//! The dashboard's frames on ratatui's test backend, and what its keys ask for.

use mecha10_runtime::SupervisorEvent;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::Terminal;

use std::collections::BTreeMap;
use std::time::Duration;

use super::hold::FIRST_HOLD;
use super::state::{Action, Dashboard, KEYS, TELEOP_ANGULAR, TELEOP_LINEAR};
use super::view;

/// The template's modes.
fn modes() -> BTreeMap<String, Vec<String>> {
    let mode = |name: &str, nodes: &[&str]| {
        (
            name.to_owned(),
            nodes.iter().map(|n| n.to_string()).collect(),
        )
    };
    BTreeMap::from([
        mode("dev", &["listener", "speaker"]),
        mode("simulation", &["simulation-bridge", "behavior-executor"]),
        mode("sim-teleop", &["simulation-bridge", "teleop"]),
        mode("teleop", &["teleop", "motor"]),
    ])
}

fn dashboard() -> Dashboard {
    let mut d = Dashboard::new(
        "dev",
        "dev",
        "dev",
        &["listener".into(), "speaker".into()],
        modes(),
    );
    d.on_event(&SupervisorEvent::RouterUp {
        endpoint: "tcp/127.0.0.1:4000".into(),
    });
    d.on_event(&SupervisorEvent::Started {
        node: "speaker".into(),
        pid: 4242,
        restarts: 0,
    });
    d.on_event(&SupervisorEvent::Output {
        node: "speaker".into(),
        line: " INFO saying: Hello from speaker #1".into(),
    });
    d
}

fn key(code: KeyCode) -> KeyEvent {
    KeyEvent::new(code, KeyModifiers::NONE)
}

/// A key pressed at no particular time: for the keys that do not drive.
fn press(d: &mut Dashboard, code: KeyCode) -> Vec<Action> {
    d.on_key(key(code), Duration::ZERO)
}

fn screen(d: &Dashboard) -> String {
    let mut terminal = Terminal::new(TestBackend::new(100, 24)).unwrap();
    terminal.draw(|f| view::draw(f, d)).unwrap();
    let buffer = terminal.backend().buffer().clone();
    (0..buffer.area.height)
        .map(|y| {
            (0..buffer.area.width)
                .map(|x| buffer[(x, y)].symbol().to_owned())
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_screen_shows_the_mode_the_node_table_and_the_log() {
    let text = screen(&dashboard());
    assert!(
        text.contains("mode dev  environment dev  router tcp/127.0.0.1:4000"),
        "{text}"
    );
    let speaker = text
        .lines()
        .find(|l| l.contains("speaker "))
        .unwrap_or_default();
    assert!(
        speaker.contains("running") && speaker.contains("4242"),
        "{text}"
    );
    let listener = text
        .lines()
        .find(|l| l.contains("│listener"))
        .unwrap_or_default();
    assert!(listener.contains("starting"), "{text}");
    assert!(
        text.contains("[speaker] INFO saying: Hello from speaker #1"),
        "{text}"
    );
    assert!(text.lines().any(|l| l.trim_end() == KEYS), "{text}");
    assert!(KEYS.contains("t teleop (its s: backwards)"));
}

#[test]
fn s_asks_for_simulation_and_the_mode_change_redraws_the_table() {
    let mut d = dashboard();
    assert_eq!(
        press(&mut d, KeyCode::Char('s')),
        [Action::SwitchMode("simulation".into())]
    );
    d.on_event(&SupervisorEvent::ModeActive {
        mode: "simulation".into(),
        nodes: vec!["simulation-bridge".into(), "speaker".into()],
    });
    let text = screen(&d);
    assert!(text.contains("mode simulation"), "{text}");
    assert!(text.contains("simulation-bridge"), "{text}");
    assert!(!text.contains("│listener"), "{text}");
    // The speaker was in both modes: still running, same pid.
    let speaker = text
        .lines()
        .find(|l| l.contains("speaker "))
        .unwrap_or_default();
    assert!(speaker.contains("4242"), "{text}");
    // Again: nothing to do.
    assert!(press(&mut d, KeyCode::Char('s')).is_empty());
    assert_eq!(
        press(&mut d, KeyCode::Char('x')),
        [Action::SwitchMode("dev".into())]
    );
}

#[test]
fn the_teleop_pane_drives_and_its_keys_win_until_esc() {
    let mut d = dashboard();
    assert_eq!(
        press(&mut d, KeyCode::Char('t')),
        [Action::SwitchMode("teleop".into())]
    );
    assert!(d.teleop);
    d.on_event(&SupervisorEvent::ModeActive {
        mode: "teleop".into(),
        nodes: vec!["teleop".into(), "motor".into()],
    });
    let drive = |linear, angular| [Action::Drive { linear, angular }];
    assert_eq!(press(&mut d, KeyCode::Char('w')), drive(TELEOP_LINEAR, 0.0));
    // In the pane `s` drives backwards rather than switching to simulation.
    assert_eq!(
        press(&mut d, KeyCode::Char('s')),
        drive(-TELEOP_LINEAR, 0.0)
    );
    assert_eq!(press(&mut d, KeyCode::Left), drive(0.0, TELEOP_ANGULAR));
    assert!(screen(&d).contains("holding ←: linear +0.00 m/s  angular +1.00 rad/s"));
    // The e-stop ends the hold.
    assert_eq!(press(&mut d, KeyCode::Char('e')), [Action::EStop(true)]);
    let text = screen(&d);
    assert!(text.contains("E-STOP ENGAGED"), "{text}");
    assert!(text.contains("released: no drive key held"), "{text}");
    assert!(text.contains("s: backwards"), "{text}");
    assert_eq!(press(&mut d, KeyCode::Char('e')), [Action::EStop(false)]);
    // Esc leaves the pane with a stop; `s` is the mode key again.
    assert_eq!(press(&mut d, KeyCode::Esc), drive(0.0, 0.0));
    assert_eq!(
        press(&mut d, KeyCode::Char('s')),
        [Action::SwitchMode("simulation".into())]
    );
}

#[test]
fn a_held_key_is_one_command_renewed_until_its_repeats_stop() {
    let mut d = dashboard();
    press(&mut d, KeyCode::Char('t'));
    let w =
        |d: &mut Dashboard, ms: u64| d.on_key(key(KeyCode::Char('w')), Duration::from_millis(ms));
    let forward = [Action::Drive {
        linear: TELEOP_LINEAR,
        angular: 0.0,
    }];
    assert_eq!(w(&mut d, 0), forward);
    // The dashboard renews it on its own until the terminal repeats...
    assert_eq!(d.next_tick(), Some(Duration::from_millis(100)));
    assert_eq!(d.on_tick(Duration::from_millis(100)), forward);
    // ...and its repeats (after its delay, at 30 Hz) hold it: nothing is sent for them, the
    // renewals go on between them.
    let mut sent = Vec::new();
    for ms in (500..=1490).step_by(33) {
        assert!(w(&mut d, ms).is_empty());
        sent.extend(d.on_tick(Duration::from_millis(ms)));
    }
    assert!(
        sent.len() >= 7 && sent.iter().all(|a| a == &forward[0]),
        "{sent:?}"
    );
    // 100 ms after the last repeat (1490 ms), one zero.
    assert!(d.on_tick(Duration::from_millis(1589)).len() <= 1);
    assert_eq!(
        d.on_tick(Duration::from_millis(1590)),
        [Action::Drive {
            linear: 0.0,
            angular: 0.0
        }]
    );
    assert_eq!(d.next_tick(), None);
    // A tap holds for the first hold, then stops.
    assert_eq!(w(&mut d, 5000), forward);
    assert_eq!(d.on_tick(Duration::from_millis(5000) + FIRST_HOLD).len(), 1);
    assert!(d.hold.held().is_none());
}

#[test]
fn t_in_a_simulation_drives_the_simulated_rover_and_the_pane_shows_odom() {
    let mut d = dashboard();
    d.on_event(&SupervisorEvent::ModeActive {
        mode: "simulation".into(),
        nodes: vec!["simulation-bridge".into(), "behavior-executor".into()],
    });
    // Not the motor's teleop mode: the one that runs teleop with the bridge.
    assert_eq!(
        press(&mut d, KeyCode::Char('t')),
        [Action::SwitchMode("sim-teleop".into())]
    );
    d.on_event(&SupervisorEvent::ModeActive {
        mode: "sim-teleop".into(),
        nodes: vec!["simulation-bridge".into(), "teleop".into()],
    });
    assert!(d.teleop);
    assert!(screen(&d).contains("actual (/odom): nothing yet"));
    d.on_odom(mecha10_core::messages::Odometry {
        timestamp: 3.0,
        x: 0.42,
        y: -0.1,
        theta: 0.05,
        linear_vel: 0.29,
        angular_vel: 0.0,
    });
    d.on_teleop_status(mecha10_core::messages::TeleopStatus {
        timestamp: 3.0,
        active: Some("keyboard".into()),
        estop: false,
        output: Default::default(),
        sources: vec![],
    });
    let text = screen(&d);
    assert!(
        text.contains("actual (/odom): linear +0.29 m/s  angular +0.00 rad/s  x +0.42 y -0.10"),
        "{text}"
    );
    assert!(text.contains("teleop: keyboard drives"), "{text}");
    // Leaving the pane and pressing `t` again opens it in place: this mode runs teleop.
    press(&mut d, KeyCode::Esc);
    assert!(press(&mut d, KeyCode::Char('t')).is_empty());
    assert!(d.teleop);
}

#[test]
fn r_restarts_the_selected_node_and_q_and_ctrl_c_quit() {
    let mut d = dashboard();
    press(&mut d, KeyCode::Down);
    assert_eq!(d.selected_node(), Some("speaker"));
    assert_eq!(
        press(&mut d, KeyCode::Char('r')),
        [Action::Restart("speaker".into())]
    );
    assert_eq!(press(&mut d, KeyCode::Char('q')), [Action::Quit]);
    let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
    assert_eq!(d.on_key(ctrl_c, Duration::ZERO), [Action::Quit]);
    // A project without a teleop mode opens no pane.
    let bare_modes = BTreeMap::from([("dev".to_owned(), vec!["speaker".to_owned()])]);
    let mut bare = Dashboard::new("dev", "dev", "dev", &[], bare_modes);
    assert!(press(&mut bare, KeyCode::Char('t')).is_empty());
    assert!(!bare.teleop);
    assert!(
        bare.note.contains("no mode that runs @mecha10/teleop"),
        "{}",
        bare.note
    );
}

#[test]
fn the_log_pane_follows_the_selected_node_on_f() {
    let mut d = dashboard();
    d.on_event(&SupervisorEvent::Output {
        node: "listener".into(),
        line: " INFO heard: Hello".into(),
    });
    assert_eq!(d.visible_logs().count(), 2);
    press(&mut d, KeyCode::Char('f'));
    // Row 0 is the listener.
    let shown: Vec<&str> = d.visible_logs().map(|(n, _)| n.as_str()).collect();
    assert_eq!(shown, ["listener"]);
    assert!(screen(&d).contains("log: listener"));
}

#[test]
fn the_simulation_pane_draws_the_arena_and_follows_the_rover() {
    use super::sim::{Shape, SimView};
    let mut d = dashboard();
    d.on_event(&SupervisorEvent::ModeActive {
        mode: "simulation".into(),
        nodes: vec!["simulation-bridge".into()],
    });
    assert!(d.wants_sim);
    let mut view = SimView {
        half: (5.0, 5.0),
        shapes: vec![Shape::Box {
            x: 2.0,
            y: 2.0,
            w: 1.0,
            h: 1.0,
        }],
        ..Default::default()
    };
    for i in 0..50 {
        let state = mecha10_sim::SimState {
            timestamp: f64::from(i) * 0.1,
            pose: mecha10_sim::Pose2 {
                x: f64::from(i) * 0.05,
                y: 0.0,
                theta: 0.0,
            },
            velocity: Default::default(),
            command: Default::default(),
            tick: 0,
            collisions: 1,
            in_contact: false,
            wheel_speeds: [0.0; 2],
        };
        view.on_state(&state);
    }
    assert_eq!(view.trail.len(), 50, "one point per 5 cm");
    d.sim = Some(view);
    let text = screen(&d);
    assert!(
        text.contains("simulation: t 4.9 s, 1 collision(s)"),
        "{text}"
    );
    let braille = text
        .chars()
        .filter(|c| ('\u{2801}'..='\u{28FF}').contains(c))
        .count();
    assert!(
        braille > 40,
        "arena, box, trail and rover in braille:\n{text}"
    );
    // Leaving the simulation mode drops the pane.
    d.on_event(&SupervisorEvent::ModeActive {
        mode: "dev".into(),
        nodes: vec!["speaker".into()],
    });
    assert!(d.sim.is_none() && !screen(&d).contains("simulation:"));
}

#[test]
fn the_node_table_shows_each_nodes_messages_per_second_in_and_out() {
    let mut d = dashboard();
    let speaker_line = |d: &Dashboard| {
        screen(d)
            .lines()
            .find(|l| l.contains("speaker "))
            .unwrap_or_default()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert!(speaker_line(&d).contains("4242 0 - - -"), "{}", screen(&d));
    d.dirty = false;
    let rates = std::collections::HashMap::from([(
        "speaker".to_owned(),
        crate::traffic::Rates {
            received: 0.0,
            published: 2.0,
            blocked: 1,
        },
    )]);
    d.on_rates(&rates);
    assert!(d.dirty, "new rates redraw the table");
    assert!(speaker_line(&d).contains("4242 0 0 2 1"), "{}", screen(&d));
    d.dirty = false;
    d.on_rates(&rates);
    assert!(!d.dirty, "the same rates draw nothing again");
}
