//! `mecha10 behavior validate|show`, `mecha10 build`'s behavior check, and the
//! behavior-executor under `mecha10 dev`, with the real binary on a fresh project.

mod support;

use support::{assert_fails_with, assert_success, text, TestProject};

/// The spec's `my_behavior`: move 2 s, then wait 1 s.
const MY_BEHAVIOR: &str = r#"{
  "$schema": "https://mecha10.dev/schemas/behavior-composition-v1.json",
  "name": "my_behavior",
  "description": "My custom behavior",
  "root": {
    "type": "sequence",
    "children": [
      {
        "type": "node",
        "node": "move",
        "config": {
          "topic": "/motor/cmd_vel",
          "linear": 0.5,
          "angular": 0.0,
          "duration_secs": 2.0
        }
      },
      {
        "type": "node",
        "node": "timer",
        "config": {
          "duration_secs": 1.0
        }
      }
    ]
  }
}
"#;

/// `my_behavior` with a misspelt action in its second child (line 20).
fn broken_behavior() -> String {
    MY_BEHAVIOR.replace("\"node\": \"timer\"", "\"node\": \"timr\"")
}

#[test]
fn validate_passes_on_the_template_behaviors() {
    let project = TestProject::init("robot");
    let out = project.run(&["behavior", "validate"]);
    assert_success(&out, "mecha10 behavior validate");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("ok behaviors/idle_wander.json"),
        "{}",
        text(&out)
    );
    assert!(
        stdout.contains("ok behaviors/patrol_simple.json"),
        "{}",
        text(&out)
    );
    assert!(stdout.contains("2 behavior files valid"), "{}", text(&out));
}

#[test]
fn validate_fails_on_a_broken_file_with_its_place_and_json_path() {
    let project = TestProject::init("robot");
    project.write("behaviors/my_behavior.json", &broken_behavior());
    let out = project.run(&["behavior", "validate"]);
    assert_fails_with(
        &out,
        1,
        &[
            "mecha10: behaviors/my_behavior.json:20:17: root.children[1].node: unknown action `timr`; did you mean `timer`?",
            "20 |         \"node\": \"timr\",",
            "mecha10: 1 error in 1 of 3 behavior files",
        ],
    );
    // By name and by file, only what is named is checked.
    let out = project.run(&["behavior", "validate", "patrol_simple"]);
    assert_success(&out, "validate patrol_simple");
    let out = project.run(&["behavior", "validate", "behaviors/my_behavior.json"]);
    assert_fails_with(
        &out,
        1,
        &["my_behavior.json:20:17", "1 error in 1 of 1 behavior file"],
    );
    let out = project.run(&["behavior", "validate", "patrol_simpel"]);
    assert_fails_with(
        &out,
        1,
        &[
            "no behavior `patrol_simpel`",
            "did you mean `patrol_simple`?",
        ],
    );
}

#[test]
fn build_checks_every_behavior_file() {
    let project = TestProject::init("robot");
    let out = project.run(&["build"]);
    assert_success(&out, "mecha10 build");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("2 behavior files valid"),
        "{}",
        text(&out)
    );
    project.write("behaviors/my_behavior.json", &broken_behavior());
    let out = project.run(&["build"]);
    assert_fails_with(
        &out,
        1,
        &["behaviors/my_behavior.json:20:17: root.children[1].node"],
    );
}

#[test]
fn show_prints_the_outline_of_patrol_simple() {
    let project = TestProject::init("robot");
    let out = project.run(&["behavior", "show", "patrol_simple"]);
    assert_success(&out, "mecha10 behavior show");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(lines[0].starts_with("patrol_simple"), "{stdout}");
    assert_eq!(lines[1], "└─ sequence", "{stdout}");
    assert_eq!(
        lines[2],
        r#"   ├─ move {"angular":0.0,"duration_secs":2.0,"linear":0.5,"topic":"/motor/cmd_vel"}"#
    );
    assert_eq!(lines[3], r#"   ├─ timer {"duration_secs":0.5}"#);
    assert_eq!(lines.len(), 2 + 16, "{stdout}");
    let out = project.run(&["behavior", "show", "patrol"]);
    assert_fails_with(
        &out,
        1,
        &["no behavior `patrol`", "behavior `patrol` does not load"],
    );
}

#[test]
fn dev_runs_my_behavior_to_success_once_with_on_finish_stop() {
    let project = TestProject::init("robot");
    project.write("behaviors/my_behavior.json", MY_BEHAVIOR);
    let config = project
        .read("configs/nodes/@mecha10/behavior-executor/config.json")
        .replace("\"idle_wander\"", "\"my_behavior\"")
        .replace(r#""on_finish": "restart""#, r#""on_finish": "stop""#);
    project.write(
        "configs/nodes/@mecha10/behavior-executor/config.json",
        &config,
    );
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["bt"] =
            serde_json::json!({"nodes": ["@mecha10/behavior-executor"]});
    });
    let out = project.run(&["dev", "--mode", "bt", "--for", "6"]);
    assert_success(&out, "mecha10 dev --mode bt");
    let log = project.log("behavior-executor");
    assert!(
        log.contains("loaded behavior `my_behavior` from behaviors/my_behavior.json (3 nodes); ticking at 5 Hz"),
        "{log}\n{}",
        text(&out)
    );
    // 3 s at 5 Hz: 16 ticks, one more if the wall clock is late on the last.
    assert!(
        log.contains("behavior `my_behavior` finished: success after 1"),
        "{log}"
    );
    assert!(
        log.contains("on_finish is `stop`, so it waits for `resume`"),
        "{log}"
    );
    assert!(log.contains("tick stats: 1"), "{log}");
    assert!(log.contains("0 overruns of the 200.0 ms period"), "{log}");
}

#[test]
fn dev_reports_a_broken_behavior_with_its_place_before_starting_the_executor() {
    let project = TestProject::init("robot");
    project.write("behaviors/idle_wander.json", &broken_behavior());
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["bt"] =
            serde_json::json!({"nodes": ["@mecha10/behavior-executor"]});
    });
    let out = project.run(&["dev", "--mode", "bt", "--for", "3"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("behaviors/idle_wander.json:20:17: root.children[1].node"),
        "{}",
        text(&out)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        !stdout.contains("started behavior-executor"),
        "the executor must not start: {}",
        text(&out)
    );
}
