//! The guides' claims about what ships, each re-run on the real binary: the files `init`
//! writes, `build`'s and `check`'s output, the config-failure line, `run` without a dashboard,
//! the dashboard's columns, `topics list` in a simulation, the listen-host check, `sim run`
//! and a missing `behavior_name`, `setup --check-only`, the environment variables, and the
//! node list and tools ARCHITECTURE.md names. Each test fails if the doc drifts from the
//! binary again.

mod support;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use support::{assert_success, text, TestProject};

fn workspace_file(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(relative)
}

fn read_doc(relative: &str) -> String {
    std::fs::read_to_string(workspace_file(relative))
        .unwrap_or_else(|e| panic!("reading {relative}: {e}"))
}

/// `text` with its line breaks and indentation flowed into single spaces, for sentences
/// that the markdown wraps.
fn flowed(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The ```text block of `doc` under `heading` whose first line is `first`, without that line,
/// with its final newline; each line's `indent` removed (blocks inside a list item).
fn quoted_output(doc: &str, heading: &str, first: &str) -> String {
    let text = read_doc(doc);
    let section = text
        .split_once(&format!("\n{heading}\n"))
        .map(|(_, rest)| rest)
        .unwrap_or_else(|| panic!("no `{heading}` in {doc}"));
    for block in section.split("```text\n").skip(1) {
        let inside = block.split_once("```").map_or(block, |(inside, _)| inside);
        let indent = inside.len() - inside.trim_start_matches(' ').len();
        let mut lines: Vec<&str> = inside
            .lines()
            .map(|l| l.get(indent..).unwrap_or(l.trim_start()))
            .collect();
        // A block inside a list item ends with its fence's indentation.
        while lines.last().is_some_and(|l| l.trim().is_empty()) {
            lines.pop();
        }
        if lines.first() == Some(&first) {
            return lines[1..].iter().map(|l| format!("{l}\n")).collect();
        }
    }
    panic!("no block starting {first:?} under `{heading}` in {doc}")
}

/// Replaces the first `from` in the project file `file` with `to`, failing if it is not there.
fn edit(project: &TestProject, file: &str, from: &str, to: &str) {
    let text = project.read(file);
    assert!(text.contains(from), "{file} has no {from:?}");
    project.write(file, &text.replacen(from, to, 1));
}

/// `{a,b}` in a path, expanded.
fn expand_braces(path: &str) -> Vec<String> {
    match (path.find('{'), path.find('}')) {
        (Some(open), Some(close)) if open < close => path[open + 1..close]
            .split(',')
            .flat_map(|choice| {
                expand_braces(&format!("{}{choice}{}", &path[..open], &path[close + 1..]))
            })
            .collect(),
        _ => vec![path.to_string()],
    }
}

fn files_under(root: &Path, dir: &Path, found: &mut BTreeSet<String>) {
    for entry in std::fs::read_dir(dir).expect("read dir") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            files_under(root, &path, found);
        } else {
            let relative = path.strip_prefix(root).expect("under the root");
            found.insert(relative.to_string_lossy().into_owned());
        }
    }
}

#[test]
fn init_writes_exactly_the_files_the_guide_lists() {
    let guide = read_doc("docs/CLI_GUIDE.md");
    let bullet = guide
        .split_once("\n- Files written: ")
        .and_then(|(_, rest)| rest.split_once("\n- "))
        .map(|(bullet, _)| bullet)
        .expect("the guide's `Files written:` bullet");
    let mut listed = BTreeSet::new();
    // The bullet's paths: a `/` in them, or a file name with its extension; not the fields
    // (`simulation.model_config`) it mentions.
    let is_path = |quoted: &str| {
        quoted.contains('/')
            || quoted == ".gitignore"
            || quoted
                .rsplit_once('.')
                .is_some_and(|(_, ext)| ["json", "md", "toml", "rs", "txt", "lock"].contains(&ext))
    };
    for (i, quoted) in bullet.split('`').enumerate() {
        if i % 2 == 0 || !is_path(quoted) {
            continue;
        }
        for path in expand_braces(quoted) {
            // An empty directory is written with a `.gitkeep`, as the bullet says.
            match path.strip_suffix('/') {
                Some(dir) => listed.insert(format!("{dir}/.gitkeep")),
                None => listed.insert(path),
            };
        }
    }
    let project = TestProject::init("robot");
    let mut written = BTreeSet::new();
    files_under(&project.root, &project.root, &mut written);
    assert_eq!(
        listed, written,
        "docs/CLI_GUIDE.md's `Files written:` (left) against what `mecha10 init` writes (right)"
    );
}

#[test]
fn build_prints_on_a_new_project_what_the_guide_quotes() {
    let project = TestProject::init("robot");
    let out = project.run(&["build"]);
    assert_success(&out, "mecha10 build");
    let quoted = quoted_output("docs/CLI_GUIDE.md", "## `mecha10 build`", "$ mecha10 build");
    assert_eq!(stderr(&out), quoted);
}

#[test]
fn check_passes_on_a_new_project_as_the_guide_quotes() {
    let project = TestProject::init("robot");
    let out = project.run(&["check"]);
    assert_success(&out, "mecha10 check");
    let quoted = quoted_output("docs/CLI_GUIDE.md", "## `mecha10 check`", "$ mecha10 check");
    assert_eq!(stderr(&out), quoted);
}

#[test]
fn one_check_run_names_every_broken_node_config_as_the_guide_quotes() {
    let project = TestProject::init("robot");
    // What the comment on the guide's command says.
    let first = "$ mecha10 check          # with \"interval_secs\": \"two\" in the speaker's config and \"tick_rate_hz\": 0 in the behavior executor's";
    edit(
        &project,
        "configs/nodes/@mecha10/speaker/config.json",
        "\"interval_secs\": 2,",
        "\"interval_secs\": \"two\",",
    );
    edit(
        &project,
        "configs/nodes/@mecha10/behavior-executor/config.json",
        "\"tick_rate_hz\": 5.0,",
        "\"tick_rate_hz\": 0,",
    );
    let out = project.run(&["check"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let quoted = quoted_output("docs/CLI_GUIDE.md", "## `mecha10 check`", first);
    assert_eq!(stderr(&out), quoted);
}

#[test]
fn check_names_every_broken_file_of_every_kind_in_one_run() {
    let project = TestProject::init("robot");
    edit(
        &project,
        "configs/nodes/@mecha10/speaker/config.json",
        "\"interval_secs\": 2,",
        "\"interval_secs\": \"two\",",
    );
    // A syntax error in a node only a mode that is not the default runs.
    project.write("configs/nodes/@mecha10/motor/config.json", "{\n");
    edit(
        &project,
        "configs/nodes/@mecha10/teleop/config.json",
        "\"production\": {",
        "\"production\": { \"no_such_field\": 1,",
    );
    project.write(
        "behaviors/broken.json",
        "{ \"name\": \"broken\", \"root\": { \"type\": \"nosuch\" } }\n",
    );
    let out = project.run(&["check"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let err = stderr(&out);
    for located in [
        "mecha10: configs/nodes/@mecha10/speaker/config.json:3:22: dev.interval_secs:",
        "mecha10: configs/nodes/@mecha10/motor/config.json:",
        "mecha10: configs/nodes/@mecha10/teleop/config.json:",
        "mecha10: behaviors/broken.json:",
    ] {
        assert_eq!(
            err.matches(located).count(),
            1,
            "check should name {located:?} once:\n{err}"
        );
    }
    assert!(
        err.ends_with("mecha10: check failed: configs, behavior files\n"),
        "{err}"
    );
}

#[test]
fn a_node_that_fails_on_its_config_gets_the_line_the_guides_quote() {
    let project = TestProject::init("robot");
    // The template's motor drives a serial port in production, which this machine lacks.
    let out = project.run_env(
        &["dev", "--mode", "teleop", "--for", "3"],
        &[("MECHA10_ENVIRONMENT", "production")],
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let line = "[mecha10] motor failed on its config (exit code 78); not restarting it";
    assert!(
        stdout(&out).lines().any(|l| l == line),
        "no {line:?}:\n{}",
        text(&out)
    );
    let guide = flowed(&read_doc("docs/CLI_GUIDE.md"));
    let generic = line.replace("motor", "<node>");
    assert_eq!(
        guide.matches(&format!("`{generic}`")).count(),
        2,
        "{generic}"
    );
    let configuration = read_doc("docs/architecture/CONFIGURATION.md");
    for node in ["motor", "my-custom-node"] {
        let quoted = line.replace("motor", node);
        assert!(
            configuration.lines().any(|l| l == quoted),
            "CONFIGURATION.md should quote {quoted:?}"
        );
    }
    for doc in ["docs/CLI_GUIDE.md", "docs/architecture/CONFIGURATION.md"] {
        assert!(
            !flowed(&read_doc(doc)).contains("its config is wrong (see the message above)"),
            "{doc} quotes a line the supervisor does not print"
        );
    }
}

#[test]
fn run_has_no_headless_flag_to_offer_and_warns_as_the_guide_says() {
    let project = TestProject::init("robot");
    let help = project.run(&["run", "--help"]);
    assert_success(&help, "mecha10 run --help");
    assert!(!stdout(&help).contains("--headless"), "{}", text(&help));
    let out = project.run(&["run", "--headless", "--for", "3"]);
    assert_success(&out, "mecha10 run --headless --for 3");
    let warning = stderr(&out).lines().next().unwrap_or_default().to_string();
    assert!(
        warning.starts_with("mecha10: warning: `run --headless` does nothing"),
        "{}",
        text(&out)
    );
    assert!(
        stdout(&out).contains("[speaker] INFO saying: Hello from speaker #1"),
        "run prints the nodes' lines:\n{}",
        text(&out)
    );
    let guide = flowed(&read_doc("docs/CLI_GUIDE.md"));
    assert!(
        guide.contains(&format!("``{warning}``")),
        "the guide should quote {warning:?}"
    );
    assert!(!guide.contains("In this version that is the only difference"));
}

/// tmux on a server of the test's own (`-L`), so nothing else's sessions are touched.
struct Tmux(String);

impl Tmux {
    fn run(&self, args: &[&str]) -> String {
        let out = Command::new("tmux")
            .args(["-L", &self.0])
            .args(args)
            .output()
            .expect("tmux (the CI installs it)");
        String::from_utf8_lossy(&out.stdout).into_owned()
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        self.run(&["kill-server"]);
    }
}

#[test]
fn the_dashboard_shows_messages_per_second_as_the_guide_draws_it() {
    let guide = read_doc("docs/CLI_GUIDE.md");
    assert!(!guide.contains("Not shown yet: messages per second"));
    if Command::new("tmux").arg("-V").output().is_err() {
        assert!(std::env::var_os("CI").is_none(), "tmux is missing");
        eprintln!("SKIPPED: the dashboard needs a terminal, which tmux provides");
        return;
    }
    let drawn = quoted_output(
        "docs/CLI_GUIDE.md",
        "### The dashboard",
        "mecha10 dev  mode dev  environment dev  router tcp/127.0.0.1:40995",
    );
    let header = drawn
        .lines()
        .find(|l| l.contains("NODE"))
        .expect("the header row")
        .to_string();
    let keys = drawn.lines().last().expect("the key line").to_string();
    let project = TestProject::init("robot");
    let tmux = Tmux(format!("mecha10-docs-{}", std::process::id()));
    let command = format!(
        "cd '{}' && '{}' dev --for 60",
        project.root.display(),
        support::mecha10_bin().display()
    );
    let width = header.chars().count().to_string();
    tmux.run(&[
        "new-session",
        "-d",
        "-s",
        "dev",
        "-x",
        &width,
        "-y",
        "20",
        &command,
    ]);
    let mut screen = String::new();
    support::until("the dashboard", Duration::from_secs(60), || {
        screen = tmux.run(&["capture-pane", "-p", "-t", "dev"]);
        screen.lines().any(|l| l.contains("│speaker "))
    });
    assert!(
        screen.lines().any(|l| l.trim_end() == header.trim_end()),
        "the guide's header row {header:?} is not on the screen:\n{screen}"
    );
    assert!(
        screen.lines().any(|l| l.trim_end() == keys.trim_end()),
        "the guide's key line {keys:?} is not on the screen:\n{screen}"
    );
    tmux.run(&["send-keys", "-t", "dev", "q"]);
}

/// A `topics list` row without its rate: the topic, then who publishes and who reads it.
fn without_rate(row: &str) -> Option<(String, String)> {
    let (topic, rest) = row.trim().split_once(' ')?;
    let (_, endpoints) = rest.trim_start().split_once(" Hz  ")?;
    Some((topic.to_string(), endpoints.to_string()))
}

#[test]
fn topics_list_in_a_simulation_session_shows_the_rows_the_guide_quotes() {
    let guide = read_doc("docs/CLI_GUIDE.md");
    assert!(!flowed(&guide).contains("the bridge has exited"));
    // The block under the sentence about the simulation (the first is the speaker's).
    let quoted = guide
        .split_once("--mode simulation` (the bridge runs until the session stops):")
        .map(|(_, rest)| rest)
        .and_then(|rest| rest.split_once("```text\n"))
        .and_then(|(_, rest)| rest.split_once("```"))
        .map(|(block, _)| block.to_string())
        .expect("the guide's `topics list` of a simulation session");
    let expected: Vec<(String, String)> = quoted.lines().filter_map(without_rate).collect();
    assert!(expected.len() >= 9, "{quoted}");
    let project = TestProject::init("robot");
    let mut session = support::mecha10(&project.root)
        .args(["dev", "--mode", "simulation", "--for", "25"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start mecha10 dev");
    let mut listed = Vec::new();
    support::until("every topic of the guide", Duration::from_secs(20), || {
        let out = project.run(&["topics", "list"]);
        listed = stdout(&out).lines().filter_map(without_rate).collect();
        expected.iter().all(|row| listed.contains(row))
    });
    let _ = session.wait();
    assert_eq!(
        listed, expected,
        "`mecha10 topics list` (left) against the guide"
    );
}

#[test]
fn a_listen_address_of_another_machine_stops_build_check_and_dev_as_the_guide_quotes() {
    let guide = read_doc("docs/architecture/CONFIGURATION.md");
    let block = guide
        .split("```text\n")
        .filter_map(|b| b.split_once("\n```").map(|(inside, _)| inside))
        .find(|b| b.contains("192.0.2.55"))
        .map(|b| format!("{b}\n"))
        .expect("CONFIGURATION.md quotes the error for tcp/192.0.2.55:7447");
    let project = TestProject::init("robot");
    // 192.0.2.0/24 is TEST-NET-1: never an address of this machine. The check only binds.
    project.with_network(r#"{ "listen": ["tcp/192.0.2.55:7447"] }"#);
    // Which line of the template's mecha10.json `network` lands on is the template's
    // business: the quoted line number stands for whichever it is.
    let line_of = |message: &str| -> String {
        message
            .split_once("mecha10.json:")
            .and_then(|(_, rest)| rest.split_once(':'))
            .map(|(line, _)| line.to_string())
            .expect("a located error")
    };
    let quoted_line = line_of(&block);
    for args in [&["build"][..], &["check"], &["dev", "--for", "1"]] {
        let out = project.run(args);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", text(&out));
        let printed = stderr(&out);
        let line = line_of(&printed);
        let printed = printed
            .replace(
                &format!("mecha10.json:{line}:"),
                &format!("mecha10.json:{quoted_line}:"),
            )
            .replace(&format!("\n{line} |"), &format!("\n{quoted_line} |"));
        assert_eq!(printed, block, "mecha10 {args:?}");
    }
}

#[test]
fn sim_run_reports_a_missing_behavior_name_at_its_place_in_either_section() {
    let guide = flowed(&read_doc("docs/BEHAVIOR_TREES_GUIDE.md"));
    assert!(guide.contains(
        "is reported, with its place in the config file, by `mecha10 dev`, `run`, `build` and \
         `sim run` before any node starts, in both the `dev` and the `production` section"
    ));
    let file = "configs/nodes/@mecha10/behavior-executor/config.json";
    for (section, line) in [("dev", "2:10"), ("production", "14:17")] {
        let project = TestProject::init("robot");
        let config = project.read(file);
        let start = config.find(&format!("\"{section}\"")).expect("the section");
        let named = start
            + config[start..]
                .find("    \"behavior_name\": \"idle_wander\",\n")
                .expect("its behavior_name");
        let line_end = named + config[named..].find('\n').expect("end of line") + 1;
        project.write(
            file,
            &format!("{}{}", &config[..named], &config[line_end..]),
        );
        for environment in ["dev", "production"] {
            let out = project.run_env(
                &["sim", "run", "--headless", "--duration", "1"],
                &[("MECHA10_ENVIRONMENT", environment)],
            );
            assert_eq!(
                out.status.code(),
                Some(1),
                "{section} missing, {environment}: {}",
                text(&out)
            );
            let err = stderr(&out);
            let expected =
                format!("mecha10: {file}:{line}: {section}: missing field `behavior_name`\n");
            assert!(
                err.starts_with(&expected) && err.contains("= hint: add \"behavior_name\""),
                "{section} missing, {environment}:\n{err}"
            );
        }
    }
}

#[test]
fn setup_check_only_without_a_venv_prints_what_the_guide_quotes() {
    let project = TestProject::init("robot");
    let out = project.run(&["setup", "--check-only"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let root = project.root.display().to_string();
    // The Python found is this machine's; the rest is the project's.
    let shown = |s: &str| -> Vec<String> {
        s.lines()
            .map(|l| match l.trim_start().starts_with("python:") {
                true => "  python: <found>".to_string(),
                false => l.replace(&root, "/home/me/my-robot"),
            })
            .collect()
    };
    let actual = shown(&format!("{}{}", stdout(&out), stderr(&out)));
    let quoted = quoted_output(
        "docs/CLI_GUIDE.md",
        "## `mecha10 setup`",
        "$ mecha10 setup --check-only",
    );
    assert_eq!(actual, shown(&quoted));
}

#[test]
fn the_environment_table_names_every_variable_the_binary_reads() {
    let guide = read_doc("docs/CLI_GUIDE.md");
    let table = guide
        .split_once("\n## Environment variables\n")
        .map(|(_, rest)| rest)
        .expect("the guide's environment variables");
    let row = |name: &str| {
        table
            .lines()
            .find(|l| l.starts_with(&format!("| `{name}` |")))
            .map(str::to_string)
    };
    let mut read = BTreeSet::new();
    for krate in [
        "mecha10-cli",
        "mecha10-runtime",
        "mecha10-messaging",
        "mecha10-core",
        "mecha10-nodes",
    ] {
        let mut files = BTreeSet::new();
        let src = workspace_file(&format!("crates/{krate}/src"));
        files_under(&src, &src, &mut files);
        for file in files.iter().filter(|f| f.ends_with(".rs")) {
            let source = std::fs::read_to_string(src.join(file)).expect("source");
            for piece in source.split("\"MECHA10_").skip(1) {
                let name: String = piece
                    .chars()
                    .take_while(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || *c == '_')
                    .collect();
                // Variables of our own tests and benchmarks are not the product's.
                if piece[name.len()..].starts_with('"')
                    && !name.contains("TEST")
                    && !name.contains("BENCH")
                {
                    read.insert(format!("MECHA10_{name}"));
                }
            }
        }
    }
    assert!(read.contains("MECHA10_FRAMEWORK_PATH"), "{read:?}");
    let missing: Vec<&String> = read.iter().filter(|v| row(v).is_none()).collect();
    assert!(missing.is_empty(), "the guide's table lacks {missing:?}");
    // The variables of cargo's that the node host's build follows, as cargo does.
    for name in ["CARGO_BUILD_BUILD_DIR", "CARGO_TARGET_DIR", "CARGO_HOME"] {
        assert!(row(name).is_some(), "the guide's table lacks {name}");
    }
    let build = row("CARGO_BUILD_BUILD_DIR").expect("its row");
    assert!(build.contains("~/.cargo/mecha10/build"), "{build}");
    assert_eq!(
        mecha10_runtime::SHARED_BUILD_DIR,
        "{cargo-cache-home}/mecha10/build",
        "the guide spells out where this is"
    );
}

#[test]
fn the_architecture_names_every_framework_node_and_only_tools_that_exist() {
    let architecture = read_doc("docs/ARCHITECTURE.md");
    let row = architecture
        .lines()
        .find(|l| l.starts_with("| `mecha10-nodes` |"))
        .expect("the crate map's mecha10-nodes row");
    let named: BTreeSet<String> = row
        .split('`')
        .skip(3)
        .step_by(2)
        .map(|n| n.trim_start_matches("@mecha10/").to_string())
        .collect();
    let dir = tempfile::tempdir().expect("temp dir");
    let out = support::mecha10(dir.path())
        .args(["node", "list"])
        .output()
        .expect("run");
    assert_success(&out, "mecha10 node list");
    let shipped: BTreeSet<String> = stdout(&out)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(|n| n.trim_start_matches("@mecha10/").to_string())
        .collect();
    assert_eq!(
        named, shipped,
        "ARCHITECTURE.md's node list against `mecha10 node list`"
    );
    // Every `mecha10 <command>` it names runs.
    let commands: BTreeSet<&str> = architecture
        .split("`mecha10 ")
        .skip(1)
        .filter_map(|rest| rest.split(['`', ' ', '|']).next())
        .filter(|c| c.chars().all(|ch| ch.is_ascii_lowercase()) && !c.is_empty())
        .collect();
    for command in &commands {
        let help = support::mecha10(dir.path())
            .args([command, "--help"])
            .output()
            .expect("run");
        assert_success(&help, &format!("mecha10 {command} --help"));
    }
    assert!(
        commands.contains("mode") && commands.contains("topics"),
        "{commands:?}"
    );
    // Every supervisor event and command it names is one the supervisor has.
    let supervisor = read_doc("crates/mecha10-runtime/src/supervisor.rs");
    let section = architecture
        .split_once("## How the live tools plug in\n")
        .and_then(|(_, rest)| rest.split_once("\n## "))
        .map(|(section, _)| section)
        .expect("the live tools section");
    for word in section.split('`').skip(1).step_by(2) {
        let name = word.split('(').next().unwrap_or_default();
        let name = name.rsplit("::").next().unwrap_or_default();
        if name.chars().next().is_some_and(|c| c.is_ascii_uppercase())
            && name.chars().all(|c| c.is_ascii_alphabetic())
            && ![
                "SupervisorEvent",
                "SupervisorCommand",
                "TopicPattern",
                "Bus",
            ]
            .contains(&name)
            && !name.starts_with("Image")
            && !name.contains("Envelope")
        {
            assert!(
                [" {", "(", ",", " ="]
                    .iter()
                    .any(|end| supervisor.contains(&format!("    {name}{end}"))),
                "ARCHITECTURE.md names `{word}`, which supervisor.rs does not have"
            );
        }
    }
    assert!(!architecture.contains("Not yet built"));
}

#[test]
fn performance_owes_no_decision_that_was_made() {
    let performance = read_doc("docs/PERFORMANCE.md");
    let owed = performance
        .split_once("\n## Owed\n")
        .map(|(_, rest)| rest)
        .expect("PERFORMANCE.md's Owed");
    // The ring stayed: the messaging crate carries no iceoryx2.
    let messaging = read_doc("crates/mecha10-messaging/Cargo.toml");
    assert!(!messaging.contains("iceoryx2"));
    assert!(
        !flowed(owed).contains("keep the ring or move to iceoryx2"),
        "Owed still calls the ring-or-iceoryx2 decision open"
    );
}
