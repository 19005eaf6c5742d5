//! The hostile corpus (`tests/hostile/*.cases`, described in `tests/hostile/README.md`): every
//! malformed file through every command that reads it. Each must fail with exit code 1 and a
//! clear, located error within 30 s: no panic, no hang, no node restarted.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

use support::{copy_dir, mecha10, text, TestProject};

/// Longest any command of a case may take.
const LIMIT: Duration = Duration::from_secs(30);

#[derive(Debug)]
struct Case {
    name: String,
    file: String,
    also: Vec<(String, String)>,
    run: Vec<String>,
    expect: Vec<String>,
    content: String,
}

fn parse_cases(path: &Path) -> Vec<Case> {
    let text = std::fs::read_to_string(path).expect("corpus file");
    let mut cases = Vec::new();
    for block in text.split("=== ").filter(|b| !b.trim().is_empty()) {
        let (head, content) = block
            .split_once("\n---\n")
            .unwrap_or_else(|| panic!("{}: a case without `---`: {block}", path.display()));
        let mut lines = head.lines();
        let mut case = Case {
            name: lines.next().unwrap_or_default().trim().to_owned(),
            file: String::new(),
            also: Vec::new(),
            run: Vec::new(),
            expect: Vec::new(),
            content: content.trim_end_matches('\n').to_owned(),
        };
        for line in lines {
            let (key, value) = line.split_once(": ").expect("`key: value`");
            match key {
                "file" => case.file = value.to_owned(),
                "also" => {
                    let (file, text) = value.split_once(" = ").expect("`also: FILE = TEXT`");
                    case.also.push((file.to_owned(), text.to_owned()));
                }
                "run" => case.run = value.split_whitespace().map(str::to_owned).collect(),
                "expect" => case.expect.push(value.to_owned()),
                other => panic!("{}: unknown key `{other}`", path.display()),
            }
        }
        assert!(
            !case.file.is_empty() && !case.run.is_empty() && !case.expect.is_empty(),
            "{}: case `{}` needs file, run and expect",
            path.display(),
            case.name
        );
        cases.push(case);
    }
    cases
}

fn args_of(command: &str) -> &'static [&'static str] {
    match command {
        "build" => &["build"],
        "dev" => &["dev", "--for", "5"],
        "sim-mode" => &["dev", "--mode", "simulation", "--for", "5"],
        "sim" => &[
            "sim",
            "run",
            "--headless",
            "--duration",
            "1",
            "--behavior",
            "idle_wander",
        ],
        "validate" => &["behavior", "validate"],
        other => panic!("unknown command `{other}`"),
    }
}

/// Runs `args` in `dir`, killing it past [`LIMIT`]; `None` when it had to be killed.
fn run_bounded(dir: &Path, args: &[&str]) -> Option<Output> {
    let mut child = mecha10(dir)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn mecha10");
    let started = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return Some(child.wait_with_output().expect("output"));
        }
        if started.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn write(root: &Path, relative: &str, content: &str) {
    let path = root.join(relative);
    if path.is_dir() {
        std::fs::remove_dir_all(&path).expect("remove dir");
    } else if path.symlink_metadata().is_ok() {
        std::fs::remove_file(&path).expect("remove file");
    }
    std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
    match content {
        "@dir" => std::fs::create_dir_all(&path).expect("mkdir"),
        "@loop" => {
            std::os::unix::fs::symlink(path.file_name().expect("name"), &path).expect("symlink")
        }
        text => std::fs::write(&path, text).expect("write"),
    }
}

/// Runs every case of `tests/hostile/<class>.cases`, each on a copy of one fresh project.
fn run_class(class: &str) {
    let corpus = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/hostile")
        .join(format!("{class}.cases"));
    let template = TestProject::init("robot");
    let mut failures = Vec::new();
    for case in parse_cases(&corpus) {
        let scratch = tempfile::tempdir().expect("temp dir");
        let root = scratch.path().join("robot");
        copy_dir(&template.root, &root);
        for (file, text) in &case.also {
            write(&root, file, text);
        }
        write(&root, &case.file, &case.content);
        for command in &case.run {
            let args = args_of(command);
            let Some(out) = run_bounded(&root, args) else {
                failures.push(format!("{}: `{command}` ran past {LIMIT:?}", case.name));
                continue;
            };
            let stderr = String::from_utf8_lossy(&out.stderr);
            let stdout = String::from_utf8_lossy(&out.stdout);
            let mut wrong = Vec::new();
            if out.status.code() != Some(1) {
                wrong.push(format!("exit {:?}, expected 1", out.status.code()));
            }
            for needle in &case.expect {
                if !stderr.contains(needle.as_str()) {
                    wrong.push(format!("no {needle:?}"));
                }
            }
            if !case.content.starts_with('@') && !located(&stderr, &case.file) {
                wrong.push(format!("no `{}:LINE:COL:` location", case.file));
            }
            if stderr.contains("panicked") || stdout.contains("panicked") {
                wrong.push("a panic".to_owned());
            }
            if stdout.contains("restarting") {
                wrong.push("a node was restarted".to_owned());
            }
            if !wrong.is_empty() {
                failures.push(format!(
                    "{}: `mecha10 {}`: {}\n{}",
                    case.name,
                    args.join(" "),
                    wrong.join("; "),
                    text(&out)
                ));
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n\n"));
}

/// Whether `stderr` names `file` with a line and column (`file:3:14:`).
fn located(stderr: &str, file: &str) -> bool {
    stderr.match_indices(&format!("{file}:")).any(|(at, m)| {
        let rest = &stderr[at + m.len()..];
        let mut parts = rest.splitn(3, ':');
        let line = parts.next().unwrap_or_default();
        let column = parts.next().unwrap_or_default();
        !line.is_empty()
            && line.chars().all(|c| c.is_ascii_digit())
            && !column.is_empty()
            && column.chars().all(|c| c.is_ascii_digit())
    })
}

#[test]
fn huge_and_tiny_numbers_are_range_errors() {
    run_class("numbers");
}

#[test]
fn values_out_of_range_are_config_errors_before_anything_starts() {
    run_class("config_errors");
}

#[test]
fn build_checks_everything_dev_and_sim_run_read() {
    run_class("build_checks");
}

#[test]
fn files_are_what_they_claim() {
    run_class("files");
}

#[test]
fn errors_say_the_right_thing() {
    run_class("messages");
}

#[test]
fn bad_numbers_on_the_command_line_are_usage_errors() {
    let project = TestProject::init("robot");
    for args in [
        &["dev", "--for", "1e20"][..],
        &["dev", "--for", "0"],
        &["run", "--for", "-1"],
        &["sim", "run", "--headless", "--duration", "1e20"],
        &[
            "sim",
            "run",
            "--headless",
            "--duration",
            "1",
            "--speed",
            "1e-300",
        ],
        &[
            "sim",
            "run",
            "--headless",
            "--duration",
            "1",
            "--speed",
            "fast",
        ],
    ] {
        let out = run_bounded(&project.root, args).expect("ends at once");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}:\n{}", text(&out));
        assert!(
            stderr.contains("expected") && !stderr.contains("panicked"),
            "{args:?}:\n{}",
            text(&out)
        );
    }
}
