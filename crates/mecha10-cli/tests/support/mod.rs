//! `TestProject`: a fresh project in a temp dir, and the real `mecha10` binary run on it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A project made by `mecha10 init` in a temporary directory.
pub struct TestProject {
    _dir: tempfile::TempDir,
    pub root: PathBuf,
}

/// The `mecha10` binary under test.
pub fn mecha10_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_mecha10"))
}

/// One target directory for every project a test builds, so zenoh and the framework compile
/// once per test run, not once per test. It is not the workspace's own target directory,
/// whose lock `cargo test` may hold while tests run.
///
/// The first call in a test binary sweeps it with `mecha10 clean --cache`, which removes the
/// files of the projects earlier test binaries (and runs) built and deleted, so the directory
/// does not grow by a binary per test project per run.
pub fn shared_target_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("projects-target");
    static SWEEP: std::sync::Once = std::sync::Once::new();
    SWEEP.call_once(|| {
        let out = Command::new(mecha10_bin())
            .args(["clean", "--cache"])
            .current_dir(env!("CARGO_TARGET_TMPDIR"))
            .env_remove("CARGO_TARGET_DIR")
            .env("CARGO_BUILD_BUILD_DIR", &dir)
            .output()
            .expect("run mecha10 clean --cache");
        assert_success(
            &out,
            "mecha10 clean --cache on the tests' shared build directory",
        );
    });
    dir
}

/// `cargo build ARGS` at the project root into the tests' shared build directory, as a user
/// would run it, with the project's files recorded there as a node-host build records them,
/// so the sweep (see [`shared_target_dir`]) removes them once the project is gone.
pub fn cargo_build(root: &Path, args: &[&str]) -> Output {
    let started = std::time::SystemTime::now();
    let build = shared_target_dir();
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .arg("build")
        .args(args)
        .arg("--message-format=json-render-diagnostics")
        .current_dir(root)
        .env_remove("CARGO_TARGET_DIR")
        .env("CARGO_BUILD_BUILD_DIR", &build)
        .output()
        .expect("cargo build");
    mecha10_runtime::build_owners::record_build(&build, root, &out.stdout, started)
        .expect("record the project's files in the shared build directory");
    out
}

/// The Python venv the tests share with mecha10-vision's (`target/test-venv`: onnx,
/// onnxruntime, numpy), made once by its `ensure_venv.py` under a lock. Fails the test with
/// pip's output when it cannot be made (no python3, PyPI unreachable).
pub fn shared_test_venv() -> PathBuf {
    let manifest_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let target = match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) if !dir.is_empty() => manifest_dir.join("../..").join(dir),
        _ => manifest_dir.join("../../target"),
    };
    let root = target.join("test-venv");
    let script = manifest_dir.join("../mecha10-vision/tests/python/ensure_venv.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&root)
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3 {}: {e}", script.display()));
    assert!(
        out.status.success(),
        "could not make the shared Python test venv at {} (is PyPI reachable?):\n{}",
        root.display(),
        text(&out)
    );
    root
}

/// A `mecha10` command with the test environment.
pub fn mecha10(cwd: &Path) -> Command {
    let mut c = Command::new(mecha10_bin());
    c.current_dir(cwd)
        .env_remove("CARGO_TARGET_DIR")
        .env("CARGO_BUILD_BUILD_DIR", shared_target_dir())
        .env_remove("MECHA10_ENVIRONMENT")
        .env_remove("RUST_LOG");
    c
}

/// A project that built something (it has a `target/`) takes its files out of the shared
/// build directory with `mecha10 clean` before its directory goes.
impl Drop for TestProject {
    fn drop(&mut self) {
        if self.root.join("target").is_dir() {
            let _ = mecha10(&self.root).arg("clean").output();
        }
    }
}

impl TestProject {
    /// `mecha10 init <name>` in a fresh temp dir.
    pub fn init(name: &str) -> TestProject {
        let dir = tempfile::tempdir().expect("temp dir");
        let out = mecha10(dir.path())
            .args(["init", name])
            .output()
            .expect("run mecha10 init");
        assert_success(&out, "mecha10 init");
        let root = dir.path().join(name);
        TestProject { _dir: dir, root }
    }

    pub fn path(&self, relative: &str) -> PathBuf {
        self.root.join(relative)
    }

    pub fn read(&self, relative: &str) -> String {
        std::fs::read_to_string(self.path(relative))
            .unwrap_or_else(|e| panic!("reading {relative}: {e}"))
    }

    pub fn write(&self, relative: &str, text: &str) {
        let p = self.path(relative);
        std::fs::create_dir_all(p.parent().expect("parent")).expect("mkdir");
        std::fs::write(p, text).expect("write");
    }

    /// Edits `mecha10.json` as JSON.
    pub fn edit_project(&self, edit: impl FnOnce(&mut serde_json::Value)) {
        let mut v: serde_json::Value =
            serde_json::from_str(&self.read("mecha10.json")).expect("json");
        edit(&mut v);
        self.write(
            "mecha10.json",
            &serde_json::to_string_pretty(&v).expect("json"),
        );
    }

    /// `mecha10 <args>` in the project.
    pub fn run(&self, args: &[&str]) -> Output {
        mecha10(&self.root)
            .args(args)
            .output()
            .expect("run mecha10")
    }

    /// `mecha10 <args>` in the project with extra environment variables.
    pub fn run_env(&self, args: &[&str], env: &[(&str, &str)]) -> Output {
        mecha10(&self.root)
            .args(args)
            .envs(env.iter().copied())
            .output()
            .expect("run mecha10")
    }

    /// Copies a fixture node crate from `tests/fixtures/<name>` into `nodes/<name>`, with its
    /// config, and lists it in `nodes.custom` and in `mode`.
    pub fn add_custom_node(&self, name: &str, mode: &str) {
        let fixture = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(name);
        copy_dir(&fixture.join("crate"), &self.path(&format!("nodes/{name}")));
        let config = std::fs::read_to_string(fixture.join("config.json")).expect("fixture config");
        self.write(&format!("configs/nodes/@local/{name}/config.json"), &config);
        self.edit_project(|p| {
            p["nodes"]["custom"]
                .as_array_mut()
                .expect("custom list")
                .push(serde_json::json!({"name": name, "path": format!("nodes/{name}"), "enabled": true}));
            p["lifecycle"]["modes"][mode]["nodes"]
                .as_array_mut()
                .expect("mode nodes")
                .push(serde_json::json!(name));
        });
    }

    /// Gives `mecha10.json` a `network` section (`network` is its JSON), as its last field.
    pub fn with_network(&self, network: &str) {
        let json = self.read("mecha10.json");
        let body = json
            .trim_end()
            .strip_suffix('}')
            .expect("an object")
            .trim_end();
        self.write(
            "mecha10.json",
            &format!("{body},\n  \"network\": {network}\n}}\n"),
        );
    }

    pub fn log(&self, node: &str) -> String {
        std::fs::read_to_string(self.path(&format!("logs/{node}.log"))).unwrap_or_default()
    }
}

/// Copies the directory tree `from` to `to`.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for entry in std::fs::read_dir(from).expect("read dir") {
        let entry = entry.expect("entry");
        let target = to.join(entry.file_name());
        if entry.file_type().expect("type").is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).expect("copy");
        }
    }
}

pub fn text(out: &Output) -> String {
    format!(
        "--- stdout\n{}\n--- stderr\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

pub fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}",
        out.status,
        text(out)
    );
}

/// Asserts the command failed with `code` and that stderr contains every one of `needles`.
pub fn assert_fails_with(out: &Output, code: i32, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(code),
        "expected exit code {code}:\n{}",
        text(out)
    );
    for n in needles {
        assert!(stderr.contains(n), "stderr lacks {n:?}:\n{}", text(out));
    }
    assert!(
        !stderr.contains("panicked"),
        "a panic reached the user:\n{}",
        text(out)
    );
}

/// The first ```text block after the heading line `heading` in docs/CLI_GUIDE.md that starts
/// with `starting`, with its final newline: for tests that keep quoted output true.
pub fn guide_block(heading: &str, starting: &str) -> String {
    let guide = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/CLI_GUIDE.md"),
    )
    .expect("docs/CLI_GUIDE.md");
    let section = guide
        .split_once(&format!("\n{heading}\n"))
        .map(|(_, rest)| rest)
        .unwrap_or_else(|| panic!("no `{heading}` in the guide"));
    let block = section
        .split("```text\n")
        .skip(1)
        .map(|b| b.split_once("\n```").map_or(b, |(inside, _)| inside))
        .find(|b| b.starts_with(starting))
        .unwrap_or_else(|| panic!("no block starting {starting:?} under `{heading}`"));
    format!("{block}\n")
}

/// A command's `--help` as docs/CLI_GUIDE.md quotes it: from `Usage:` on, without the
/// `--help`/`--version` lines every command has.
pub fn quoted_help(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .skip_while(|l| !l.starts_with("Usage:"))
        .filter(|l| !l.contains("--help") && !l.contains("--version"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// Polls `ready` every 50 ms until it holds, failing the test after `within`.
pub fn until(what: &str, within: std::time::Duration, mut ready: impl FnMut() -> bool) {
    let start = std::time::Instant::now();
    while !ready() {
        assert!(start.elapsed() < within, "waited too long for {what}");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}
