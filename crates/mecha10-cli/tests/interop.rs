//! Plain zenoh programs see and reach Mecha10 topics: the official Python client
//! (`eclipse-zenoh`, in the shared test venv) beside a running `mecha10 dev`, in client mode
//! against the session's router, running the example of docs/ARCHITECTURE.md.

mod support;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;
use support::{assert_success, TestProject};

/// A child process, stopped when dropped: `mecha10 dev` with SIGINT, the others killed.
struct Running {
    child: Child,
    interrupt: bool,
}

impl Drop for Running {
    fn drop(&mut self) {
        if self.interrupt {
            // SAFETY: kill(2) on our own child's pid.
            unsafe {
                libc::kill(self.child.id() as libc::pid_t, libc::SIGINT);
            }
        } else {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// Polls `ready` until it holds, failing after 60 s.
fn until(what: &str, ready: impl FnMut() -> bool) {
    support::until(what, Duration::from_secs(60), ready);
}

fn session_file(project: &TestProject) -> Value {
    std::fs::read_to_string(project.path(".mecha10/session.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null)
}

/// `mecha10 dev` with the speaker and the listener, once the listener hears the speaker;
/// and the session's router endpoint.
fn start(project: &TestProject) -> (Running, String) {
    let child = support::mecha10(&project.path(""))
        .args(["dev", "--for", "300"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start mecha10 dev");
    let session = Running {
        child,
        interrupt: true,
    };
    until("the session's router and both nodes", || {
        let file = session_file(project);
        file["router"].is_string()
            && ["speaker", "listener"]
                .iter()
                .all(|n| file["nodes"][n]["state"] == "running")
    });
    until("the listener's first message", || {
        project
            .log("listener")
            .contains("heard: Hello from speaker")
    });
    let router = session_file(project)["router"]
        .as_str()
        .expect("router")
        .to_owned();
    (session, router)
}

fn chatter_py() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/chatter.py")
}

fn python(venv: &Path, router: &str, args: &[&str]) -> Command {
    let mut c = Command::new(venv.join("bin/python"));
    c.arg(chatter_py()).arg(router).args(args);
    c
}

/// The lines a child prints, as they come, from a thread.
fn lines(stdout: ChildStdout) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { return };
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    rx
}

/// `chatter.py listen`: the speaker's messages, every one of them from the first heard.
fn assert_python_hears_every_message(venv: &Path, router: &str, what: &str) {
    let count = 30;
    let listen = python(venv, router, &["listen", &count.to_string()])
        .stdout(Stdio::piped())
        .spawn()
        .expect("run chatter.py listen");
    let mut listen = Running {
        child: listen,
        interrupt: false,
    };
    let heard = lines(listen.child.stdout.take().expect("stdout"));
    let deadline = Instant::now() + Duration::from_secs(60);
    let messages: Vec<Value> = (0..count)
        .map(|_| {
            let line = heard
                .recv_timeout(deadline.saturating_duration_since(Instant::now()))
                .unwrap_or_else(|_| panic!("{what}: chatter.py listen printed too little"));
            serde_json::from_str(&line).expect("a JSON line")
        })
        .collect();
    let status = listen.child.wait().expect("chatter.py listen ends");
    assert!(status.success(), "{what}: chatter.py listen: {status}");
    let first = messages[0]["seq"].as_u64().expect("seq");
    for (i, m) in messages.iter().enumerate() {
        assert_eq!(m["publisher"], "speaker", "{what}: {m}");
        assert_eq!(m["encoding"], "json", "{what}: {m}");
        assert_eq!(m["seq"].as_u64(), Some(first + i as u64), "{what}: {m}");
        let text = m["data"]["message"].as_str().unwrap_or_default();
        assert_eq!(
            text,
            format!("Hello from speaker #{}", first + i as u64 + 1)
        );
    }
}

#[test]
fn python_hears_every_message_and_is_heard_with_and_without_mecha10_subscribers() {
    let venv = support::shared_test_venv();
    let project = TestProject::init("robot");
    let fast = r#"{ "dev": { "interval_secs": 0.05 }, "production": { "interval_secs": 0.05 } }"#;
    project.write("configs/nodes/@mecha10/speaker/config.json", fast);
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["solo"] = serde_json::json!({ "nodes": ["@mecha10/speaker"] });
    });
    let (session, router) = start(&project);

    // Beside the listener, which reads the speaker's shared-memory ring.
    assert_python_hears_every_message(&venv, &router, "beside the listener");

    // Python talks, the listener hears.
    let talk = python(&venv, &router, &["talk"])
        .stdout(Stdio::null())
        .spawn()
        .expect("run chatter.py talk");
    let talk = Running {
        child: talk,
        interrupt: false,
    };
    until("Python's message in the listener's log", || {
        project
            .log("listener")
            .contains("heard: Hello from Python #")
    });

    // And a Mecha10 tool sees where it came from.
    let echo = support::mecha10(&project.root)
        .args(["topics", "echo", "/chatter", "--json"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("run topics echo");
    let mut echo = Running {
        child: echo,
        interrupt: false,
    };
    let echoed = lines(echo.child.stdout.take().expect("stdout"));
    let deadline = Instant::now() + Duration::from_secs(60);
    let from_python = loop {
        let line = echoed
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("a message from Python in `topics echo`");
        let m: Value = serde_json::from_str(&line).expect("a JSON line");
        if m["publisher"] != "speaker" {
            break m;
        }
    };
    assert_eq!(from_python["publisher"], "zenoh:foreign", "{from_python}");
    let text = from_python["data"]["message"].as_str().unwrap_or_default();
    assert!(text.starts_with("Hello from Python #"), "{from_python}");
    drop(echo);
    drop(talk);

    // With no Mecha10 subscriber left.
    let out = project.run(&["mode", "solo"]);
    assert_success(&out, "mode solo");
    until("the listener gone", || {
        session_file(&project)["nodes"].get("listener").is_none()
    });
    assert_python_hears_every_message(&venv, &router, "with no Mecha10 subscriber");
    drop(session);
}

#[test]
fn the_architecture_guide_shows_the_tested_python_example() {
    let guide = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/ARCHITECTURE.md"),
    )
    .expect("docs/ARCHITECTURE.md");
    let example = std::fs::read_to_string(chatter_py()).expect("chatter.py");
    let block = format!("```python\n{example}```\n");
    assert!(
        guide.contains(&block),
        "docs/ARCHITECTURE.md lacks tests/python/chatter.py as a ```python block"
    );
}
