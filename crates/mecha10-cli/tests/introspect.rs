//! `mecha10 topics`, `mecha10 nodes list` and `mecha10 status` against a real `mecha10 dev`
//! session that the test starts: the template's speaker (at 10 Hz here) and listener.

mod support;

use std::process::{Child, Stdio};
use std::time::Duration;

use serde_json::Value;
use support::{assert_success, text, TestProject};

/// A running `mecha10 dev`, stopped with SIGINT when dropped.
struct Session {
    child: Child,
}

impl Drop for Session {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGINT);
        }
        let _ = self.child.wait();
    }
}

/// Polls `ready` until it holds, failing after 30 s.
fn until(what: &str, ready: impl FnMut() -> bool) {
    support::until(what, Duration::from_secs(30), ready);
}

fn start(project: &TestProject) -> Session {
    let child = support::mecha10(&project.path(""))
        .args(["dev", "--for", "120"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start mecha10 dev");
    let session = Session { child };
    until("the session's router and both nodes", || {
        let Ok(text) = std::fs::read_to_string(project.path(".mecha10/session.json")) else {
            return false;
        };
        let Ok(file) = serde_json::from_str::<Value>(&text) else {
            return false;
        };
        file["router"].is_string()
            && ["speaker", "listener"]
                .iter()
                .all(|n| file["nodes"][n]["state"] == "running")
    });
    // The listener hears the speaker: routes are up.
    until("the listener's first message", || {
        project.log("listener").contains("heard: ")
    });
    session
}

#[test]
fn topics_nodes_and_status_see_the_running_session() {
    let project = TestProject::init("robot");
    // At 10 Hz, and publishing reliably, which `topics list` shows.
    let env = r#"{ "interval_secs": 0.1, "topics": { "publishes": [{ "output": { "topic": "/chatter", "reliability": "reliable" } }] } }"#;
    let both = format!(r#"{{ "dev": {env}, "production": {env} }}"#);
    project.write("configs/nodes/@mecha10/speaker/config.json", &both);
    let session = start(&project);

    // echo: the speaker's messages, with who sent them.
    let out = project.run(&["topics", "echo", "/chatter", "--count", "3", "--json"]);
    assert_success(&out, "topics echo");
    let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(lines.len(), 3, "{}", text(&out));
    for line in &lines {
        assert_eq!(line["topic"], "/chatter");
        assert_eq!(line["publisher"], "speaker");
        let message = line["data"]["message"].as_str().unwrap_or_default();
        assert!(message.starts_with("Hello from speaker #"), "{line}");
    }
    assert!(lines[1]["seq"].as_u64() > lines[0]["seq"].as_u64());

    // pub: reaches the listener.
    let out = project.run(&[
        "topics",
        "pub",
        "/chatter",
        r#"{"message": "from the test", "count": 0}"#,
    ]);
    assert_success(&out, "topics pub");
    until("the published message in the listener's log", || {
        project.log("listener").contains("heard: from the test")
    });

    // hz: the speaker's 10 Hz, within 10 %.
    let out = project.run(&["topics", "hz", "/chatter", "--for", "3"]);
    assert_success(&out, "topics hz");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let last = stdout.lines().last().unwrap_or_default();
    let rate: f64 = last
        .strip_prefix("average rate: ")
        .and_then(|r| r.split_whitespace().next())
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("no rate in {stdout}"));
    assert!((rate - 10.0).abs() <= 1.0, "{rate} Hz:\n{stdout}");

    // list: the topic, its rate, who publishes and who reads it.
    let out = project.run(&["topics", "list", "--json"]);
    assert_success(&out, "topics list");
    let topics: Value = serde_json::from_slice(&out.stdout).expect("json");
    let chatter = topics
        .as_array()
        .and_then(|t| t.iter().find(|t| t["topic"] == "/chatter"))
        .unwrap_or_else(|| panic!("no /chatter in {topics}"));
    assert_eq!(chatter["publishers"], serde_json::json!(["speaker"]));
    assert_eq!(chatter["subscribers"], serde_json::json!(["listener"]));
    let rate = chatter["rate_hz"].as_f64().unwrap_or_default();
    assert!((rate - 10.0).abs() <= 2.0, "{chatter}");
    // Each endpoint's QoS, as its announcement says.
    assert_eq!(
        chatter["publisher_qos"],
        serde_json::json!([{ "node": "speaker", "reliability": "reliable", "durability": "volatile" }])
    );
    assert_eq!(
        chatter["subscriber_qos"],
        serde_json::json!([{ "node": "listener", "reliability": "best_effort", "durability": "volatile" }])
    );
    let out = project.run(&["topics", "list"]);
    assert_success(&out, "topics list");
    assert!(
        text(&out).contains("speaker [reliable] -> listener")
            && text(&out).contains("[...]: the endpoint's QoS"),
        "{}",
        text(&out)
    );

    // nodes list and status: the supervisor's view.
    let out = project.run(&["nodes", "list", "--json"]);
    assert_success(&out, "nodes list");
    let nodes: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(nodes["speaker"]["state"], "running", "{nodes}");
    assert!(nodes["listener"]["pid"].as_u64().is_some(), "{nodes}");
    let out = project.run(&["status"]);
    assert_success(&out, "status");
    assert!(
        text(&out).contains("mode `dev`, environment dev")
            && text(&out).contains("nodes: 2 of 2 running"),
        "{}",
        text(&out)
    );

    // The session ends: its file goes, and the tools say there is nothing to join.
    drop(session);
    assert!(!project.path(".mecha10/session.json").exists());
    let out = project.run(&["topics", "list"]);
    support::assert_fails_with(&out, 1, &["no bus to join", "start `mecha10 dev`"]);
}

/// The session file's node table.
fn nodes(project: &TestProject) -> Value {
    std::fs::read_to_string(project.path(".mecha10/session.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .map(|v| v["nodes"].clone())
        .unwrap_or(Value::Null)
}

#[test]
fn mode_switches_only_the_difference_of_a_running_session() {
    let project = TestProject::init("robot");
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["both"] = serde_json::json!({
            "nodes": ["@mecha10/speaker", "@mecha10/listener", "@mecha10/teleop"]
        });
    });
    let out = project.run(&["mode", "both"]);
    support::assert_fails_with(
        &out,
        1,
        &["no session is running", "mecha10 dev --mode both"],
    );

    let session = start(&project);
    let before = nodes(&project);
    let out = project.run(&["mode", "both"]);
    assert_success(&out, "mode both");
    assert!(
        text(&out).contains("switching to mode `both`: stopping nothing, starting teleop"),
        "{}",
        text(&out)
    );
    until("teleop running", || {
        nodes(&project)["teleop"]["state"] == "running"
    });
    let after = nodes(&project);
    for shared in ["speaker", "listener"] {
        assert_eq!(
            after[shared]["pid"], before[shared]["pid"],
            "{shared} kept its process"
        );
    }

    let out = project.run(&["mode", "nosuch"]);
    support::assert_fails_with(
        &out,
        1,
        &["unknown mode `nosuch`", "the modes are: both, dev"],
    );

    let out = project.run(&["mode", "dev"]);
    assert_success(&out, "mode dev");
    until("teleop gone", || nodes(&project).get("teleop").is_none());
    assert_eq!(nodes(&project)["speaker"]["pid"], before["speaker"]["pid"]);
    drop(session);
}
