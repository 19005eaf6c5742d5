//! A node that fails on its config when it starts (exit code 78): it is not restarted, the
//! others keep running, and the run as a whole fails, naming the node.
//!
//! The failure comes from a file the node reads in `init` (the `calibrated` fixture), so no
//! check made before the nodes start can catch it first, however much those checks grow.

mod support;

use support::{assert_success, text, TestProject};

const BAD_CALIBRATION: &str = "{ \"offset_m\": \"x\" }\n";

fn project_with_a_bad_calibration(name: &str) -> TestProject {
    let project = TestProject::init(name);
    project.add_custom_node("calibrated", "dev");
    project.write("configs/calibration.json", BAD_CALIBRATION);
    project
}

fn assert_failed_on_config(out: &std::process::Output, what: &str) {
    let all = text(out);
    assert_eq!(out.status.code(), Some(1), "{what} must fail:\n{all}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("mecha10: node(s) failed on their config: calibrated"),
        "{what}: no summary naming the node:\n{all}"
    );
    // The node's own message, with the file and position, is repeated in the summary.
    assert!(
        stderr.contains("configs/calibration.json:1:15: offset_m: expected a number"),
        "{what}: the summary lacks the node's message:\n{all}"
    );
    assert!(!all.contains("restarting calibrated"), "{what}:\n{all}");
    assert!(!all.contains("panicked"), "{what}:\n{all}");
}

#[test]
fn node_failing_on_its_config_at_start_fails_dev_for() {
    let project = project_with_a_bad_calibration("robot");
    let out = project.run(&["dev", "--for", "6"]);
    assert_failed_on_config(&out, "mecha10 dev --for");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(
            "[mecha10] calibrated failed on its config (exit code 78); not restarting it"
        ),
        "{}",
        text(&out)
    );
    // The others kept running to the end.
    assert!(
        project
            .log("listener")
            .contains("heard: Hello from speaker #"),
        "{}",
        text(&out)
    );
    assert!(
        stdout.contains("[mecha10] stopping: time is up"),
        "{stdout}"
    );
}

#[test]
fn node_failing_on_its_config_at_start_fails_run() {
    let project = project_with_a_bad_calibration("robot");
    // `--debug` reuses the debug build `dev` made: a release build of zenoh would cost CI
    // ten minutes, and the profile does not change how the supervisor treats exit code 78.
    let out = project.run(&["run", "--debug", "--for", "6"]);
    assert_failed_on_config(&out, "mecha10 run --for");
}

#[test]
fn node_failing_on_its_config_at_start_fails_the_standalone_robot_binary() {
    // A name of its own: the robot binary is named after the project, and other tests build
    // a `robot` into the same target directory.
    let project = project_with_a_bad_calibration("calibrated-robot");
    let manifest = project.read("Cargo.toml").replace(
        "# my-custom-node = { path = \"nodes/my-custom-node\" }",
        "calibrated = { path = \"nodes/calibrated\" }",
    );
    project.write("Cargo.toml", &manifest);
    let build = support::cargo_build(&project.root, &["--features", "target-robot"]);
    assert_success(&build, "cargo build --features target-robot");
    let binary = project.root.join("target/debug/calibrated-robot");
    let out = std::process::Command::new(&binary)
        .args(["run", "--for", "5"])
        .current_dir(&project.root)
        .env_remove("MECHA10_ENVIRONMENT")
        .output()
        .expect("run the robot binary");
    assert_failed_on_config(&out, "robot run --for");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("heard: Hello from speaker #"),
        "the other nodes kept running:\n{stderr}"
    );
}
