//! `mecha10 topology` and `mecha10 check` on real projects: a fresh one is clean, each
//! warning has a project that shows it, and `check` fails on a broken config or behavior
//! file, naming the file, line and column.

mod support;

use serde_json::{json, Value};
use support::{assert_fails_with, assert_success, text, TestProject};

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `mecha10 topology --format json [args]`, parsed.
fn topology_json(project: &TestProject, args: &[&str]) -> Value {
    let mut all = vec!["topology", "--format", "json"];
    all.extend_from_slice(args);
    let out = project.run(&all);
    assert_success(&out, "mecha10 topology --format json");
    serde_json::from_str(&stdout(&out))
        .unwrap_or_else(|e| panic!("topology JSON does not parse: {e}\n{}", text(&out)))
}

/// The warnings of a topology document as `(kind, topic, nodes)`.
fn warnings(doc: &Value) -> Vec<(String, Value, Value)> {
    doc["warnings"]
        .as_array()
        .expect("warnings list")
        .iter()
        .map(|w| {
            (
                w["kind"].as_str().unwrap_or_default().to_string(),
                w["topic"].clone(),
                w["nodes"].clone(),
            )
        })
        .collect()
}

/// Lists a custom node in `nodes.custom` and in `mode`, with `config` as its file (none
/// when `None`). Topology and check read only its config, so no crate is needed.
fn add_custom(project: &TestProject, name: &str, mode: &str, config: Option<Value>) {
    if let Some(config) = config {
        project.write(
            &format!("configs/nodes/@local/{name}/config.json"),
            &serde_json::to_string_pretty(&config).expect("json"),
        );
    }
    project.edit_project(|p| {
        p["nodes"]["custom"]
            .as_array_mut()
            .expect("custom list")
            .push(json!({"name": name, "path": format!("nodes/{name}")}));
        p["lifecycle"]["modes"][mode]["nodes"]
            .as_array_mut()
            .expect("mode nodes")
            .push(json!(name));
    });
}

fn both(section: Value) -> Value {
    json!({"dev": section.clone(), "production": section})
}

#[test]
fn a_fresh_project_has_no_topology_warnings_and_passes_check() {
    let project = TestProject::init("robot");
    let out = project.run(&["topology"]);
    assert_success(&out, "mecha10 topology");
    let table = stdout(&out);
    assert!(table.ends_with("\nno warnings\n"), "{table}");
    assert!(
        table.contains("/chatter  @mecha10/speaker (output)  @mecha10/listener (input)"),
        "{table}"
    );
    assert!(
        table.contains("/teleop/cmd     (outside)"),
        "operator input shown as coming from outside:\n{table}"
    );
    let doc = topology_json(&project, &[]);
    assert_eq!(warnings(&doc), []);
    let check = project.run(&["check", "--strict"]);
    assert_success(&check, "mecha10 check --strict on a fresh project");
    assert!(
        String::from_utf8_lossy(&check.stderr).contains("check passed"),
        "{}",
        text(&check)
    );
}

#[test]
fn json_has_the_nodes_and_edges_including_the_behavior_trees_commands() {
    let project = TestProject::init("robot");
    let doc = topology_json(&project, &[]);
    assert_eq!(doc["version"], 1);
    assert_eq!(doc["project"], "robot");
    assert_eq!(doc["environment"], "dev");
    let edges = doc["edges"].as_array().expect("edges");
    for edge in [
        json!({"node": "@mecha10/speaker", "topic": "/chatter", "direction": "publishes", "name": "output", "from": "config"}),
        json!({"node": "@mecha10/listener", "topic": "/chatter", "direction": "subscribes", "name": "input", "from": "config"}),
        json!({"node": "@mecha10/behavior-executor", "topic": "/motor/cmd_vel", "direction": "publishes", "name": "idle_wander", "from": "behavior"}),
        json!({"node": "@mecha10/simulation-bridge", "topic": "/motor/cmd_vel", "direction": "subscribes", "name": "cmd_vel", "from": "defaults"}),
    ] {
        assert!(edges.contains(&edge), "no edge {edge}: {doc:#}");
    }
    let executor = doc["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .find(|n| n["name"] == "@mecha10/behavior-executor")
        .expect("executor node");
    assert_eq!(executor["behavior"], "idle_wander");
    assert_eq!(executor["modes"], json!(["simulation"]));
    assert_eq!(executor["kind"], "framework");
}

#[test]
fn a_cmd_vel_entry_in_the_executors_topics_moves_the_trees_commands_in_the_graph() {
    let project = TestProject::init("robot");
    let path = "configs/nodes/@mecha10/behavior-executor/config.json";
    let mut config: Value = serde_json::from_str(&project.read(path)).expect("json");
    for env in ["dev", "production"] {
        config[env]["topics"]["publishes"]
            .as_array_mut()
            .expect("publishes")
            .push(json!({"cmd_vel": "/robot2/cmd_vel"}));
    }
    project.write(path, &serde_json::to_string_pretty(&config).expect("json"));
    let doc = topology_json(&project, &[]);
    let edges: Vec<&Value> = doc["edges"]
        .as_array()
        .expect("edges")
        .iter()
        .filter(|e| e["node"] == "@mecha10/behavior-executor" && e["direction"] == "publishes")
        .collect();
    assert_eq!(
        edges,
        [
            &json!({"node": "@mecha10/behavior-executor", "topic": "/behavior/status", "direction": "publishes", "name": "status", "from": "config"}),
            &json!({"node": "@mecha10/behavior-executor", "topic": "/robot2/cmd_vel", "direction": "publishes", "name": "idle_wander", "from": "behavior"}),
        ],
        "{doc:#}"
    );
}

#[test]
fn motor_added_to_the_simulation_mode_gives_two_odometry_publishers() {
    let project = TestProject::init("robot");
    assert_success(
        &project.run(&["add", "motor", "--mode", "simulation"]),
        "mecha10 add motor --mode simulation",
    );
    let doc = topology_json(&project, &["--mode", "simulation"]);
    assert_eq!(
        warnings(&doc),
        [(
            "rival_publishers".to_string(),
            json!("/odom"),
            json!(["@mecha10/motor", "@mecha10/simulation-bridge"])
        )]
    );
    let out = project.run(&["topology", "--mode", "simulation"]);
    assert!(
        stdout(&out).contains(
            "warning (simulation): 2 nodes publish `/odom`: @mecha10/motor, @mecha10/simulation-bridge"
        ),
        "{}",
        text(&out)
    );
    // A warning alone passes `check`; `--strict` makes it fail.
    let check = project.run(&["check"]);
    assert_success(&check, "mecha10 check with a warning");
    assert!(
        String::from_utf8_lossy(&check.stderr).contains("2 nodes publish `/odom`"),
        "{}",
        text(&check)
    );
    assert_fails_with(
        &project.run(&["check", "--strict"]),
        1,
        &["2 nodes publish `/odom`", "--strict fails on warnings"],
    );
}

#[test]
fn a_listener_without_a_speaker_subscribes_to_what_nobody_publishes() {
    let project = TestProject::init("robot");
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["dev"]["nodes"] = json!(["@mecha10/listener"]);
    });
    let doc = topology_json(&project, &["--mode", "dev"]);
    assert_eq!(
        warnings(&doc),
        [(
            "no_publisher".to_string(),
            json!("/chatter"),
            json!(["@mecha10/listener"])
        )]
    );
}

#[test]
fn a_custom_nodes_output_nobody_reads_warns_and_a_flat_entry_does_not() {
    let project = TestProject::init("robot");
    add_custom(
        &project,
        "planner",
        "dev",
        Some(both(json!({"topics": {
            "publishes": [{"path": "/plan/path"}],
            "goal_in": "/plan/goal"
        }}))),
    );
    let doc = topology_json(&project, &["--mode", "dev"]);
    assert_eq!(
        warnings(&doc),
        [(
            "no_subscriber".to_string(),
            json!("/plan/path"),
            json!(["planner"])
        )]
    );
    let edges = doc["edges"].as_array().expect("edges");
    assert!(
        edges.contains(&json!({"node": "planner", "topic": "/plan/goal", "direction": "unknown", "name": "goal_in", "from": "config"})),
        "{doc:#}"
    );
}

#[test]
fn a_custom_node_without_topics_warns_naming_its_config() {
    let project = TestProject::init("robot");
    add_custom(
        &project,
        "quiet",
        "dev",
        Some(both(json!({"rate_hz": 5.0}))),
    );
    let doc = topology_json(&project, &["--mode", "dev"]);
    assert_eq!(
        warnings(&doc),
        [("no_topics".to_string(), Value::Null, json!(["quiet"]))]
    );
    assert!(
        doc["warnings"][0]["message"].as_str().is_some_and(
            |m| m.starts_with("configs/nodes/@local/quiet/config.json has no `topics`")
        ),
        "{doc:#}"
    );
}

#[test]
fn dot_and_mermaid_draw_the_speaker_and_listener() {
    let project = TestProject::init("robot");
    let dot = project.run(&["topology", "--mode", "dev", "--format", "dot"]);
    assert_success(&dot, "mecha10 topology --format dot");
    assert_eq!(
        stdout(&dot),
        "digraph topology {\n  rankdir=LR;\n  \
         \"@mecha10/listener\" [shape=box, label=\"@mecha10/listener\"];\n  \
         \"@mecha10/speaker\" [shape=box, label=\"@mecha10/speaker\"];\n  \
         \"/chatter\" [shape=ellipse];\n  \
         \"/chatter\" -> \"@mecha10/listener\" [label=\"input\"];\n  \
         \"@mecha10/speaker\" -> \"/chatter\" [label=\"output\"];\n}\n"
    );
    let mermaid = project.run(&["topology", "--mode", "dev", "--format", "mermaid"]);
    assert_success(&mermaid, "mecha10 topology --format mermaid");
    assert_eq!(
        stdout(&mermaid),
        "flowchart LR\n  \
         n0[\"@mecha10/listener\"]\n  \
         n1[\"@mecha10/speaker\"]\n  \
         t0([\"/chatter\"])\n  \
         t0 -->|\"input\"| n0\n  \
         n1 -->|\"output\"| t0\n"
    );
}

#[test]
fn check_fails_on_a_broken_config_naming_file_line_and_column() {
    let project = TestProject::init("robot");
    let file = "configs/nodes/@mecha10/speaker/config.json";
    let broken =
        project
            .read(file)
            .replacen("\"interval_secs\": 2,", "\"interval_secs\": \"two\",", 1);
    project.write(file, &broken);
    assert_fails_with(
        &project.run(&["check"]),
        1,
        &[
            "configs/nodes/@mecha10/speaker/config.json:3:22: dev.interval_secs",
            "topology not checked",
            "check failed: configs",
        ],
    );
}

#[test]
fn topology_fails_on_a_custom_nodes_bad_topic_path_naming_the_file() {
    let project = TestProject::init("robot");
    add_custom(
        &project,
        "planner",
        "dev",
        Some(both(
            json!({"topics": {"publishes": [{"path": "plan/path"}]}}),
        )),
    );
    assert_fails_with(
        &project.run(&["topology"]),
        1,
        &[
            "configs/nodes/@local/planner/config.json:",
            "starts with `/`",
        ],
    );
}

#[test]
fn check_fails_on_a_broken_behavior_file_and_still_checks_the_rest() {
    let project = TestProject::init("robot");
    project.write(
        "behaviors/broken.json",
        r#"{"name": "broken", "root": {"type": "node", "node": "mvoe"}}"#,
    );
    let out = project.run(&["check"]);
    assert_fails_with(
        &out,
        1,
        &[
            "behaviors/broken.json:1:",
            "unknown action `mvoe`",
            "check failed: behavior files",
        ],
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("check out"),
        "configs were checked too:\n{}",
        text(&out)
    );
}

#[test]
fn an_unknown_mode_is_an_error_with_the_modes_there_are() {
    let project = TestProject::init("robot");
    assert_fails_with(
        &project.run(&["topology", "--mode", "simulatoin"]),
        1,
        &["unknown mode `simulatoin`", "did you mean `simulation`?"],
    );
}

#[test]
fn the_guide_quotes_the_help_of_topology_and_check_as_the_binary_prints_it() {
    let project = TestProject::init("robot");
    for command in ["topology", "check"] {
        let out = project.run(&[command, "--help"]);
        assert_success(&out, &format!("mecha10 {command} --help"));
        let help = support::quoted_help(&out);
        assert_eq!(
            support::guide_block(&format!("## `mecha10 {command}`"), "Usage:"),
            help,
            "docs/CLI_GUIDE.md's `mecha10 {command} --help`"
        );
    }
}

#[test]
fn the_guide_quotes_the_teleop_table_as_the_binary_prints_it() {
    let project = TestProject::init("robot");
    let out = project.run(&["topology", "--mode", "teleop"]);
    assert_success(&out, "mecha10 topology --mode teleop");
    let quoted = support::guide_block("## `mecha10 topology`", "$ mecha10 topology --mode teleop");
    assert_eq!(
        quoted.split_once('\n').map(|(_, table)| table),
        Some(stdout(&out).as_str())
    );
}

#[test]
fn check_builds_custom_nodes_and_fails_on_a_config_their_own_type_rejects() {
    let project = TestProject::init("robot");
    project.add_custom_node("my-custom-node", "dev");
    let file = "configs/nodes/@local/my-custom-node/config.json";
    let good = project.read(file);
    project.write(
        file,
        &good.replacen("\"rate_hz\": 30.0", "\"rate_hz\": \"fast\"", 1),
    );
    assert_fails_with(
        &project.run(&["check"]),
        1,
        &[
            "configs/nodes/@local/my-custom-node/config.json:10:12: production.rate_hz: expected a number",
            "the config of custom node(s) my-custom-node does not check out",
            "check failed: custom nodes",
        ],
    );
    project.write(file, &good);
    let out = project.run(&["check"]);
    assert_success(&out, "mecha10 check with the config fixed");
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("1 custom node config(s) check out in 2 environments"),
        "{}",
        text(&out)
    );
}

#[test]
fn llm_commands_flat_topics_have_their_directions_and_its_fallbacks_are_drawn() {
    let project = TestProject::init("robot");
    assert_success(
        &project.run(&["add", "llm-command", "--mode", "teleop"]),
        "mecha10 add llm-command --mode teleop",
    );
    // The spec's file, whose `topics` are flat (`add` writes `publishes`/`subscribes`).
    project.write(
        "configs/nodes/@mecha10/llm-command/config.json",
        &both(json!({
            "provider": "openai", "llm_model": "gpt-4o-mini", "temperature": 0.7,
            "topics": { "command_in": "/ai/command", "response_out": "/ai/response" }
        }))
        .to_string(),
    );
    let doc = topology_json(&project, &["--mode", "teleop"]);
    let edges = doc["edges"].as_array().expect("edges");
    let llm = |topic: &str, direction: &str| {
        edges.iter().any(|e| {
            e["node"] == "@mecha10/llm-command"
                && e["topic"] == topic
                && e["direction"] == direction
        })
    };
    assert!(llm("/ai/command", "subscribes"), "{doc:#}");
    assert!(llm("/ai/response", "publishes"), "{doc:#}");
    assert!(llm("/teleop/cmd", "publishes"), "{doc:#}");
    assert!(llm("/teleop/status", "subscribes"), "{doc:#}");
    // A person types the commands: /ai/command comes from outside, like /teleop/cmd.
    assert!(
        !warnings(&doc)
            .iter()
            .any(|(_, topic, _)| topic == "/ai/command"),
        "{doc:#}"
    );
}
