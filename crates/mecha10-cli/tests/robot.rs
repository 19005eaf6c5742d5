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
    let build = support::cargo_build(&project.root, &["--features", "target-robot"]);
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
    let build = support::cargo_build(&project.root, &["--features", "target-robot"]);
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

/// The node host's binary in the project's target directory, and its crate name.
fn node_host_of(project: &TestProject) -> String {
    std::fs::read_dir(project.path("target/debug"))
        .expect("the project's target/debug")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .find(|n| n.starts_with("mecha10-node-host-") && !n.contains('.'))
        .expect("a node host binary")
        .replace('-', "_")
}

/// The files in the shared build directory's `debug/deps` of the crate `name`.
fn shared_deps_of(name: &str) -> Vec<String> {
    let deps = support::shared_target_dir().join("debug/deps");
    std::fs::read_dir(&deps)
        .expect("the shared deps")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| {
            n.strip_prefix(name)
                .is_some_and(|rest| rest.starts_with('-'))
        })
        .collect()
}

#[test]
fn clean_removes_exactly_the_builds_of_deleted_projects_and_then_the_projects_own() {
    let projects: Vec<TestProject> = ["clean-a", "clean-b", "clean-c"]
        .into_iter()
        .map(|name| {
            let project = TestProject::init(name);
            project.add_custom_node("my-custom-node", "dev");
            let out = project.run(&["build", "--debug"]);
            assert_success(&out, "mecha10 build --debug");
            project
        })
        .collect();
    let hosts: Vec<String> = projects.iter().map(node_host_of).collect();
    for host in &hosts {
        assert!(
            !shared_deps_of(host).is_empty(),
            "{host} is not in the shared build directory"
        );
    }
    let framework = shared_deps_of("libmecha10_core");
    assert!(!framework.is_empty());
    // Two projects are deleted by hand, as a user deletes a directory; their target
    // directories go with them, and the shared build directory still holds their files.
    for project in &projects[..2] {
        std::fs::remove_dir_all(&project.root).expect("delete the project");
    }
    assert!(!shared_deps_of(&hosts[0]).is_empty());

    let out = support::mecha10(&projects[2].root)
        .args(["clean", "--cache"])
        .output()
        .expect("mecha10 clean --cache");
    assert_success(&out, "mecha10 clean --cache");
    let said = String::from_utf8_lossy(&out.stdout);
    let listed: Vec<&str> = said
        .lines()
        .filter(|l| l.starts_with("    /"))
        .map(|l| l.trim().split(" (").next().unwrap_or_default())
        .collect();
    let deleted: Vec<String> = projects[..2]
        .iter()
        .map(|p| {
            p.root
                .canonicalize()
                .unwrap_or(p.root.clone())
                .display()
                .to_string()
        })
        .collect();
    let mut deleted_sorted = deleted.clone();
    deleted_sorted.sort();
    let mut listed_sorted: Vec<String> = listed.iter().map(|s| s.to_string()).collect();
    listed_sorted.sort();
    assert_eq!(listed_sorted, deleted_sorted, "{said}");
    assert!(said.contains("projects that no longer exist: 2"), "{said}");
    assert!(said.contains("freed "), "{said}");
    assert!(shared_deps_of(&hosts[0]).is_empty(), "{said}");
    assert!(shared_deps_of(&hosts[1]).is_empty(), "{said}");
    assert!(!shared_deps_of(&hosts[2]).is_empty(), "{said}");
    assert_eq!(shared_deps_of("libmecha10_core"), framework, "{said}");

    // The live project's build is untouched: building it again compiles nothing.
    let again = projects[2].run(&["build", "--debug"]);
    assert_success(&again, "mecha10 build --debug after the sweep");
    assert!(!text(&again).contains("Compiling"), "{}", text(&again));

    // `mecha10 clean` in it removes its target and its own files, and keeps the framework.
    let out = projects[2].run(&["clean"]);
    assert_success(&out, "mecha10 clean");
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("freed "), "{said}");
    assert!(!projects[2].path("target").exists(), "{said}");
    assert!(shared_deps_of(&hosts[2]).is_empty(), "{said}");
    assert_eq!(shared_deps_of("libmecha10_core"), framework, "{said}");
}
