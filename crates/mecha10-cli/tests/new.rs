//! `mecha10 new node` and `mecha10 new behavior` on a fresh project: what they write, that the
//! node builds (with `mecha10 dev` and with a plain `cargo build` at the root) and runs, and
//! that a clash writes nothing.

mod support;

use support::{assert_fails_with, assert_success, mecha10, text, TestProject};

#[test]
fn new_node_scout_runs_under_dev_and_the_root_cargo_build_compiles_it() {
    let project = TestProject::init("robot");
    let out = project.run(&["new", "node", "scout"]);
    assert_success(&out, "mecha10 new node scout");
    let said = String::from_utf8_lossy(&out.stdout);
    for line in [
        "wrote nodes/scout/Cargo.toml",
        "wrote nodes/scout/src/lib.rs",
        "wrote configs/nodes/@local/scout/config.json",
        "Cargo.toml: added `nodes/scout` to `[workspace] members`",
        "Cargo.toml: added `nodes/scout` to `[workspace] default-members`",
        "mecha10.json: added `scout` in `nodes.custom`",
        "mecha10.json: added `scout` in mode `dev`",
    ] {
        assert!(
            said.contains(line),
            "`new node` did not say {line:?}:\n{said}"
        );
    }
    // The listener hears the new node once pointed at it, as the README says.
    let listener = "configs/nodes/@mecha10/listener/config.json";
    project.write(
        listener,
        &project.read(listener).replace("/chatter", "/scout/output"),
    );

    let out = project.run(&["dev", "--for", "10"]);
    assert_success(&out, "mecha10 dev with the new node");
    let scout = project.log("scout");
    assert!(
        scout.contains("publishing on `output` at 10 Hz"),
        "scout's log shows no start:\n{scout}\n{}",
        text(&out)
    );
    let heard = project.log("listener");
    assert!(
        heard.contains(r#"heard: {"value":42}"#),
        "the listener heard nothing from scout:\n{heard}\n{}",
        text(&out)
    );

    // From the directory the README's steps leave the user in, commands find the project.
    let logs = mecha10(&project.path("nodes/scout"))
        .args(["logs", "scout"])
        .output()
        .expect("run mecha10 logs");
    assert_success(&logs, "mecha10 logs scout from nodes/scout");
    assert!(
        String::from_utf8_lossy(&logs.stdout).contains("publishing on `output`"),
        "{}",
        text(&logs)
    );

    // The spec's step 7: `cargo build` at the root compiles the node's crate too.
    let build = support::cargo_build(&project.root, &[]);
    assert_success(&build, "cargo build at the project root");
    project.write(
        "nodes/scout/src/lib.rs",
        &format!(
            "{}\ncompile_error!(\"scout is broken\");\n",
            project.read("nodes/scout/src/lib.rs")
        ),
    );
    let broken = support::cargo_build(&project.root, &[]);
    let stderr = String::from_utf8_lossy(&broken.stderr);
    assert!(
        !broken.status.success() && stderr.contains("scout is broken"),
        "the root `cargo build` did not compile scout:\n{}",
        text(&broken)
    );
}

#[test]
fn new_node_refuses_clashes_and_writes_nothing() {
    let project = TestProject::init("robot");
    std::fs::create_dir_all(project.path("nodes/taken")).expect("mkdir");
    let before = |p: &TestProject| (p.read("mecha10.json"), p.read("Cargo.toml"));
    let original = before(&project);
    for (args, code, needles) in [
        (
            vec!["speaker"],
            2,
            vec![
                "mecha10: cannot create node `speaker`: `@mecha10/speaker` is a framework node",
                "did you mean `mecha10 add speaker`?",
            ],
        ),
        (
            vec!["9lives"],
            2,
            vec!["mecha10: cannot create node `9lives`: it is not a crate name"],
        ),
        (
            vec!["robot"],
            2,
            vec!["the project's own crate (Cargo.toml) is called `robot`"],
        ),
        (
            vec!["taken"],
            2,
            vec!["cannot create node `taken`: nodes/taken exists already"],
        ),
        (
            vec!["scout", "--mode", "simulaton"],
            1,
            vec![
                "no mode `simulaton` in mecha10.json",
                "did you mean `simulation`?",
            ],
        ),
    ] {
        let mut full = vec!["new", "node"];
        full.extend(&args);
        let out = project.run(&full);
        assert_fails_with(&out, code, &needles);
        assert_eq!(before(&project), original, "`{}` wrote", full.join(" "));
        assert!(!project.path("nodes/scout").exists());
        assert!(!project.path("configs/nodes/@local").exists());
    }

    // Run from a subdirectory, `--no-mode`: listed, in no mode, written under the root.
    let out = mecha10(&project.path("nodes"))
        .args(["new", "node", "scout", "--no-mode"])
        .output()
        .expect("run mecha10 new");
    assert_success(&out, "mecha10 new node scout --no-mode from nodes/");
    assert!(project.path("nodes/scout/src/lib.rs").is_file());
    assert!(!project.path("nodes/nodes").exists());
    let config: serde_json::Value =
        serde_json::from_str(&project.read("mecha10.json")).expect("json");
    assert_eq!(
        config["nodes"]["custom"],
        serde_json::json!([{"name": "scout", "path": "nodes/scout", "enabled": true}])
    );
    assert!(!project.read("mecha10.json").contains("\"scout\"]"));

    let again = project.run(&["new", "node", "scout"]);
    assert_fails_with(
        &again,
        2,
        &["cannot create node `scout`: the project has a custom node `scout` already"],
    );
}

#[test]
fn new_behavior_writes_a_tree_that_validates_and_is_never_replaced() {
    let project = TestProject::init("robot");
    let out = mecha10(&project.path("behaviors"))
        .args(["new", "behavior", "explore"])
        .output()
        .expect("run mecha10 new behavior");
    assert_success(&out, "mecha10 new behavior explore");
    assert!(String::from_utf8_lossy(&out.stdout).contains("wrote behaviors/explore.json"));
    let tree = project.read("behaviors/explore.json");
    assert!(tree.contains("\"name\": \"explore\""), "{tree}");
    let validate = project.run(&["behavior", "validate", "explore"]);
    assert_success(&validate, "mecha10 behavior validate explore");

    project.write("behaviors/explore.json", "{ /* mine */ }");
    let again = project.run(&["new", "behavior", "explore"]);
    assert_fails_with(
        &again,
        2,
        &["mecha10: cannot create behavior `explore`: behaviors/explore.json exists already"],
    );
    assert_eq!(project.read("behaviors/explore.json"), "{ /* mine */ }");
    let bad = project.run(&["new", "behavior", "../escape"]);
    assert_fails_with(&bad, 2, &["cannot create behavior `../escape`"]);
}
