//! The `mecha10 dev` dashboard end to end, on a terminal that tmux provides: `s` switches to
//! the simulation mode, the nodes both modes share keep their pids, `q` stops everything; `t`
//! from there drives the simulated rover through teleop while a key is held, and `r` counts
//! a restart whose healthy process clears the last error.

mod support;

use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;
use support::TestProject;

/// tmux on a server of the test's own (`-L`), so nothing else's sessions are touched.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn run(&self, args: &[&str]) -> String {
        let out = Command::new("tmux")
            .args(["-L", &self.socket])
            .args(args)
            .output()
            .expect("tmux (the CI installs it)");
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    fn screen(&self) -> String {
        self.run(&["capture-pane", "-p", "-t", "dev"])
    }

    /// Waits until the screen shows what `ready` wants, failing after 60 s with the screen.
    fn until(&self, what: &str, ready: impl Fn(&str) -> bool) -> String {
        let start = Instant::now();
        loop {
            let screen = self.screen();
            if ready(&screen) {
                return screen;
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "waited too long for {what}; the screen:\n{screen}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Tmux {
    /// Starts `mecha10 dev --for 180` in `project` on a 120×32 terminal.
    fn start(socket: &str, project: &TestProject) -> Tmux {
        let tmux = Tmux {
            socket: format!("{socket}-{}", std::process::id()),
        };
        let command = format!(
            "cd '{}' && env -u DISPLAY -u WAYLAND_DISPLAY '{}' dev --for 180",
            project.path("").display(),
            support::mecha10_bin().display()
        );
        tmux.run(&[
            "new-session",
            "-d",
            "-s",
            "dev",
            "-x",
            "120",
            "-y",
            "32",
            &command,
        ]);
        tmux
    }

    fn keys(&self, keys: &str) {
        self.run(&["send-keys", "-t", "dev", keys]);
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.run(&["kill-server"]);
    }
}

fn row<'a>(screen: &'a str, node: &str) -> &'a str {
    screen
        .lines()
        .find(|l| l.contains(&format!("│{node} ")))
        .unwrap_or_default()
}

/// A node row's IN/S and OUT/S columns, once it has them.
fn rates(row: &str) -> Option<(f64, f64)> {
    let cells: Vec<&str> = row.split_whitespace().collect();
    Some((cells.get(4)?.parse().ok()?, cells.get(5)?.parse().ok()?))
}

/// A node row's RESTARTS and LAST ERROR columns (after IN/S, OUT/S and BLOCKED).
fn restarts_and_error(row: &str) -> Option<(u32, String)> {
    let cells: Vec<&str> = row.split_whitespace().collect();
    let restarts = cells.get(3)?.parse().ok()?;
    let error = cells.get(7..)?.join(" ");
    Some((restarts, error.trim_end_matches('│').trim().to_owned()))
}

/// The teleop pane's reading of `/odom`: linear velocity and position.
fn odom(screen: &str) -> Option<(f64, f64, f64)> {
    let line = screen
        .lines()
        .find(|l| l.contains("actual (/odom): linear"))?;
    let cells: Vec<&str> = line.split_whitespace().collect();
    let after = |word: &str| -> Option<f64> {
        let i = cells.iter().position(|c| *c == word)?;
        cells.get(i + 1)?.parse().ok()
    };
    Some((after("linear")?, after("x")?, after("y")?))
}

fn pid(project: &TestProject, node: &str) -> Value {
    let text = std::fs::read_to_string(project.path(".mecha10/session.json")).unwrap_or_default();
    serde_json::from_str::<Value>(&text).unwrap_or(Value::Null)["nodes"][node]["pid"].clone()
}

/// Whether tmux is here. Without it the test says so and passes, except in CI (`CI` set),
/// whose `.ci/run` installs it: there a missing tmux is a failure.
fn have_tmux() -> bool {
    let here = Command::new("tmux")
        .arg("-V")
        .output()
        .is_ok_and(|o| o.status.success());
    if !here {
        assert!(
            std::env::var_os("CI").is_none(),
            "tmux is missing; .ci/run installs it"
        );
        eprintln!("SKIPPED: the dashboard's end-to-end test needs tmux (apt-get install tmux)");
    }
    here
}

#[test]
fn s_switches_to_simulation_keeping_shared_nodes_and_q_stops_everything() {
    if !have_tmux() {
        return;
    }
    let project = TestProject::init("robot");
    // The speaker runs in both modes.
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["simulation"]["nodes"]
            .as_array_mut()
            .expect("simulation nodes")
            .push("@mecha10/speaker".into());
    });
    let tmux = Tmux {
        socket: format!("mecha10-test-{}", std::process::id()),
    };
    let command = format!(
        "cd '{}' && env -u DISPLAY -u WAYLAND_DISPLAY '{}' dev --for 120",
        project.path("").display(),
        support::mecha10_bin().display()
    );
    tmux.run(&[
        "new-session",
        "-d",
        "-s",
        "dev",
        "-x",
        "120",
        "-y",
        "32",
        &command,
    ]);
    let screen = tmux.until("the dev mode's nodes running", |s| {
        s.contains("mode dev")
            && row(s, "speaker").contains("running")
            && row(s, "listener").contains("running")
    });
    // The header says where the web view is.
    assert!(
        screen
            .lines()
            .next()
            .is_some_and(|l| l.contains("web http://127.0.0.1:")),
        "{screen}"
    );
    let speaker = pid(&project, "speaker");
    assert!(speaker.is_u64(), "{speaker}");
    // The node table's messages a second: the speaker sends one a second, the listener takes
    // them.
    tmux.until("the speaker's and the listener's rates", |s| {
        rates(row(s, "speaker")).is_some_and(|(_, out)| out > 0.0)
            && rates(row(s, "listener")).is_some_and(|(taken, _)| taken > 0.0)
    });

    tmux.run(&["send-keys", "-t", "dev", "s"]);
    let screen = tmux.until("the simulation mode's nodes running", |s| {
        s.contains("mode simulation")
            && row(s, "simulation-bridge").contains("running")
            && row(s, "behavior-executor").contains("running")
    });
    assert!(
        row(&screen, "listener").is_empty(),
        "the listener left:\n{screen}"
    );
    assert!(
        row(&screen, "speaker").contains(&speaker.to_string()),
        "the speaker kept its pid {speaker}:\n{screen}"
    );
    assert_eq!(pid(&project, "speaker"), speaker);

    tmux.run(&["send-keys", "-t", "dev", "q"]);
    let start = Instant::now();
    while project.path(".mecha10/session.json").exists() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "q did not stop the session"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // Every node process is gone with it.
    let pid = speaker.as_u64().unwrap_or_default() as libc::pid_t;
    // SAFETY: signal 0 only asks whether the process exists.
    let alive = unsafe { libc::kill(pid, 0) } == 0;
    assert!(!alive, "the speaker (pid {pid}) outlived the dashboard");
}

#[test]
fn holding_w_in_the_teleop_pane_drives_the_simulated_rover_and_r_counts_a_restart() {
    if !have_tmux() {
        return;
    }
    let project = TestProject::init("robot");
    let tmux = Tmux::start("mecha10-drive", &project);
    tmux.until("the dev mode", |s| row(s, "speaker").contains("running"));
    tmux.keys("s");
    tmux.until("the simulation", |s| {
        s.contains("mode simulation") && row(s, "simulation-bridge").contains("running")
    });
    let bridge = pid(&project, "simulation-bridge");
    // From the simulation, `t` drives the simulated rover: the mode with teleop and the
    // bridge, which keeps running (and the world with it).
    tmux.keys("t");
    let screen = tmux.until("teleop in front of the simulator, and its /odom", |s| {
        s.contains("mode sim-teleop") && row(s, "teleop").contains("running") && odom(s).is_some()
    });
    assert!(row(&screen, "behavior-executor").is_empty(), "{screen}");
    assert!(screen.contains("(s: backwards)"), "{screen}");
    assert_eq!(pid(&project, "simulation-bridge"), bridge);
    let (_, x0, y0) = odom(&screen).unwrap_or_default();

    // Held: the terminal's key repeat, a key every 30 ms or so, until the rover has gone
    // 0.3 m. The pane holds one command meanwhile, and shows the rover's own speed.
    let start = Instant::now();
    let mut fastest: f64 = 0.0;
    let mut sent = 0u32;
    loop {
        tmux.keys("w");
        sent += 1;
        if sent % 5 == 0 {
            let screen = tmux.screen();
            if let Some((linear, x, y)) = odom(&screen) {
                fastest = fastest.max(linear);
                if (x - x0).hypot(y - y0) >= 0.3 && fastest > 0.2 {
                    assert!(screen.contains("holding w: linear +0.30"), "{screen}");
                    assert!(screen.contains("teleop: keyboard drives"), "{screen}");
                    break;
                }
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "the rover did not go 0.3 m while w was held; the screen:\n{screen}"
            );
        }
        // The repeat's pace, not a wait for something to settle.
        std::thread::sleep(Duration::from_millis(30));
    }
    // Let go: the hold ends within a few repeats and the rover stands.
    tmux.until("the rover to stop once w is let go", |s| {
        s.contains("released: no drive key held") && odom(s).is_some_and(|(v, ..)| v.abs() < 0.005)
    });

    // The e-stop warns, which the table shows as teleop's last error.
    tmux.keys("e");
    tmux.until("the e-stop", |s| {
        s.contains("E-STOP ENGAGED")
            && restarts_and_error(row(s, "teleop"))
                .is_some_and(|(_, e)| e.contains("e-stop engaged"))
    });
    tmux.keys("e");
    tmux.until("the e-stop's release", |s| {
        s.contains("e-stop released (e engages)")
    });
    tmux.keys("Escape");
    tmux.until("the keys back from the pane", |s| {
        s.contains("r restart  q quit")
    });
    // Rows by name: simulation-bridge, then teleop.
    tmux.keys("Down");
    tmux.keys("r");
    let screen = tmux.until("teleop restarted once", |s| {
        row(s, "teleop").contains("running")
            && restarts_and_error(row(s, "teleop")).is_some_and(|(n, _)| n == 1)
    });
    // The old process's warning stays until the new one has run 10 s without exiting.
    assert!(
        restarts_and_error(row(&screen, "teleop")).is_some_and(|(_, e)| e.contains("e-stop")),
        "{screen}"
    );
    tmux.until("the last error gone once the new process is healthy", |s| {
        restarts_and_error(row(s, "teleop")).is_some_and(|(n, e)| n == 1 && e.is_empty())
    });
    assert_eq!(
        restarts_and_error(row(&tmux.screen(), "simulation-bridge")).map(|(n, _)| n),
        Some(0)
    );
    tmux.keys("q");
    support::until("the session to stop", Duration::from_secs(30), || {
        !project.path(".mecha10/session.json").exists()
    });
}
