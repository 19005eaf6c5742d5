//! `mecha10 setup`: a real venv and a real pip on a temp project.
//!
//! To keep the suite fast the projects' requirements.txt names `six` (one small pure-Python
//! wheel) instead of onnx and onnxruntime. The install needs PyPI; when PyPI cannot be
//! reached, the failing test says so.

mod support;

use std::process::Output;

use support::{assert_fails_with, assert_success, text, TestProject};

/// Fails the test with a plain message when pip could not reach the package index.
fn assert_pypi_reached(out: &Output) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    let unreachable = [
        "NewConnectionError",
        "Temporary failure in name resolution",
        "Network is unreachable",
        "ProxyError",
        "Max retries exceeded",
    ];
    if let Some(sign) = unreachable.iter().find(|s| stderr.contains(*s)) {
        panic!(
            "PyPI is unreachable from this machine (pip said {sign:?}), so this test of a real \
             `pip install` cannot run:\n{}",
            text(out)
        );
    }
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn setup_creates_the_venv_installs_requirements_and_then_changes_nothing() {
    let p = TestProject::init("robot");
    p.write("requirements.txt", "six\n");

    let first = p.run(&["setup"]);
    assert_pypi_reached(&first);
    assert_success(&first, "mecha10 setup");
    let err = String::from_utf8_lossy(&first.stderr);
    assert!(
        err.contains("[1/3] Looking for Python 3.8+"),
        "{}",
        text(&first)
    );
    assert!(
        err.contains("[3/3] Installing requirements.txt"),
        "{}",
        text(&first)
    );
    assert!(
        err.contains("six"),
        "pip's own lines are shown:\n{}",
        text(&first)
    );
    let out = stdout(&first);
    assert!(out.contains("created the venv"), "{}", text(&first));
    assert!(
        out.contains(&p.path(".venv").display().to_string()),
        "{}",
        text(&first)
    );
    assert!(out.contains("onnxruntime: not installed (requirements.txt does not name it)"));
    assert!(p.path(".venv/bin/python").exists());
    let marker = p.read(".venv/.mecha10-requirements.sha256");
    assert_eq!(marker.trim().len(), 64, "{marker:?}");

    let again = p.run(&["setup"]);
    assert_success(&again, "second mecha10 setup");
    assert!(
        stdout(&again).starts_with("Nothing to do:"),
        "{}",
        text(&again)
    );
    assert!(
        !String::from_utf8_lossy(&again.stderr).contains("pip"),
        "{}",
        text(&again)
    );

    let check = p.run(&["setup", "--check-only"]);
    assert_success(&check, "mecha10 setup --check-only");
    let report = stdout(&check);
    assert!(
        report.contains("requirements.txt installed and current"),
        "{report}"
    );
    assert!(report.contains("onnxruntime is not importable"), "{report}");
    assert!(report.contains("Set up."), "{report}");

    // The base Python only makes the venv: a working venv is set up without it.
    let no_base = p.run_env(
        &["setup", "--check-only"],
        &[("MECHA10_PYTHON", "/nonexistent")],
    );
    assert_success(
        &no_base,
        "mecha10 setup --check-only without the base Python",
    );
    assert!(
        stdout(&no_base).contains("/nonexistent: not found"),
        "{}",
        text(&no_base)
    );

    // A changed requirements file is noticed, and only reported by --check-only.
    p.write("requirements.txt", "six\n# a comment\n");
    let stale = p.run(&["setup", "--check-only"]);
    assert_fails_with(
        &stale,
        1,
        &[
            "mecha10: setup is not done: requirements not current",
            "run `mecha10 setup`",
        ],
    );
    assert!(stdout(&stale).contains("changed since it was installed"));
    assert_eq!(p.read(".venv/.mecha10-requirements.sha256"), marker);

    // ... and installed again (the venv is kept) by setup itself.
    let update = p.run(&["setup"]);
    assert_pypi_reached(&update);
    assert_success(&update, "mecha10 setup after a change");
    assert!(
        stdout(&update).contains("updated the venv"),
        "{}",
        text(&update)
    );
    assert!(String::from_utf8_lossy(&update.stderr).contains("[1/2] Using the existing"));
    assert_ne!(p.read(".venv/.mecha10-requirements.sha256"), marker);
}

#[test]
fn setup_without_python_says_so() {
    let p = TestProject::init("robot");
    let out = p.run_env(&["setup"], &[("MECHA10_PYTHON", "/nonexistent")]);
    assert_fails_with(
        &out,
        1,
        &[
            "mecha10: no Python 3.8+ found (/nonexistent: not found)",
            "MECHA10_PYTHON",
        ],
    );
    assert!(!p.path(".venv").exists());

    let check = p.run_env(
        &["setup", "--check-only"],
        &[("MECHA10_PYTHON", "/nonexistent")],
    );
    assert_fails_with(
        &check,
        1,
        &["setup is not done: no usable Python, no .venv"],
    );
    assert!(stdout(&check).contains(".venv does not exist"));
}

#[test]
fn setup_with_a_package_that_does_not_exist_shows_pips_error() {
    let p = TestProject::init("robot");
    p.write(
        "requirements.txt",
        "this-package-does-not-exist-mecha10==0\n",
    );
    let out = p.run(&["setup"]);
    assert_pypi_reached(&out);
    assert_fails_with(
        &out,
        1,
        &[
            "mecha10: `pip install -r requirements.txt` failed",
            "pip said:",
            "ERROR: Could not find a version that satisfies the requirement this-package-does-not-exist-mecha10==0",
            "pip cannot find a package of requirements.txt",
        ],
    );
    assert!(!p.path(".venv/.mecha10-requirements.sha256").exists());
    let check = p.run(&["setup", "--check-only"]);
    assert_fails_with(&check, 1, &["requirements not installed"]);
}

#[test]
fn setup_with_an_unreachable_index_shows_pips_error() {
    let p = TestProject::init("robot");
    p.write("requirements.txt", "six\n");
    // A port nothing listens on: bound, then closed.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("free port")
        .port();
    let index = format!("http://127.0.0.1:{port}/simple");
    let out = p.run_env(
        &["setup"],
        &[
            ("PIP_INDEX_URL", index.as_str()),
            ("PIP_RETRIES", "0"),
            ("PIP_TIMEOUT", "5"),
            ("PIP_FIND_LINKS", ""),
        ],
    );
    assert_fails_with(
        &out,
        1,
        &[
            "`pip install -r requirements.txt` failed",
            "pip said:",
            "six",
        ],
    );
    assert!(!p.path(".venv/.mecha10-requirements.sha256").exists());
}

#[test]
fn setup_help_names_its_flags() {
    let p = TestProject::init("robot");
    let out = p.run(&["setup", "--help"]);
    assert_success(&out, "mecha10 setup --help");
    let help = stdout(&out);
    assert!(
        help.contains("--check-only") && help.contains("--project"),
        "{help}"
    );
}
