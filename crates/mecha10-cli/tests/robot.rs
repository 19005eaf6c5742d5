//! `mecha10 run`, stopping on a signal, projects without their own crate, and the standalone
//! robot binary.

mod support;

use std::process::Stdio;
use std::time::{Duration, Instant};

use support::{assert_success, text, TestProject};

fn heard_any(project: &TestProject) -> bool {
    project
        .log("listener")
        .contains("heard: Hello from speaker #")
}

#[test]
fn run_starts_the_default_mode() {
    let project = TestProject::init("robot");
    let out = project.run(&["run", "--for", "6"]);
    assert_success(&out, "mecha10 run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("mecha10 run: project `robot`, mode `dev`"),
        "{}",
        text(&out)
    );
    // `run` serves the web view too, on loopback (the dev environment's `godot.headless` is
    // false, so it is served without being asked).
    assert!(
        stderr.contains("mecha10 run: web view at http://127.0.0.1:"),
        "{}",
        text(&out)
    );
    assert!(heard_any(&project), "{}", project.log("listener"));
}

#[test]
fn sigint_stops_every_node_cleanly() {
    let project = TestProject::init("robot");
    let child = support::mecha10(&project.root)
        .args(["dev"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start");
    let started = Instant::now();
    while !heard_any(&project) && started.elapsed() < Duration::from_secs(15) {
        std::thread::sleep(Duration::from_millis(100));
    }
    // SAFETY: signalling the child this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().expect("wait");
    assert_success(&out, "mecha10 dev after SIGINT");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("[mecha10] stopping: received SIGINT"),
        "{}",
        text(&out)
    );
    // No node outlived the supervisor.
    let pids: Vec<i32> = stdout
        .lines()
        .filter_map(|l| {
            l.split("(pid ")
                .nth(1)?
                .split(|c: char| !c.is_ascii_digit())
                .next()?
                .parse()
                .ok()
        })
        .collect();
    assert_eq!(pids.len(), 2, "{stdout}");
    for pid in pids {
        // SAFETY: signal 0 only asks whether the process exists.
        let alive = unsafe { libc::kill(pid, 0) } == 0;
        assert!(!alive, "node process {pid} outlived `mecha10 dev`");
    }
}

#[test]
fn dev_works_without_the_projects_own_crate() {
    let project = TestProject::init("robot");
    for f in ["src/main.rs", "build.rs", "Cargo.toml"] {
        std::fs::remove_file(project.path(f)).expect("remove");
    }
    let out = project.run(&["dev", "--for", "5"]);
    assert_success(&out, "mecha10 dev without src/main.rs");
    assert!(heard_any(&project));
}

#[test]
fn standalone_robot_binary_lists_informs_and_runs() {
    let project = TestProject::init("robot");
    let build =
        std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args(["build", "--features", "target-robot"])
            .current_dir(&project.root)
            .env_remove("CARGO_TARGET_DIR")
            .env("CARGO_BUILD_BUILD_DIR", support::shared_target_dir())
            .output()
            .expect("cargo build");
    assert_success(&build, "cargo build --features target-robot");
    let binary = project.root.join("target/debug/robot");
    let run = |args: &[&str]| {
        std::process::Command::new(&binary)
            .args(args)
            .current_dir(&project.root)
            .output()
            .expect("run the robot binary")
    };
    let list = run(&["list"]);
    assert_success(&list, "robot list");
    let listed = String::from_utf8_lossy(&list.stdout);
    assert!(
        listed.contains("@mecha10/speaker") && listed.contains("framework"),
        "{listed}"
    );
    let info = run(&["info"]);
    assert_success(&info, "robot info");
    assert!(String::from_utf8_lossy(&info.stdout).contains("project:     robot 0.1.0"));
    let ran = run(&["run", "--for", "5"]);
    assert_success(&ran, "robot run");
    let logs = String::from_utf8_lossy(&ran.stderr);
    assert!(
        logs.contains("heard: Hello from speaker #"),
        "one process, one bus: the listener hears the speaker\n{logs}"
    );
    assert!(
        logs.lines()
            .any(|l| l.contains("node{name=listener}") && l.contains("heard: Hello")),
        "each line names its node\n{logs}"
    );
    let usage = run(&["frobnicate"]);
    assert_eq!(usage.status.code(), Some(2));
}

#[test]
fn robot_binary_runs_the_custom_nodes_its_crate_links() {
    let project = TestProject::init("robot");
    project.add_custom_node("my-custom-node", "dev");
    let manifest = project.read("Cargo.toml").replace(
        "# my-custom-node = { path = \"nodes/my-custom-node\" }",
        "my-custom-node = { path = \"nodes/my-custom-node\" }",
    );
    assert!(manifest.contains("\nmy-custom-node = { path"), "{manifest}");
    project.write("Cargo.toml", &manifest);
    let build =
        std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args(["build", "--features", "target-robot"])
            .current_dir(&project.root)
            .env_remove("CARGO_TARGET_DIR")
            .env("CARGO_BUILD_BUILD_DIR", support::shared_target_dir())
            .output()
            .expect("cargo build");
    assert_success(
        &build,
        "cargo build --features target-robot with a custom node",
    );
    let binary = project.root.join("target/debug/robot");
    let run = |args: &[&str]| {
        std::process::Command::new(&binary)
            .args(args)
            .current_dir(&project.root)
            .output()
            .expect("run the robot binary")
    };
    // `#[derive(Node)]` registered the node from a crate the binary only links.
    let info = run(&["info"]);
    assert_success(&info, "robot info");
    let info = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.contains("custom nodes in this binary: my-custom-node"),
        "{info}"
    );
    let list = run(&["list"]);
    assert_success(&list, "robot list");
    let listed = String::from_utf8_lossy(&list.stdout);
    assert!(
        listed
            .lines()
            .any(|l| l.contains("my-custom-node") && l.contains("custom, linked")),
        "{listed}"
    );
}
