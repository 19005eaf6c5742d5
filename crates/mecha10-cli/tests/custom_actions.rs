//! The README's "Creating Custom Executors", followed as written, with its tree in
//! `behaviors/`: the project's own action passes `behavior validate`, `check` and `build`,
//! ticks in a headless `sim run`, and a misspelling or a bad config of it is refused where it
//! is, by the action's own constructor.
//!
//! The crates are the generated README's code blocks, byte for byte. Building them compiles
//! the framework once into the tests' shared target directory (debug, as `mecha10 dev`
//! builds, shared with the other custom-node tests).

mod support;

use support::{assert_fails_with, assert_success, text, TestProject};

/// The body of the fenced block of the README's "Creating Custom Executors" that starts with
/// `first_line` (its `// path` or `# path` comment line included, as a user copies it).
fn readme_block(readme: &str, first_line: &str) -> String {
    let section = readme
        .split_once("### Creating Custom Executors")
        .map(|(_, rest)| rest)
        .expect("the README has a Creating Custom Executors section");
    section
        .split("```")
        .skip(1)
        .step_by(2)
        .filter_map(|block| block.split_once('\n').map(|(_, body)| body))
        .find(|body| body.starts_with(first_line))
        .unwrap_or_else(|| panic!("no block starting {first_line:?} in the section"))
        .to_owned()
}

/// The walk-through's files, its workspace and node entry, the executor in the simulation
/// mode with its config, and the tree `my_tree` in `behaviors/`.
fn walked_through() -> TestProject {
    let project = TestProject::init("custom-actions");
    let readme = project.read("README.md");
    for (file, first_line) in [
        (
            "nodes/custom-behaviors/Cargo.toml",
            "# nodes/custom-behaviors/Cargo.toml",
        ),
        (
            "nodes/custom-behaviors/src/lib.rs",
            "// nodes/custom-behaviors/src/lib.rs",
        ),
        (
            "nodes/my-behavior-executor/Cargo.toml",
            "# nodes/my-behavior-executor/Cargo.toml",
        ),
        (
            "nodes/my-behavior-executor/src/lib.rs",
            "// nodes/my-behavior-executor/src/lib.rs",
        ),
    ] {
        let mut body = readme_block(&readme, first_line);
        if file.ends_with("executor/src/lib.rs") {
            // "and, in the same file, its config:"
            body.push_str(&readme_block(&readme, "#[derive(Debug, Clone, Serialize, Deserialize)]\npub struct MyBehaviorExecutorConfig"));
        }
        project.write(file, &body);
    }
    let workspace = readme_block(&readme, "# Cargo.toml\n[workspace]");
    let members = workspace
        .split_once("members = ")
        .map(|(_, m)| m.trim_end())
        .expect("the block sets members");
    let cargo = project.read("Cargo.toml");
    assert!(cargo.contains("members = []"), "{cargo}");
    project.write(
        "Cargo.toml",
        &cargo.replace("members = []", &format!("members = {members}")),
    );
    project.edit_project(|p| {
        p["nodes"]["custom"] = serde_json::json!([
            {"name": "my-behavior-executor", "path": "nodes/my-behavior-executor", "enabled": true}
        ]);
        p["lifecycle"]["modes"]["simulation"]["nodes"] =
            serde_json::json!(["@mecha10/simulation-bridge", "my-behavior-executor"]);
    });
    project.write(
        "configs/nodes/@local/my-behavior-executor/config.json",
        r#"{
  "dev": {"behavior_name": "my_tree", "behaviors_dir": "behaviors", "tick_rate_hz": 5.0},
  "production": {"behavior_name": "my_tree", "behaviors_dir": "behaviors", "tick_rate_hz": 20.0}
}
"#,
    );
    write_tree(&project, "my_tree", "my_custom_action", r#"{"ticks": 5}"#);
    project
}

/// `behaviors/<name>.json`: `action` with `config`, then a 2 s drive forward, in a sequence.
fn write_tree(project: &TestProject, name: &str, action: &str, config: &str) {
    project.write(
        &format!("behaviors/{name}.json"),
        &format!(
            r#"{{
  "name": "{name}",
  "root": {{
    "type": "sequence",
    "children": [
      {{"type": "node", "node": "{action}", "config": {config}}},
      {{"type": "node", "node": "move", "config": {{"linear": 0.4, "duration_secs": 2.0}}}}
    ]
  }}
}}
"#
        ),
    );
}

fn report(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("sim run's report is not JSON ({e}):\n{}", text(out)))
}

#[test]
fn the_spec_custom_executor_walkthrough_passes_every_check_and_ticks_in_sim_run() {
    let project = walked_through();

    let validate = project.run(&["behavior", "validate"]);
    assert_success(&validate, "mecha10 behavior validate");
    let stdout = String::from_utf8_lossy(&validate.stdout);
    assert!(
        stdout.contains("ok behaviors/my_tree.json"),
        "{}",
        text(&validate)
    );
    assert!(
        stdout.contains("behavior files valid"),
        "{}",
        text(&validate)
    );

    let show = project.run(&["behavior", "show", "my_tree"]);
    assert_success(&show, "mecha10 behavior show");
    assert!(
        String::from_utf8_lossy(&show.stdout).contains("my_custom_action"),
        "{}",
        text(&show)
    );
    assert_success(&project.run(&["check"]), "mecha10 check");
    assert_success(&project.run(&["build", "--debug"]), "mecha10 build --debug");
    assert_success(
        &project.run(&["topology", "--mode", "simulation"]),
        "mecha10 topology",
    );

    // The custom action gates the drive: after its 5 ticks (1 s at 5 Hz) the rover moves
    // and the tree succeeds; held for 10 000 ticks it never does.
    let sim = |ticks: u32| {
        write_tree(
            &project,
            "my_tree",
            "my_custom_action",
            &format!(r#"{{"ticks": {ticks}}}"#),
        );
        let out = project.run(&[
            "sim",
            "run",
            "--headless",
            "--duration",
            "4",
            "--behavior",
            "my_tree",
            "--no-camera",
        ]);
        assert_success(&out, "mecha10 sim run --headless");
        report(&out)
    };
    let quick = sim(5);
    assert!(
        quick["completions"]["success"].as_u64() >= Some(1),
        "{quick:#}"
    );
    assert!(quick["distance_m"].as_f64() > Some(0.5), "{quick:#}");
    let held = sim(10_000);
    assert_eq!(held["completions"]["success"].as_u64(), Some(0), "{held:#}");
    assert!(held["distance_m"].as_f64() < Some(0.05), "{held:#}");
    // Ticked throughout, at the executor's 5 Hz: 0 s, 0.2 s, ... 3.8 s.
    assert_eq!(held["behavior_ticks"].as_u64(), Some(20), "{held:#}");

    // An evaluation runs the project's actions in the node host too, and episode S is
    // `sim run --seed S` there.
    write_tree(&project, "my_tree", "my_custom_action", r#"{"ticks": 5}"#);
    let eval = project.run(&[
        "sim",
        "eval",
        "--seeds",
        "0..4",
        "--duration",
        "4",
        "--behavior",
        "my_tree",
        "--json",
        "--out",
        "eval",
    ]);
    assert_success(
        &eval,
        "mecha10 sim eval of a tree with the project's actions",
    );
    let summary = report(&eval);
    assert_eq!(summary["episodes"], 4, "{summary:#}");
    assert!(
        summary["metrics"]["path_length_m"]["min"].as_f64() > Some(0.5),
        "{summary:#}"
    );
    let episodes = project.read("eval/episodes.jsonl");
    let second: serde_json::Value =
        serde_json::from_str(episodes.lines().nth(2).expect("episode 2")).expect("JSON");
    let run = project.run(&[
        "sim",
        "run",
        "--headless",
        "--duration",
        "4",
        "--behavior",
        "my_tree",
        "--seed",
        "2",
        "--no-camera",
    ]);
    assert_success(&run, "sim run --seed 2");
    assert_eq!(report(&run)["trajectory_hash"], second["trajectory_hash"]);

    // The node host does not record: asked to, it says so before it starts.
    let record = project.run(&[
        "sim",
        "run",
        "--headless",
        "--duration",
        "1",
        "--behavior",
        "my_tree",
        "--record",
        "my_tree.mcap",
    ]);
    assert_fails_with(
        &record,
        2,
        &[
            "`my_tree` needs the project's own actions",
            "the node host does not record yet",
            "mecha10 dev --mode simulation --record",
        ],
    );
    assert!(!project.path("my_tree.mcap").exists());
}

#[test]
fn a_misspelt_or_misconfigured_project_action_is_refused_where_it_is() {
    let project = walked_through();

    write_tree(&project, "my_tree", "my_custom_acton", r#"{"ticks": 5}"#);
    let validate = project.run(&["behavior", "validate"]);
    assert_fails_with(
        &validate,
        1,
        &[
            "behaviors/my_tree.json:6:32: root.children[0].node: unknown action `my_custom_acton`; did you mean `my_custom_action`?",
            "1 error in 1 of",
        ],
    );
    let stderr = String::from_utf8_lossy(&validate.stderr);
    assert!(stderr.contains("my_custom_action"), "{stderr}");
    let build = project.run(&["build", "--debug"]);
    assert_fails_with(&build, 1, &["unknown action `my_custom_acton`"]);
    let sim = project.run(&[
        "sim",
        "run",
        "--headless",
        "--duration",
        "1",
        "--behavior",
        "my_tree",
    ]);
    assert_fails_with(
        &sim,
        1,
        &["unknown action `my_custom_acton`; did you mean `my_custom_action`?"],
    );

    // The action's own constructor (`from_json`) reads its config, at build time too.
    write_tree(
        &project,
        "my_tree",
        "my_custom_action",
        r#"{"ticks": "five"}"#,
    );
    let check = project.run(&["check"]);
    assert_fails_with(
        &check,
        1,
        &[
            "behaviors/my_tree.json:6:62: root.children[0].config: action `my_custom_action` rejected its config: invalid type: string \"five\", expected u32",
        ],
    );
    let build = project.run(&["build", "--debug"]);
    assert_fails_with(
        &build,
        1,
        &["action `my_custom_action` rejected its config"],
    );
}
