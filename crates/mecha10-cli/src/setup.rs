//! `mecha10 setup`: the project's Python environment for AI nodes, `.venv` with the packages
//! of `requirements.txt` (onnx and onnxruntime in the template).
//!
//! Setup is remembered by the SHA-256 of `requirements.txt` in `.venv/.mecha10-requirements.sha256`,
//! written only after pip succeeded: a second run with the same file and a working venv does
//! nothing. `pip install -r requirements.txt` by hand works too; it just is not remembered.

use std::io::{BufRead as _, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;

use anyhow::Context as _;
use clap::Args;

use crate::venv::{self, VENV_DIR};

#[derive(Debug, Args)]
pub(crate) struct SetupArgs {
    /// Only report: Python, the venv, whether the requirements are installed and current, and
    /// onnxruntime's version and library. Changes nothing; exits 1 when setup is not done.
    #[arg(long)]
    pub(crate) check_only: bool,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

const REQUIREMENTS: &str = "requirements.txt";
const MARKER: &str = ".mecha10-requirements.sha256";
const MIN_PYTHON: (u32, u32) = (3, 8);

/// A Python interpreter that ran.
#[derive(Debug)]
struct Python {
    command: PathBuf,
    version: (u32, u32, u32),
    executable: String,
}

impl Python {
    fn version_text(&self) -> String {
        let (a, b, c) = self.version;
        format!("{a}.{b}.{c}")
    }
}

/// Runs `command` to learn its version; `Err` says why it is not usable.
fn probe(command: &Path) -> Result<Python, String> {
    let out = Command::new(command)
        .args([
            "-c",
            "import sys; print('%d %d %d' % sys.version_info[:3]); print(sys.executable)",
        ])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => "not found".to_string(),
            _ => e.to_string(),
        })?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!("it fails ({}): {}", out.status, err.trim()));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    let version: Vec<u32> = lines
        .next()
        .unwrap_or("")
        .split(' ')
        .filter_map(|v| v.parse().ok())
        .collect();
    let [a, b, c] = version.as_slice() else {
        return Err(format!("it printed no version: {}", text.trim()));
    };
    Ok(Python {
        command: command.to_path_buf(),
        version: (*a, *b, *c),
        executable: lines.next().unwrap_or("").to_string(),
    })
}

/// The base interpreter: `MECHA10_PYTHON`, else `python3`, else `python`; 3.8 or newer.
fn find_python() -> anyhow::Result<Python> {
    let (candidates, from_env) = match std::env::var_os("MECHA10_PYTHON") {
        Some(p) => (vec![PathBuf::from(p)], true),
        None => (
            vec![PathBuf::from("python3"), PathBuf::from("python")],
            false,
        ),
    };
    let mut tried = Vec::new();
    for c in candidates {
        match probe(&c) {
            Ok(p) if (p.version.0, p.version.1) >= MIN_PYTHON => return Ok(p),
            Ok(p) => tried.push(format!(
                "{}: Python {} is too old",
                c.display(),
                p.version_text()
            )),
            Err(why) => tried.push(format!("{}: {why}", c.display())),
        }
    }
    let hint = if from_env {
        "MECHA10_PYTHON names the interpreter to use; point it at Python 3.8 or newer, or unset it to try python3 and python"
    } else {
        "install Python 3.8 or newer with its venv module (Debian/Ubuntu: apt-get install python3 python3-venv), or set MECHA10_PYTHON to an interpreter"
    };
    anyhow::bail!(
        "no Python 3.{}+ found ({})\n  = hint: {hint}",
        MIN_PYTHON.1,
        tried.join("; ")
    )
}

/// SHA-256 of the requirements file, or why it cannot be read.
fn requirements_hash(root: &Path) -> anyhow::Result<String> {
    let path = root.join(REQUIREMENTS);
    if !path.is_file() {
        anyhow::bail!(
            "{} does not exist\n  = hint: `mecha10 init` writes one naming onnx and onnxruntime; list the Python packages your AI nodes need in it, one per line",
            path.display()
        );
    }
    Ok(crate::models::sha256_file(&path)?.0)
}

fn recorded_hash(root: &Path) -> Option<String> {
    std::fs::read_to_string(root.join(VENV_DIR).join(MARKER))
        .ok()
        .map(|s| s.trim().to_string())
}

/// Whether the requirements file names `package` (a line starting with it).
fn requires(root: &Path, package: &str) -> bool {
    std::fs::read_to_string(root.join(REQUIREMENTS))
        .map(|text| {
            text.lines().any(|l| {
                let l = l.trim().to_ascii_lowercase();
                l.strip_prefix(package).is_some_and(|rest| {
                    rest.is_empty() || rest.starts_with(['=', '>', '<', '~', '!', '[', ' ', ';'])
                })
            })
        })
        .unwrap_or(false)
}

/// What the venv's onnxruntime is: its version and the shared libraries it ships.
#[derive(Debug)]
enum OnnxRuntime {
    Installed {
        version: String,
        libraries: Vec<String>,
    },
    Missing(String),
}

const ORT_PROBE: &str = r#"
import glob, os
try:
    import onnxruntime
except Exception as e:
    print("error %s: %s" % (type(e).__name__, e))
else:
    capi = os.path.join(os.path.dirname(onnxruntime.__file__), "capi")
    names = ["libonnxruntime.so*", "libonnxruntime*.dylib", "onnxruntime.dll"]
    print("version " + onnxruntime.__version__)
    for name in names:
        for path in sorted(glob.glob(os.path.join(capi, name))):
            print("lib " + path)
"#;

fn probe_onnxruntime(python: &Path) -> OnnxRuntime {
    let out = match Command::new(python)
        .args(["-c", ORT_PROBE])
        .stdin(Stdio::null())
        .output()
    {
        Ok(out) => out,
        Err(e) => return OnnxRuntime::Missing(e.to_string()),
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let mut version = None;
    let mut libraries = Vec::new();
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("version ") {
            version = Some(v.to_string());
        } else if let Some(l) = line.strip_prefix("lib ") {
            libraries.push(l.to_string());
        } else if let Some(e) = line.strip_prefix("error ") {
            return OnnxRuntime::Missing(e.to_string());
        }
    }
    match version {
        Some(version) => OnnxRuntime::Installed { version, libraries },
        None => OnnxRuntime::Missing(format!(
            "the probe printed nothing ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        )),
    }
}

fn describe_onnxruntime(ort: &OnnxRuntime) -> Vec<String> {
    match ort {
        OnnxRuntime::Installed { version, libraries } => {
            let mut lines = vec![format!("onnxruntime {version} is importable")];
            match libraries.as_slice() {
                [] => lines
                    .push("its libonnxruntime library was not found in onnxruntime/capi".into()),
                libs => lines.extend(libs.iter().map(|l| format!("library: {l}"))),
            }
            lines
        }
        OnnxRuntime::Missing(why) => vec![format!("onnxruntime is not importable ({why})")],
    }
}

pub(crate) fn run(args: SetupArgs) -> anyhow::Result<()> {
    let root = crate::project::load_project(args.project)?.root;
    if args.check_only {
        check(&root)
    } else {
        set_up(&root)
    }
}

fn check(root: &Path) -> anyhow::Result<()> {
    let mut problems = Vec::new();
    println!("Setup of {}:", root.display());
    // The base Python only makes the venv: without it a working venv is still set up.
    let base_found = match find_python() {
        Ok(p) => {
            println!(
                "  python:        {} (Python {}, {})",
                p.command.display(),
                p.version_text(),
                p.executable
            );
            true
        }
        Err(e) => {
            println!("  python:        {}", first_line(&e));
            false
        }
    };
    let venv = venv::python(root);
    let venv_ok = match probe(&venv) {
        Ok(p) => {
            println!(
                "  venv:          {} (Python {})",
                root.join(VENV_DIR).display(),
                p.version_text()
            );
            true
        }
        Err(_) if !root.join(VENV_DIR).exists() => {
            println!(
                "  venv:          {} does not exist",
                root.join(VENV_DIR).display()
            );
            problems.push("no .venv");
            false
        }
        Err(why) => {
            println!(
                "  venv:          {} is broken: {} {why}",
                root.join(VENV_DIR).display(),
                venv.display()
            );
            problems.push("a broken .venv");
            false
        }
    };
    if !venv_ok && !base_found {
        problems.insert(0, "no usable Python");
    }
    match requirements_hash(root) {
        Ok(hash) => match recorded_hash(root) {
            Some(recorded) if recorded == hash && venv_ok => {
                println!("  requirements:  {REQUIREMENTS} installed and current (sha256 {hash})")
            }
            Some(_) if venv_ok => {
                println!("  requirements:  {REQUIREMENTS} changed since it was installed");
                problems.push("requirements not current");
            }
            _ => {
                println!("  requirements:  {REQUIREMENTS} not installed by `mecha10 setup`");
                problems.push("requirements not installed");
            }
        },
        Err(e) => {
            println!("  requirements:  {}", first_line(&e));
            problems.push("no requirements.txt");
        }
    }
    if venv_ok {
        let ort = probe_onnxruntime(&venv);
        for line in describe_onnxruntime(&ort) {
            println!("  onnxruntime:   {line}");
        }
        if matches!(ort, OnnxRuntime::Missing(_)) && requires(root, "onnxruntime") {
            problems.push("onnxruntime not importable");
        }
    }
    if problems.is_empty() {
        println!("Set up.");
        Ok(())
    } else {
        anyhow::bail!(
            "setup is not done: {}\n  = hint: run `mecha10 setup`",
            problems.join(", ")
        )
    }
}

fn first_line(e: &anyhow::Error) -> String {
    format!("{e:#}").lines().next().unwrap_or("").to_string()
}

fn set_up(root: &Path) -> anyhow::Result<()> {
    let hash = requirements_hash(root)?;
    let venv_dir = root.join(VENV_DIR);
    let venv = venv::python(root);
    let existing = probe(&venv).ok();
    if let Some(p) = &existing {
        if recorded_hash(root).as_deref() == Some(hash.as_str()) {
            println!(
                "Nothing to do: {} (Python {}) already has {REQUIREMENTS} installed (unchanged, sha256 {hash}).",
                venv_dir.display(),
                p.version_text()
            );
            report_onnxruntime(root, &venv);
            return Ok(());
        }
    }
    let steps = if existing.is_some() { 2 } else { 3 };
    let mut step = 0;
    let mut next = |what: String| {
        step += 1;
        eprintln!("[{step}/{steps}] {what}");
    };
    let created = if let Some(p) = existing {
        next(format!(
            "Using the existing {} (Python {})",
            venv_dir.display(),
            p.version_text()
        ));
        false
    } else {
        next("Looking for Python 3.8+".into());
        let base = find_python()?;
        eprintln!(
            "      found {} (Python {})",
            base.command.display(),
            base.version_text()
        );
        next(format!(
            "Creating {} with `{} -m venv`",
            venv_dir.display(),
            base.command.display()
        ));
        create_venv(&base, &venv_dir)?;
        true
    };
    next(format!("Installing {REQUIREMENTS} with the venv's pip"));
    // Forget an earlier install first: if this one fails, the next run must try again.
    let _ = std::fs::remove_file(venv_dir.join(MARKER));
    pip_install(root, &venv)?;
    std::fs::write(venv_dir.join(MARKER), format!("{hash}\n"))
        .with_context(|| format!("cannot write {}", venv_dir.join(MARKER).display()))?;
    let python = probe(&venv).map_err(|why| {
        anyhow::anyhow!(
            "the new venv's python {} does not run: {why}",
            venv.display()
        )
    })?;
    println!(
        "Set up {}: {} venv with Python {}, {REQUIREMENTS} installed (sha256 {hash}).",
        root.display(),
        if created {
            "created the"
        } else {
            "updated the"
        },
        python.version_text()
    );
    println!("  venv:   {}", venv_dir.display());
    println!("  python: {}", venv.display());
    report_onnxruntime(root, &venv);
    Ok(())
}

fn report_onnxruntime(root: &Path, venv: &Path) {
    let ort = probe_onnxruntime(venv);
    if matches!(ort, OnnxRuntime::Missing(_)) && !requires(root, "onnxruntime") {
        println!("  onnxruntime: not installed ({REQUIREMENTS} does not name it)");
        return;
    }
    for line in describe_onnxruntime(&ort) {
        println!("  {line}");
    }
}

fn create_venv(base: &Python, venv_dir: &Path) -> anyhow::Result<()> {
    let out = Command::new(&base.command)
        .args(["-m", "venv", "--clear"])
        .arg(venv_dir)
        .stdin(Stdio::null())
        .output()
        .with_context(|| format!("cannot run {}", base.command.display()))?;
    if !out.status.success() {
        let output = String::from_utf8_lossy(&out.stdout).into_owned()
            + &String::from_utf8_lossy(&out.stderr);
        let hint = if output.contains("ensurepip") {
            "this Python lacks its venv/ensurepip module: on Debian/Ubuntu, apt-get install python3-venv"
        } else {
            "the output above is Python's own; fix what it names and run `mecha10 setup` again"
        };
        anyhow::bail!(
            "`{} -m venv {}` failed ({}):\n{}\n  = hint: {hint}",
            base.command.display(),
            venv_dir.display(),
            out.status,
            venv::output_tail(&output, 20)
        );
    }
    Ok(())
}

/// `python -m pip install -r requirements.txt`, its output streamed to stderr as it comes.
fn pip_install(root: &Path, venv: &Path) -> anyhow::Result<()> {
    let mut child = Command::new(venv)
        .args([
            "-m",
            "pip",
            "install",
            "--disable-pip-version-check",
            "-r",
            REQUIREMENTS,
        ])
        .current_dir(root)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot run {}", venv.display()))?;
    let (send, lines) = mpsc::channel::<String>();
    let readers: Vec<_> = [
        child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
        child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn std::io::Read + Send>),
    ]
    .into_iter()
    .flatten()
    .map(|stream| {
        let send = send.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stream).lines().map_while(Result::ok) {
                if send.send(line).is_err() {
                    break;
                }
            }
        })
    })
    .collect();
    drop(send);
    let mut output = String::new();
    for line in lines {
        eprintln!("      {line}");
        output.push_str(&line);
        output.push('\n');
    }
    for r in readers {
        let _ = r.join();
    }
    let status = child.wait().context("cannot wait for pip")?;
    if !status.success() {
        let hint = if output.contains("NewConnectionError")
            || output.contains("Connection refused")
            || output.contains("Temporary failure in name resolution")
        {
            "pip cannot reach the package index: check the network (and PIP_INDEX_URL), or run `pip install -r requirements.txt` where it can"
        } else if output.contains("No matching distribution")
            || output.contains("Could not find a version")
        {
            "pip cannot find a package of requirements.txt: check its name and version"
        } else {
            "pip's output above says why; fix it and run `mecha10 setup` again"
        };
        anyhow::bail!(
            "`pip install -r {REQUIREMENTS}` failed ({status}); pip said:\n{}\n  = hint: {hint}",
            venv::output_tail(&output, 15)
        );
    }
    Ok(())
}
