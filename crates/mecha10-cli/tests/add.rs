//! `mecha10 add`: every framework node in one command, twice changing nothing, the user's
//! `mecha10.json` kept as written.

mod support;

use support::{assert_fails_with, assert_success, text, TestProject};

/// The node names `mecha10 add --list` prints, one per line before the description.
fn listed_nodes(project: &TestProject) -> Vec<String> {
    let out = project.run(&["add", "--list"]);
    assert_success(&out, "mecha10 add --list");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

#[test]
fn every_node_added_to_a_fresh_project_builds_and_adding_again_changes_no_byte() {
    let first = TestProject::init("robot");
    let nodes = listed_nodes(&first);
    for expected in [
        "behavior-executor",
        "listener",
        "simulation-bridge",
        "speaker",
    ] {
        assert!(nodes.iter().any(|n| n == expected), "{nodes:?}");
    }
    for node in &nodes {
        let project = TestProject::init("robot");
        let out = project.run(&["add", node]);
        assert_success(&out, &format!("mecha10 add {node}"));
        let config_file = format!("configs/nodes/@mecha10/{node}/config.json");
        let config: serde_json::Value =
            serde_json::from_str(&project.read(&config_file)).expect("the config is JSON");
        for env in ["dev", "production"] {
            assert!(
                config[env].get("topics").is_some(),
                "{node}: no topics block in `{env}`:\n{config:#}"
            );
        }
        let manifest: serde_json::Value =
            serde_json::from_str(&project.read("mecha10.json")).expect("json");
        let qualified = serde_json::json!(format!("@mecha10/{node}"));
        assert!(
            manifest["nodes"]["framework"]
                .as_array()
                .is_some_and(|a| a.contains(&qualified)),
            "{manifest:#}"
        );
        assert!(
            manifest["lifecycle"]["modes"]["dev"]["nodes"]
                .as_array()
                .is_some_and(|a| a.contains(&qualified)),
            "added to the default mode: {manifest:#}"
        );
        let build = project.run(&["build"]);
        match node.as_str() {
            // A vision node's model is not in a fresh project: build says which file is
            // missing and how to get it.
            "image-classifier" | "object-detector" => {
                let model = if node == "image-classifier" {
                    "mobilenet-v2"
                } else {
                    "yolov8n"
                };
                assert_fails_with(
                    &build,
                    1,
                    &[
                        &format!("models/{model}/model.onnx: not found"),
                        &format!("mecha10 models pull {model}"),
                    ],
                );
            }
            _ => assert_success(&build, &format!("mecha10 build after adding {node}")),
        }

        let before = (project.read("mecha10.json"), project.read(&config_file));
        let again = project.run(&["add", node]);
        assert_success(&again, &format!("mecha10 add {node} again"));
        assert!(
            String::from_utf8_lossy(&again.stdout).contains("nothing changed"),
            "{}",
            text(&again)
        );
        let after = (project.read("mecha10.json"), project.read(&config_file));
        assert_eq!(before, after, "adding {node} twice changed a byte");
    }
}

#[test]
fn a_hand_edited_project_file_keeps_its_comments_and_layout() {
    let project = TestProject::init("robot");
    let original = r#"{
  // Our rover.
  "name": "robot",
  "version": "0.1.0",
  "lifecycle": {
    "modes": {
      "dev": {
        "nodes": ["@mecha10/listener", "@mecha10/speaker"], // chatter only
      },
      "simulation": {
        "nodes": [
          "@mecha10/simulation-bridge", /* drives the rover */
        ],
      },
    },
    "default_mode": "dev",
  },
}
"#;
    project.write("mecha10.json", original);
    let out = project.run(&["add", "@mecha10/behavior-executor", "--mode", "simulation"]);
    assert_success(&out, "mecha10 add --mode simulation");
    let expected = r#"{
  // Our rover.
  "name": "robot",
  "version": "0.1.0",
  "lifecycle": {
    "modes": {
      "dev": {
        "nodes": ["@mecha10/listener", "@mecha10/speaker"], // chatter only
      },
      "simulation": {
        "nodes": [
          "@mecha10/simulation-bridge", /* drives the rover */
          "@mecha10/behavior-executor"
        ],
      },
    },
    "default_mode": "dev",
  },
  "nodes": {
    "framework": ["@mecha10/behavior-executor"]
  }
}
"#;
    assert_eq!(project.read("mecha10.json"), expected);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("mecha10.json: added `@mecha10/behavior-executor` in mode `simulation`"),
        "{stdout}"
    );
}

#[test]
fn a_node_config_the_user_has_is_kept() {
    let project = TestProject::init("robot");
    // The template ships the speaker's config; the user's values stay.
    let before = project.read("configs/nodes/@mecha10/speaker/config.json");
    let out = project.run(&["add", "speaker", "--no-mode"]);
    assert_success(&out, "mecha10 add speaker");
    assert!(
        String::from_utf8_lossy(&out.stdout)
            .contains("kept configs/nodes/@mecha10/speaker/config.json"),
        "{}",
        text(&out)
    );
    assert_eq!(
        project.read("configs/nodes/@mecha10/speaker/config.json"),
        before
    );
}

#[test]
fn an_unknown_node_lists_the_known_ones_with_a_did_you_mean() {
    let project = TestProject::init("robot");
    let out = project.run(&["add", "speeker"]);
    assert_fails_with(
        &out,
        2,
        &[
            "mecha10: unknown framework node `speeker`",
            "did you mean `speaker`?",
            "the framework nodes are: ",
            "behavior-executor",
        ],
    );
    let unchanged = project.run(&["add", "speaker", "--mode", "simulaton"]);
    assert_fails_with(
        &unchanged,
        1,
        &[
            "no mode `simulaton` in mecha10.json",
            "did you mean `simulation`?",
        ],
    );
}

#[test]
fn add_needs_a_node_or_list() {
    let project = TestProject::init("robot");
    let out = project.run(&["add"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
}
