//! `mecha10 dev` end to end: real processes, real zenoh, real log files.

mod support;

use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::time::{Duration, Instant};

use support::{assert_success, text, TestProject};

fn heard(log: &str) -> Vec<u64> {
    log.lines()
        .filter_map(|l| l.split("heard: Hello from speaker #").nth(1))
        .filter_map(|n| n.trim().parse().ok())
        .collect()
}

#[test]
fn listener_hears_speaker_across_processes() {
    let project = TestProject::init("robot");
    let out = project.run(&["dev", "--for", "8"]);
    assert_success(&out, "mecha10 dev");
    let counts = heard(&project.log("listener"));
    assert!(
        counts.len() >= 2,
        "listener heard too little:\n{}\n{}",
        project.log("listener"),
        text(&out)
    );
    assert!(
        counts.windows(2).all(|w| w[1] == w[0] + 1),
        "messages out of order or lost: {counts:?}"
    );
    assert!(project
        .log("speaker")
        .contains("saying: Hello from speaker #1"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("[listener]") && stdout.contains("[speaker]"),
        "console lines are not prefixed:\n{stdout}"
    );
}

#[test]
fn production_environment_uses_the_production_section() {
    let project = TestProject::init("robot");
    let out = project.run_env(
        &["dev", "--for", "3"],
        &[("MECHA10_ENVIRONMENT", "production")],
    );
    assert_success(&out, "mecha10 dev (production)");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("environment `production`"), "{stderr}");
    assert!(stderr.contains("config.json (production)"), "{stderr}");
}

#[test]
fn spec_custom_node_talks_to_a_second_custom_node() {
    let project = TestProject::init("robot");
    project.add_custom_node("my-custom-node", "dev");
    project.add_custom_node("chatter-echo", "dev");
    let out = project.run(&["dev", "--for", "8"]);
    assert_success(&out, "mecha10 dev with custom nodes");
    let echo = project.log("chatter-echo");
    assert!(
        echo.contains("echo got value 42"),
        "chatter-echo heard nothing:\n{echo}\n{}",
        text(&out)
    );
    let custom = project.log("my-custom-node");
    assert!(
        custom.contains("Received: Object {\"echo\": Number("),
        "my-custom-node received no echo:\n{custom}"
    );
    // The framework nodes kept running beside them.
    assert!(!heard(&project.log("listener")).is_empty());
}

#[test]
fn a_node_that_blocks_its_thread_is_named_with_how_long_and_counted_in_nodes_list() {
    let project = TestProject::init("robot");
    project.add_custom_node("sleepy", "dev");
    let mut session = support::mecha10(&project.root)
        .args(["dev", "--for", "20"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start mecha10 dev");
    // The node sleeps its thread for 300 ms: the watchdog says so while it sleeps (100 ms
    // in), and with the length once it wakes.
    let mut log = String::new();
    support::until("the watchdog's report", Duration::from_secs(120), || {
        log = project.log("sleepy");
        log.contains("`sleepy` blocked its thread for")
    });
    let lengths: Vec<u64> = log
        .lines()
        .filter_map(|l| l.split("`sleepy` blocked its thread for ").nth(1))
        .filter_map(|rest| rest.split(" ms").next()?.parse().ok())
        .collect();
    assert!(lengths.iter().any(|ms| (250..1000).contains(ms)), "{log}");
    assert!(
        log.contains("`sleepy` has not yielded its thread for"),
        "{log}"
    );
    assert!(
        log.contains("spawn_blocking"),
        "the warning says what to do:\n{log}"
    );
    // Counted: `nodes list` shows it.
    let mut listed = serde_json::Value::Null;
    support::until("nodes list's count", Duration::from_secs(20), || {
        let out = project.run(&["nodes", "list", "--json"]);
        listed = serde_json::from_slice(&out.stdout).unwrap_or_default();
        listed["sleepy"]["blocked"].as_u64() >= Some(1)
    });
    assert!(
        listed["sleepy"]["blocked_longest_ms"].as_u64() >= Some(250),
        "{listed:#}"
    );
    assert!(
        listed["speaker"]["blocked"].is_u64(),
        "every node answers: {listed:#}"
    );
    // SAFETY: sending a signal to a process this test started; it stops its nodes.
    assert_eq!(unsafe { libc::kill(session.id() as i32, libc::SIGTERM) }, 0);
    let _ = session.wait();
}

#[test]
fn killed_node_is_restarted_and_the_others_keep_talking() {
    let project = TestProject::init("robot");
    let mut child = support::mecha10(&project.root)
        .args(["dev", "--for", "14"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start mecha10 dev");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let started = Instant::now();
    let mut lines = Vec::new();
    let mut speaker_pid = None;
    // Wait until the listener has heard the speaker, then kill the speaker.
    while started.elapsed() < Duration::from_secs(10) {
        let Ok(line) = rx.recv_timeout(Duration::from_millis(200)) else {
            continue;
        };
        if let Some(pid) = line
            .strip_prefix("[mecha10] started speaker (pid ")
            .and_then(|r| r.strip_suffix(')'))
        {
            speaker_pid = pid.parse::<i32>().ok();
        }
        let ready = line.contains("[listener]") && line.contains("heard:");
        lines.push(line);
        if ready && speaker_pid.is_some() {
            break;
        }
    }
    let pid = speaker_pid.unwrap_or_else(|| panic!("speaker never started:\n{}", lines.join("\n")));
    let heard_before = heard(&project.log("listener")).len();
    // SAFETY: sending a signal to a process this test started.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGKILL) }, 0);
    lines.extend(rx.iter());
    let status = child.wait().expect("wait");
    let all = lines.join("\n");
    assert!(
        status.success(),
        "mecha10 dev failed after the kill:\n{all}"
    );
    assert!(all.contains("[mecha10] speaker killed by SIGKILL"), "{all}");
    assert!(all.contains("[mecha10] restarting speaker in"), "{all}");
    assert!(
        all.contains("started speaker (pid") && all.contains("restart 1)"),
        "{all}"
    );
    let heard_after = heard(&project.log("listener")).len();
    assert!(
        heard_after >= heard_before + 2,
        "listener heard {heard_before} before and {heard_after} after the restart:\n{all}"
    );
    assert!(project
        .log("speaker")
        .contains("--- restarted (restart 1) ---"));
}

#[test]
fn logs_command_shows_the_tail_of_a_node_log() {
    let project = TestProject::init("robot");
    assert_success(&project.run(&["dev", "--for", "5"]), "mecha10 dev");
    let out = project.run(&["logs", "speaker", "-n", "1"]);
    assert_success(&out, "mecha10 logs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    let full = project.run(&["logs", "@mecha10/speaker"]);
    assert!(String::from_utf8_lossy(&full.stdout).contains("saying: Hello from speaker #1"));
    let missing = project.run(&["logs", "nobody"]);
    support::assert_fails_with(
        &missing,
        1,
        &[
            "no log for node `nobody`",
            "logs exist for: listener, speaker",
        ],
    );
}

#[test]
fn nodes_without_config_files_run_on_their_documented_defaults() {
    let project = TestProject::init("robot");
    for node in ["speaker", "listener"] {
        std::fs::remove_file(project.path(&format!("configs/nodes/@mecha10/{node}/config.json")))
            .expect("remove config");
    }
    let out = project.run(&["dev", "--for", "6"]);
    assert_success(&out, "mecha10 dev without node configs");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("config: defaults"),
        "{}",
        text(&out)
    );
    assert!(
        !heard(&project.log("listener")).is_empty(),
        "the default /chatter topic did not connect them:\n{}",
        text(&out)
    );
}
