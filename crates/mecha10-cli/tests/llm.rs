//! `@mecha10/llm-command` end to end: `mecha10 dev` with the simulation bridge, llm-command
//! pointed at a chat-completions server this test runs, a speaker saying the commands and a
//! listener logging `/ai/response` and `/odom`. The server answers each request from a
//! script: a good move, prose, a 500, silence past the timeout, a move over the limits, and a
//! 401 that echoes the key.

mod support;

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{json, Value};
use support::{assert_success, text, TestProject};

const KEY: &str = "sk-test-SECRET0123456789";

/// One scripted answer.
enum Reply {
    /// HTTP status and body.
    Http(u16, Value),
    /// Read the request and say nothing for this long.
    Silence(Duration),
}

/// A chat-completions answer whose assistant message is `content`.
fn chat(content: &str) -> Reply {
    Reply::Http(
        200,
        json!({
            "id": "chatcmpl-test",
            "object": "chat.completion",
            "choices": [{
                "index": 0,
                "message": { "role": "assistant", "content": content },
                "finish_reason": "stop"
            }]
        }),
    )
}

/// What the server saw of one request.
#[derive(Debug, Clone)]
struct Request {
    line: String,
    authorization: Option<String>,
    body: Value,
}

/// An answer that asks nothing of the robot.
fn idle() -> Reply {
    chat(r#"{"reply": "nothing to do", "action": {"type": "none"}}"#)
}

/// Serves `script` one answer per request, in order, then idle answers; returns its base URL
/// and what it was asked. Until `ready()` it answers idly: the nodes start together, so the
/// first answers may go out before the listener's subscription has reached llm-command.
fn serve(
    script: Vec<Reply>,
    ready: impl Fn() -> bool + Send + 'static,
) -> (String, Arc<Mutex<Vec<Request>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let url = format!("http://{}/v1", listener.local_addr().expect("addr"));
    let seen = Arc::new(Mutex::new(Vec::new()));
    let log = seen.clone();
    std::thread::spawn(move || {
        let mut script = script.into_iter();
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            let reply = if ready() {
                script.next().unwrap_or_else(idle)
            } else {
                idle()
            };
            // Answers are handed out in arrival order; each is sent on a thread of its own, so
            // a silent one holds up nothing else.
            let log = log.clone();
            std::thread::spawn(move || {
                if let Some(request) = read_request(&stream) {
                    log.lock().expect("lock").push(request);
                }
                answer(stream, reply);
            });
        }
    });
    (url, seen)
}

fn read_request(stream: &TcpStream) -> Option<Request> {
    let mut reader = BufReader::new(stream.try_clone().ok()?);
    let mut line = String::new();
    reader.read_line(&mut line).ok()?;
    let mut length = 0;
    let mut authorization = None;
    loop {
        let mut header = String::new();
        reader.read_line(&mut header).ok()?;
        let header = header.trim_end();
        if header.is_empty() {
            break;
        }
        let (name, value) = header.split_once(':')?;
        match name.to_ascii_lowercase().as_str() {
            "content-length" => length = value.trim().parse().ok()?,
            "authorization" => authorization = Some(value.trim().to_owned()),
            _ => {}
        }
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).ok()?;
    Some(Request {
        line: line.trim_end().to_owned(),
        authorization,
        body: serde_json::from_slice(&body).ok()?,
    })
}

fn answer(mut stream: TcpStream, reply: Reply) {
    match reply {
        Reply::Silence(d) => std::thread::sleep(d),
        Reply::Http(status, body) => {
            let body = body.to_string();
            let _ = write!(
                stream,
                "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
                body.len()
            );
        }
    }
}

/// The JSON messages the listener logged after `prefix`.
fn heard(log: &str, prefix: &str) -> Vec<Value> {
    log.lines()
        .filter_map(|l| l.split_once(prefix))
        .filter_map(|(_, json)| serde_json::from_str(json.trim()).ok())
        .collect()
}

/// A project whose `llm` mode runs llm-command against `base_url`, its `topics` in the spec's
/// flat form (what `add` writes is the `publishes`/`subscribes` form; both are read).
fn llm_project(project: &TestProject, base_url: &str) {
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["llm"] = json!({
            "nodes": [
                "@mecha10/simulation-bridge",
                "@mecha10/llm-command",
                "@mecha10/speaker",
                "@mecha10/listener"
            ]
        });
    });
    let both = |section: String| format!("{{ \"dev\": {section}, \"production\": {section} }}");
    project.write(
        "configs/nodes/@mecha10/llm-command/config.json",
        &both(format!(
            r#"{{
                "provider": "openai",
                "llm_model": "test-model",
                "temperature": 0.2,
                "base_url": "{base_url}",
                "timeout_secs": 1,
                "topics": {{ "command_in": "/ai/command", "response_out": "/ai/response" }}
            }}"#
        )),
    );
    project.write(
        "configs/nodes/@mecha10/speaker/config.json",
        &both(
            r#"{ "interval_secs": 1, "message_prefix": "drive forward",
                 "topics": { "publishes": [{ "output": "/ai/command" }] } }"#
                .into(),
        ),
    );
    project.write(
        "configs/nodes/@mecha10/listener/config.json",
        &both(
            r#"{ "topics": { "subscribes": [{ "input": "/ai/response" }, { "odom": "/odom" }] } }"#
                .into(),
        ),
    );
}

#[test]
fn answers_move_the_simulated_robot_and_every_failure_is_said_without_motion_or_the_key() {
    let project = TestProject::init("robot");
    let listener_log = project.path("logs/listener.log");
    let script = vec![
        chat(
            r#"{"reply": "Driving forward.", "action": {"type": "move", "linear": 0.3, "angular": 0, "duration_secs": 2}}"#,
        ),
        chat("Sure! I would love to drive forward for you."),
        Reply::Http(500, json!({"error": {"message": "model overloaded"}})),
        Reply::Silence(Duration::from_secs(3)),
        chat(
            r#"{"reply": "Fast!", "action": {"type": "move", "linear": 5, "angular": 0, "duration_secs": 1}}"#,
        ),
        Reply::Http(
            401,
            json!({"error": {"message": format!("Incorrect API key provided: {KEY}.")}}),
        ),
    ];
    // Once the listener has heard an answer, it hears every later one.
    let (url, seen) = serve(script, move || {
        std::fs::read_to_string(&listener_log).is_ok_and(|log| log.contains("heard: "))
    });
    llm_project(&project, &url);
    let out = project.run_env(
        &["dev", "--mode", "llm", "--for", "14"],
        &[("OPENAI_API_KEY", KEY)],
    );
    assert_success(&out, "mecha10 dev --mode llm");
    let log = project.log("listener");
    let all = heard(&log, "heard: ");
    let script_starts = all
        .iter()
        .position(|r| r["reply"] != "nothing to do")
        .unwrap_or(all.len());
    let responses = &all[script_starts..];
    assert!(
        responses.len() >= 6,
        "too few responses:\n{log}\n{}",
        project.log("llm-command")
    );

    // 1. A good answer: a move, on the motor's topic (no teleop runs), and the robot moves.
    let good = &responses[0];
    assert_eq!(good["ok"], true, "{good}");
    assert_eq!(good["reply"], "Driving forward.");
    assert_eq!(
        good["action"],
        json!({"type": "move", "linear": 0.3, "angular": 0.0, "duration_secs": 2.0})
    );
    assert_eq!(good["drove_on"], "/motor/cmd_vel");
    let xs: Vec<f64> = heard(&log, "heard on /odom: ")
        .iter()
        .filter_map(|o| o["x"].as_f64())
        .collect();
    let (first, furthest) = (
        xs.first().copied().unwrap_or_default(),
        xs.iter().copied().fold(f64::MIN, f64::max),
    );
    assert!(
        furthest - first > 0.3,
        "the rover moved {} m:\n{}",
        furthest - first,
        project.log("simulation-bridge")
    );

    // 2.-4. Prose, a 500 and a timeout: errors, no action.
    let errors: Vec<&str> = responses[1..4]
        .iter()
        .map(|r| {
            assert_eq!(
                (&r["ok"], &r["action"]),
                (&json!(false), &Value::Null),
                "{r}"
            );
            r["error"].as_str().unwrap_or_default()
        })
        .collect();
    assert!(
        errors[0].starts_with("the model's answer is not the asked-for JSON"),
        "{}",
        errors[0]
    );
    assert!(
        errors[1].contains("HTTP 500 (a server error): model overloaded"),
        "{}",
        errors[1]
    );
    assert!(errors[2].contains("timed out"), "{}", errors[2]);

    // 5. Over the limit: clamped to the motor's 1 m/s (the template's motor config), and said.
    let fast = &responses[4];
    assert_eq!(fast["action"]["linear"], 1.0, "{fast}");
    assert!(
        fast["notes"][0]
            .as_str()
            .is_some_and(|n| n.contains("linear 5 m/s is over the limit; clamped to 1 m/s")),
        "{fast}"
    );

    // 6. A 401 that echoes the key: said, with the key taken out.
    let denied = responses[5]["error"].as_str().unwrap_or_default();
    assert!(denied.contains("HTTP 401 (access denied)"), "{denied}");
    assert!(denied.contains("provided: [redacted]."), "{denied}");

    // The requests: the chat-completions wire format, with the key, the spec's model fields
    // and the command.
    let requests = seen.lock().expect("lock").clone();
    let request = &requests[0];
    assert_eq!(request.line, "POST /v1/chat/completions HTTP/1.1");
    assert_eq!(
        request.authorization.as_deref(),
        Some(&*format!("Bearer {KEY}"))
    );
    assert_eq!(request.body["model"], "test-model");
    assert_eq!(request.body["temperature"], 0.2);
    assert!(
        request.body["messages"][1]["content"]
            .as_str()
            .is_some_and(|c| c.starts_with("drive forward #")),
        "{}",
        request.body
    );
    assert_eq!(request.body["response_format"]["type"], "json_object");

    // The key is in no log and no output.
    let secret = &KEY[8..];
    assert!(!text(&out).contains(secret), "{}", text(&out));
    for entry in std::fs::read_dir(project.path("logs")).expect("logs") {
        let path = entry.expect("entry").path();
        let content = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(!content.contains(secret), "{} has the key", path.display());
    }
}

#[test]
fn add_writes_the_spec_config_in_the_common_topics_form_and_build_accepts_it() {
    let project = TestProject::init("robot");
    let out = project.run(&["add", "llm-command"]);
    assert_success(&out, "mecha10 add llm-command");
    let config: Value =
        serde_json::from_str(&project.read("configs/nodes/@mecha10/llm-command/config.json"))
            .expect("json");
    assert_eq!(
        config["dev"],
        json!({
            "provider": "openai",
            "llm_model": "gpt-4o-mini",
            "temperature": 0.7,
            "topics": {
                "publishes": [{ "response_out": "/ai/response" }],
                "subscribes": [{ "command_in": "/ai/command" }]
            }
        })
    );
    assert_eq!(config["production"]["llm_model"], "gpt-4o");
    assert_success(&project.run(&["build"]), "mecha10 build");

    project.write(
        "configs/nodes/@mecha10/llm-command/config.json",
        r#"{ "dev": { "base_url": "localhost:8080" }, "production": {} }"#,
    );
    support::assert_fails_with(
        &project.run(&["build"]),
        1,
        &[
            "configs/nodes/@mecha10/llm-command/config.json",
            "dev.base_url",
            "is not an http:// or https:// URL",
        ],
    );
}

/// `topology` (text and JSON) and `check` for the project as it is.
fn topology_and_check(project: &TestProject) -> [String; 3] {
    let stdout = |args: &[&str]| {
        let out = project.run(args);
        assert_success(&out, &args.join(" "));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let mut json: Value =
        serde_json::from_str(&stdout(&["topology", "--format", "json"])).expect("topology json");
    // The two forms list the node's entries in another order (a flat entry comes after the
    // lists); the edges are the same.
    json["edges"]
        .as_array_mut()
        .expect("edges")
        .sort_by_key(|e| e.to_string());
    [
        stdout(&["topology"]),
        serde_json::to_string_pretty(&json).expect("json"),
        stdout(&["check"]),
    ]
}

#[test]
fn topology_and_check_show_the_flat_and_the_common_topics_form_alike() {
    let project = TestProject::init("robot");
    assert_success(
        &project.run(&["add", "llm-command"]),
        "mecha10 add llm-command",
    );
    let common = topology_and_check(&project);
    assert!(
        common[0].contains("/ai/command") && common[0].contains("/ai/response"),
        "{}",
        common[0]
    );
    let section = r#"{ "provider": "openai", "llm_model": "gpt-4o-mini", "temperature": 0.7,
        "topics": { "command_in": "/ai/command", "response_out": "/ai/response" } }"#;
    project.write(
        "configs/nodes/@mecha10/llm-command/config.json",
        &format!("{{ \"dev\": {section}, \"production\": {section} }}"),
    );
    let flat = topology_and_check(&project);
    for (what, (common, flat)) in ["topology", "topology --format json", "check"]
        .iter()
        .zip(common.iter().zip(&flat))
    {
        assert_eq!(common, flat, "{what} differs between the two forms");
    }
}
