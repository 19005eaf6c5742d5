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
        let model = match node.as_str() {
            "image-classifier" => Some("mobilenet-v2"),
            "object-detector" => Some("yolov8n"),
            _ => None,
        };
        let in_default_mode = manifest["lifecycle"]["modes"]["dev"]["nodes"]
            .as_array()
            .is_some_and(|a| a.contains(&qualified));
        // A node whose model is not in the project waits in no mode, so build stays green.
        assert_eq!(
            in_default_mode,
            model.is_none(),
            "{node} in the default mode: {manifest:#}\n{}",
            text(&out)
        );
        let build = project.run(&["build"]);
        assert_success(&build, &format!("mecha10 build after adding {node}"));
        if let Some(model) = model {
            for (said, needle) in [
                (&out, format!("needs its model, models/{model}/model.onnx, which is not here: `mecha10 models pull {model}`")),
                (&out, format!("once the model is there, `mecha10 add {node}` puts it in mode `dev`")),
                (&build, format!("@mecha10/{qualified_bare} is in no mode and waits for its model: models/{model}/model.onnx: not found; run `mecha10 models pull {model}`", qualified_bare = node)),
            ] {
                let all = text(said);
                assert!(all.contains(&needle), "{node}: no {needle:?}:\n{all}");
            }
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

        // Choosing a mode for it is choosing to need the model: build then names the file.
        if let Some(model) = model {
            let chosen = project.run(&["add", node, "--mode", "dev"]);
            assert_success(&chosen, &format!("mecha10 add {node} --mode dev"));
            assert!(
                String::from_utf8_lossy(&chosen.stdout)
                    .contains("until then `mecha10 build` fails"),
                "{}",
                text(&chosen)
            );
            assert_fails_with(
                &project.run(&["build"]),
                1,
                &[
                    &format!("models/{model}/model.onnx: not found"),
                    &format!("mecha10 models pull {model}"),
                ],
            );
        }
    }
}

/// The rule of `add` for a node that needs a model: it goes in the default mode once the
/// model is there.
#[test]
fn a_vision_node_added_again_once_its_model_is_there_goes_in_the_default_mode() {
    let project = TestProject::init("robot");
    assert_success(&project.run(&["add", "image-classifier"]), "mecha10 add");
    // The config names a model the test can import: the tests' tiny classifier.
    let config = "configs/nodes/@mecha10/image-classifier/config.json";
    project.write(
        config,
        &project.read(config).replace("mobilenet-v2", "tiny"),
    );
    let model = std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/models/tiny-classifier.onnx"),
    )
    .expect("fixture");
    std::fs::write(project.path("tiny.onnx"), model).expect("write");
    project.write("labels.txt", "red\ngreen\nblue\n");
    let import = project.run(&[
        "models",
        "import",
        "tiny",
        "tiny.onnx",
        "--labels",
        "labels.txt",
        "--task",
        "classification",
        "--input-size",
        "4,4",
    ]);
    assert_success(&import, "mecha10 models import tiny");
    let again = project.run(&["add", "image-classifier"]);
    assert_success(&again, "mecha10 add image-classifier again");
    assert!(
        String::from_utf8_lossy(&again.stdout)
            .contains("mecha10.json: added `@mecha10/image-classifier` in mode `dev`"),
        "{}",
        text(&again)
    );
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
