//! The `mecha10 dev` dashboard end to end, on a terminal that tmux provides: `s` switches to
//! the simulation mode, the nodes both modes share keep their pids, `q` stops everything.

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
        "cd '{}' && '{}' dev --for 120",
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
    tmux.until("the dev mode's nodes running", |s| {
        s.contains("mode dev")
            && row(s, "speaker").contains("running")
            && row(s, "listener").contains("running")
    });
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
