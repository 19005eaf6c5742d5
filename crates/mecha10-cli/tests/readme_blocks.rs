//! Every command block of the README `mecha10 init` writes, run in order on a fresh project,
//! with the real `mecha10` first on `PATH` and the tests' shared `CARGO_BUILD_BUILD_DIR`.
//!
//! The walk keeps the directory the README leaves the user in (`cd`) and the variables it
//! exports. A block that shows a file is written as it shows when the text says to create or
//! edit that file ([`FILE_BLOCKS`]); the rest are illustrations, skipped with the reason. A
//! block the table does not know fails the test, so a new block gets a decision.
//!
//! What runs differently from the README, and why (each also printed as the walk meets it):
//!
//! | README command | what the test runs | why |
//! |---|---|---|
//! | `mecha10 setup` | the same, with `.venv` a link to the tests' shared venv (onnx, onnxruntime) and `PIP_NO_INDEX=1` | pip would reach PyPI; with the packages there it needs nothing from outside |
//! | `python3 -m venv .venv`, `.venv/bin/pip install ...` | skipped | the manual form of `mecha10 setup`; it would rewrite the shared venv and needs PyPI |
//! | `mecha10 dev [...]` | `mecha10 dev --for 4 [...]` | runs until Ctrl-C |
//! | `mecha10 run` | `mecha10 run --for 4` (`--debug` once the project has custom nodes) | runs until Ctrl-C; release builds the framework in release (~13 min) |
//! | `mecha10 build` | the same, `--debug` once the project has custom nodes | release compiles the framework in release (~13 min) |
//! | `mecha10 build --prepare` | skipped (its `--debug` line runs as written) | the release half is the ~13 min framework build |
//! | `mecha10 sim run` | `mecha10 sim run --duration 3` (live) | runs until Ctrl-C |
//! | `code configs/nodes/@mecha10/behavior-executor/config.json` | the edit its comment describes, `behavior_name` set in both sections, to `patrol_simple` | an editor; `new_behavior` is a placeholder for a tree the project has |
//! | `code <other file>` | skipped | an editor; the text describes no particular edit |
//! | `mecha10 topics pub /behavior/control ...` | as written, while `mecha10 dev --mode simulation` runs in the background; the executor must log the load, and the session stop cleanly on SIGINT | it talks to "the running executor" |
//! | `mecha10 models pull mobilenet-v2` / `yolov8n` | the same with `--url` of a server on 127.0.0.1 serving the tests' tiny ONNX classifier, and its `--sha256` | the catalog's hosts are outside; nothing the README runs afterwards starts these nodes, so a stand-in's shape does not matter |
//! | `wget .../model.onnx`, `wget .../labels.txt` | the tiny classifier and three labels written where wget saves them | placeholder URLs outside |
//! | `export OPENAI_API_KEY="sk-..."` | as written (the placeholder); no block sends a command on `/ai/command`, so llm-command calls no provider | an API key |
//! | `cargo build --release --features target-robot` | `cargo build --features target-robot` | release builds the framework in release |
//! | `./target/release/NAME ...` | `./target/debug/NAME ...`, `run --for 4` | the debug build above (its intermediate files in the tests' shared build directory); `run` runs until stopped |
//!
//! Besides the blocks, the walk checks that `mecha10 build` passes after "Adding Framework
//! Nodes" (the README says to run it), with a note naming each vision node's model and the
//! command that gets it, and that a command from a node's directory finds the project.

mod support;

use std::collections::HashMap;
use std::io::{BufRead as _, BufReader, Write as _};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use support::{shared_target_dir, text, TestProject};

/// The project's name, so its robot binary does not share a name with other tests' projects.
const NAME: &str = "readme-robot";

/// Seconds each `mecha10 dev` and `run` runs for.
const RUN_FOR: &str = "4";

/// The longest any one command may take: a first custom-node build compiles the framework.
const COMMAND_LIMIT: Duration = Duration::from_secs(30 * 60);

/// What the test does with a block that shows a file.
#[derive(Debug, Clone, Copy)]
enum FileBlock {
    /// Written to this file, as the block shows.
    Write(&'static str),
    /// Written to the file its first line (`# path`, `// path`) names.
    Named,
    /// Added at the end of this file ("in the same file").
    Append(&'static str),
    /// Part of `mecha10.json`: merged into it.
    MergeProject,
    /// The `[workspace]` lists of `Cargo.toml`: each entry it shows made present.
    Workspace,
    /// Lines of `Cargo.toml`'s `[dependencies]`: added to it.
    Dependencies,
    /// Fields that go "in the `dev` and `production` sections of the node's config, in place
    /// of `model`": of this config file.
    ModelFields(&'static str),
    /// An illustration, not an edit the text asks for.
    Skip(&'static str),
}

use FileBlock::*;

const EXECUTOR_CONFIG: &str = "configs/nodes/@mecha10/behavior-executor/config.json";

/// Every block that is not a shell block or quoted output, by its heading and its place under
/// it (0 for the first block after the heading, shell blocks counted too).
const FILE_BLOCKS: &[(&str, usize, FileBlock)] = &[
    (
        "### Lifecycle Configuration (`mecha10.json`)",
        0,
        Skip("the lifecycle section a new project's mecha10.json has"),
    ),
    (
        "### Node Configuration Pattern",
        0,
        Skip("the speaker's config as init writes it"),
    ),
    (
        "### Node Configuration Pattern",
        1,
        Skip("the executor's config as init writes it"),
    ),
    (
        "### Node Configuration Pattern",
        2,
        Skip("the shape of a topics table, with `...`"),
    ),
    (
        "### Simulation Configuration",
        0,
        Skip("configs/simulation/config.json as init writes it"),
    ),
    ("### Quick Start", 0, Write(EXECUTOR_CONFIG)),
    (
        "### Quick Start",
        1,
        Skip("\"a new project already has this\""),
    ),
    (
        "### Behavior Tree Structure",
        0,
        Skip("behaviors/idle_wander.json as init writes it"),
    ),
    (
        "### Behavior Tree Structure",
        1,
        Write("behaviors/explore.json"),
    ),
    ("#### WanderNode", 0, Skip("one node of a tree")),
    ("#### MoveNode", 0, Skip("one node of a tree")),
    ("#### TimerNode", 0, Skip("one node of a tree")),
    ("#### SensorCheckNode", 0, Skip("one node of a tree")),
    ("#### Sequence", 0, Skip("part of a tree")),
    ("#### Selector", 0, Skip("part of a tree")),
    ("#### Parallel", 0, Skip("part of a tree")),
    ("### Modifying Behaviors", 1, Write(EXECUTOR_CONFIG)),
    (
        "### Creating Custom Behaviors",
        1,
        Write("behaviors/my_behavior.json"),
    ),
    ("### Creating Custom Behaviors", 2, Write(EXECUTOR_CONFIG)),
    (
        "### Configuration",
        0,
        Skip("an example of the executor's config with every field"),
    ),
    ("### Creating Custom Executors", 1, Named),
    ("### Creating Custom Executors", 2, Named),
    ("### Creating Custom Executors", 4, Named),
    ("### Creating Custom Executors", 5, Named),
    (
        "### Creating Custom Executors",
        6,
        Append("nodes/my-behavior-executor/src/lib.rs"),
    ),
    ("### Creating Custom Executors", 7, Workspace),
    ("### Creating Custom Executors", 8, MergeProject),
    ("### Creating Custom Executors", 9, Named),
    ("### Creating Custom Executors", 10, Named),
    (
        "#### Creating Custom Nodes",
        3,
        Write("nodes/my-custom-node/Cargo.toml"),
    ),
    (
        "#### Creating Custom Nodes",
        4,
        Write("nodes/my-custom-node/src/lib.rs"),
    ),
    ("#### Creating Custom Nodes", 5, Workspace),
    ("#### Creating Custom Nodes", 6, MergeProject),
    ("#### Using Existing Models", 0, MergeProject),
    (
        "#### Customizing Models",
        1,
        Write("simulation/models/rover/model.json"),
    ),
    ("#### Customizing Models", 2, MergeProject),
    ("#### Using Existing Environments", 0, MergeProject),
    (
        "#### Customizing Environments",
        1,
        Write("simulation/environments/basic_arena/environment.json"),
    ),
    ("#### Customizing Environments", 2, MergeProject),
    (
        "#### Customizing Environments",
        5,
        Skip("a CI job's step, for a project whose environment has goals"),
    ),
    (
        "#### Using ML Models in Nodes",
        1,
        Write("configs/nodes/@mecha10/image-classifier/config.json"),
    ),
    (
        "#### Using ML Models in Nodes",
        3,
        Write("configs/nodes/@mecha10/object-detector/config.json"),
    ),
    (
        "#### Using ML Models in Nodes",
        5,
        Write("configs/nodes/@mecha10/llm-command/config.json"),
    ),
    (
        "#### Using Custom ML Models",
        1,
        ModelFields("configs/nodes/@mecha10/image-classifier/config.json"),
    ),
    ("### About `src/main.rs`", 0, Dependencies),
    (
        "### About `src/main.rs`",
        2,
        Skip("the robot's network section, for two machines"),
    ),
    (
        "### About `src/main.rs`",
        3,
        Skip("the laptop's network section, for two machines"),
    ),
];

/// One fenced block of the README.
#[derive(Debug)]
struct Block {
    /// The line of its opening fence, 1-based.
    line: usize,
    lang: String,
    body: Vec<String>,
    heading: String,
    /// Its place under `heading`.
    ordinal: usize,
}

impl Block {
    fn text(&self) -> String {
        self.body.iter().map(|l| format!("{l}\n")).collect()
    }

    fn is_shell(&self) -> bool {
        matches!(self.lang.as_str(), "bash" | "sh" | "shell")
    }
}

fn blocks(readme: &str) -> Vec<Block> {
    let mut found = Vec::new();
    let mut heading = String::new();
    let mut counts: HashMap<String, usize> = HashMap::new();
    let mut lines = readme.lines().enumerate();
    while let Some((i, line)) = lines.next() {
        if let Some(lang) = line.strip_prefix("```") {
            let body = lines
                .by_ref()
                .map(|(_, l)| l)
                .take_while(|l| !l.starts_with("```"))
                .map(str::to_string)
                .collect();
            let ordinal = counts.entry(heading.clone()).or_default();
            found.push(Block {
                line: i + 1,
                lang: lang.trim().to_string(),
                body,
                heading: heading.clone(),
                ordinal: *ordinal,
            });
            *ordinal += 1;
        } else if line.starts_with('#') {
            heading = line.to_string();
        }
    }
    found
}

/// One command of a shell block: its README line and its text (a heredoc with its lines).
fn commands(block: &Block) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut lines = block.body.iter().enumerate();
    while let Some((i, line)) = lines.next() {
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let mut command = trimmed.to_string();
        if let Some((_, tag)) = trimmed.split_once("<<") {
            let tag = tag.trim().trim_matches(['\'', '"']).to_string();
            for (_, l) in lines.by_ref() {
                command.push('\n');
                command.push_str(l);
                if l.trim() == tag {
                    break;
                }
            }
        }
        out.push((block.line + 1 + i, command));
    }
    out
}

/// A command without its trailing `# comment`.
fn without_comment(command: &str) -> &str {
    command.split_once(" #").map_or(command, |(c, _)| c).trim()
}

/// The tests' tiny ONNX classifier (three classes), the stand-in for every downloaded model.
fn tiny_model() -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/models/tiny-classifier.onnx"),
    )
    .expect("the tiny classifier fixture")
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Serves `body` to every GET on 127.0.0.1, for as long as the test runs; returns the base URL.
fn serve(body: Vec<u8>) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let url = format!("http://{}", listener.local_addr().expect("addr"));
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            let mut reader = BufReader::new(stream.try_clone().expect("clone"));
            let mut line = String::new();
            while reader.read_line(&mut line).is_ok_and(|n| n > 0) && line != "\r\n" {
                line.clear();
            }
            let head = format!(
                "HTTP/1.1 200 OK\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                body.len()
            );
            let _ = stream.write_all(head.as_bytes());
            let _ = stream.write_all(&body);
        }
    });
    url
}

/// What the walk does with one command.
/// The README's `cargo build`, as the walk runs it: cargo's JSON messages on stdout say which
/// files in the shared build directory are the project's (see `support::cargo_build`).
const CARGO_BUILD: &str = "cargo build --message-format=json-render-diagnostics";

enum Step {
    /// Run this shell text; the note says how it differs from the README's.
    Run(String, Option<String>),
    /// Run it while `mecha10 dev --mode simulation` runs.
    WithSession(String),
    /// Handled by the test itself, as the note says.
    Done(String),
    Skip(String),
}

/// The walk through the README: the project, where the user is, what they exported.
struct Walk {
    project: TestProject,
    cwd: PathBuf,
    env: Vec<(String, String)>,
    path: String,
    _bin: tempfile::TempDir,
    server: String,
    model_sha: String,
    journal: Vec<String>,
}

impl Walk {
    fn new() -> Walk {
        let project = TestProject::init(NAME);
        let bin = tempfile::tempdir().expect("temp dir");
        std::os::unix::fs::symlink(support::mecha10_bin(), bin.path().join("mecha10"))
            .expect("link mecha10");
        let path = format!(
            "{}:{}",
            bin.path().display(),
            std::env::var("PATH").unwrap_or_default()
        );
        let model = tiny_model();
        Walk {
            cwd: project.root.clone(),
            project,
            env: Vec::new(),
            path,
            _bin: bin,
            model_sha: sha256_hex(&model),
            server: serve(model),
            journal: Vec::new(),
        }
    }

    fn has_custom_nodes(&self) -> bool {
        std::fs::read_dir(self.project.path("nodes"))
            .map(|mut d| d.any(|e| e.is_ok_and(|e| e.path().join("Cargo.toml").is_file())))
            .unwrap_or(false)
    }

    fn shell(&self, command: &str) -> Command {
        let mut c = Command::new("bash");
        c.arg("-c")
            .arg(command)
            .current_dir(&self.cwd)
            .env("PATH", &self.path)
            .env_remove("CARGO_TARGET_DIR")
            .env("CARGO_BUILD_BUILD_DIR", shared_target_dir())
            .env("PIP_NO_INDEX", "1")
            .env_remove("MECHA10_ENVIRONMENT")
            .env_remove("OPENAI_API_KEY")
            .env_remove("RUST_LOG")
            .envs(self.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    }

    /// What the walk does with `command`.
    fn step(&mut self, command: &str) -> Step {
        let bare = without_comment(command);
        let words: Vec<&str> = bare.split_whitespace().collect();
        // `VAR=value mecha10 dev`: the command after the assignments.
        let at = words
            .iter()
            .position(|w| !w.contains('=') || w.starts_with('-'))
            .unwrap_or(words.len());
        let (program, args) = match words.get(at..) {
            Some([program, args @ ..]) => (*program, args),
            _ => ("", &[][..]),
        };
        let prefix = words[..at].join(" ");
        let with_prefix = |rest: String| match prefix.is_empty() {
            true => rest,
            false => format!("{prefix} {rest}"),
        };
        let debug = self.has_custom_nodes();
        match (program, args) {
            ("cd", [dir]) => {
                self.cwd = self.cwd.join(dir).canonicalize().expect("the directory cd enters");
                Step::Done(format!("now in {}", self.cwd.display()))
            }
            ("export", [assignment]) => {
                let (key, value) = assignment.split_once('=').expect("export K=V");
                self.env
                    .push((key.to_string(), value.trim_matches('"').to_string()));
                Step::Done(format!("{key} set for the commands that follow"))
            }
            ("mecha10", ["setup"]) => {
                let venv = support::shared_test_venv();
                let link = self.project.path(".venv");
                if !link.exists() {
                    std::os::unix::fs::symlink(&venv, &link).expect("link .venv");
                }
                Step::Run(
                    bare.to_string(),
                    Some(format!(
                        ".venv is the shared test venv ({}), pip offline (PIP_NO_INDEX=1)",
                        venv.display()
                    )),
                )
            }
            ("python3", ["-m", "venv", ..]) | (".venv/bin/pip", _) => Step::Skip(
                "the manual form of `mecha10 setup`: it would rewrite the shared venv, and pip needs PyPI".into(),
            ),
            ("mecha10", ["dev", rest @ ..]) if !rest.contains(&"--for") => {
                let rest = rest.join(" ");
                Step::Run(
                    with_prefix(format!("mecha10 dev --for {RUN_FOR} {rest}")),
                    Some(format!("--for {RUN_FOR}: dev runs until Ctrl-C")),
                )
            }
            ("mecha10", ["run"]) => Step::Run(
                format!(
                    "mecha10 run --for {RUN_FOR}{}",
                    if debug { " --debug" } else { "" }
                ),
                Some(format!(
                    "--for {RUN_FOR}{}",
                    if debug {
                        ", --debug: a release build compiles the framework in release"
                    } else {
                        ""
                    }
                )),
            ),
            ("mecha10", ["build", "--prepare"]) => Step::Skip(
                "the release half compiles the framework in release (~13 min); the `--debug` line runs".into(),
            ),
            ("mecha10", ["build"]) if debug => Step::Run(
                "mecha10 build --debug".into(),
                Some("--debug: a release build compiles the framework in release".into()),
            ),
            ("mecha10", ["sim", "run"]) => Step::Run(
                "mecha10 sim run --duration 3".into(),
                Some("--duration 3: a live sim run runs until Ctrl-C".into()),
            ),
            ("code", [file]) if *file == EXECUTOR_CONFIG => {
                let config = self.project.read(EXECUTOR_CONFIG);
                let mut value = jsonc(&config, EXECUTOR_CONFIG);
                for section in ["dev", "production"] {
                    value[section]["behavior_name"] = serde_json::json!("patrol_simple");
                }
                self.project.write(
                    EXECUTOR_CONFIG,
                    &serde_json::to_string_pretty(&value).expect("json"),
                );
                Step::Done(
                    "the edit the comment describes: behavior_name `patrol_simple` (for the placeholder `new_behavior`) in both sections".into(),
                )
            }
            ("code", _) => Step::Skip("an editor; the text describes no particular edit".into()),
            ("mecha10", ["topics", "pub", "/behavior/control", ..]) => {
                Step::WithSession(bare.to_string())
            }
            ("mecha10", ["models", "pull", name]) => Step::Run(
                format!(
                    "{bare} --url {}/{name}.onnx --sha256 {}",
                    self.server, self.model_sha
                ),
                Some(format!(
                    "--url: a server on 127.0.0.1 serving the tests' tiny classifier as {name}"
                )),
            ),
            ("wget", [url]) => {
                let file = url.rsplit('/').next().expect("a file name");
                let bytes = match file.ends_with(".onnx") {
                    true => tiny_model(),
                    false => b"red\ngreen\nblue\n".to_vec(),
                };
                std::fs::write(self.cwd.join(file), bytes).expect("write the download");
                Step::Done(format!(
                    "{file} written by the test (the tiny classifier, or its three labels): the URL is a placeholder outside"
                ))
            }
            ("cargo", ["build", "--release", rest @ ..]) => Step::Run(
                format!("{CARGO_BUILD} {}", rest.join(" ")),
                Some(
                    "debug: a release build compiles the framework in release; its files are \
                     recorded for `mecha10 clean` as a node host's are"
                        .into(),
                ),
            ),
            (binary, [sub, ..]) if binary == format!("./target/release/{NAME}") => {
                let built = self.cwd.join("target/debug").join(NAME);
                let bound = if *sub == "run" {
                    format!(" --for {RUN_FOR}")
                } else {
                    String::new()
                };
                Step::Run(
                    format!("{} {sub}{bound}", built.display()),
                    Some("the debug build, in the shared target directory".into()),
                )
            }
            _ => Step::Run(command.to_string(), None),
        }
    }

    fn run_block(&mut self, block: &Block) {
        for (line, command) in commands(block) {
            let step = self.step(&command);
            let shown = command.lines().next().unwrap_or_default().to_string();
            match step {
                Step::Skip(why) => self.note(line, &shown, &format!("skipped: {why}")),
                Step::Done(what) => self.note(line, &shown, &format!("done by the test: {what}")),
                Step::Run(text, note) => {
                    let started = std::time::SystemTime::now();
                    let out = self.run(line, &text);
                    self.check(line, &text, &out);
                    if text.starts_with(CARGO_BUILD) {
                        mecha10_runtime::build_owners::record_build(
                            &shared_target_dir(),
                            &self.project.root,
                            &out.stdout,
                            started,
                        )
                        .expect("record the project's files in the shared build directory");
                    }
                    let said = match note {
                        Some(note) => format!("ran `{}` ({note})", first_line(&text)),
                        None => "ran as written".into(),
                    };
                    self.note(line, &shown, &said);
                }
                Step::WithSession(text) => {
                    self.with_session(line, &text);
                    self.note(
                        line,
                        &shown,
                        "ran as written, while `mecha10 dev --mode simulation` ran in the background",
                    );
                }
            }
        }
    }

    fn note(&mut self, line: usize, command: &str, what: &str) {
        let entry = format!("README.md:{line}: `{command}`: {what}");
        eprintln!("{entry}");
        self.journal.push(entry);
    }

    fn run(&self, line: usize, command: &str) -> Output {
        let started = Instant::now();
        let mut child = self
            .shell(command)
            .spawn()
            .unwrap_or_else(|e| panic!("README.md:{line}: cannot start bash: {e}"));
        let readers = [
            read_all(child.stdout.take().expect("stdout")),
            read_all(child.stderr.take().expect("stderr")),
        ];
        let status = loop {
            if let Some(status) = child.try_wait().expect("wait") {
                break status;
            }
            if started.elapsed() > COMMAND_LIMIT {
                let _ = child.kill();
                panic!(
                    "README.md:{line}: `{command}` ran past {COMMAND_LIMIT:?}; killed it (in {})",
                    self.cwd.display()
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        let [stdout, stderr] = readers.map(|r| r.join().expect("reader"));
        eprintln!(
            "README.md:{line}: `{}` took {:.1} s",
            first_line(command),
            started.elapsed().as_secs_f64()
        );
        Output {
            status,
            stdout,
            stderr,
        }
    }

    /// Fails the test, naming the README line, unless `out` succeeded; `mecha10 dev` and
    /// `run` must also have started every node of their mode.
    fn check(&self, line: usize, command: &str, out: &Output) {
        assert!(
            out.status.success(),
            "README.md:{line}: `{command}` failed ({}) in {}:\n{}",
            out.status,
            self.cwd.display(),
            text(out)
        );
        let everything = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        for bad in ["panicked", "not restarting it", "gave up"] {
            assert!(
                !everything.contains(bad),
                "README.md:{line}: `{command}` said {bad:?}:\n{}",
                text(out)
            );
        }
        let bare = without_comment(command);
        if bare.contains("mecha10 dev") || bare.contains("mecha10 run") {
            assert!(
                everything.contains("[mecha10] started "),
                "README.md:{line}: `{command}` started no node:\n{}",
                text(out)
            );
        }
    }

    /// `command` while `mecha10 dev --mode simulation` runs: the executor must log what the
    /// command told it, and the session must stop cleanly on SIGINT.
    fn with_session(&self, line: usize, command: &str) {
        let log = self.project.path("logs/behavior-executor.log");
        let _ = std::fs::remove_file(&log);
        let session = self
            .shell("exec mecha10 dev --mode simulation --headless")
            .spawn()
            .expect("start mecha10 dev");
        let log_has = |needle: &str| {
            std::fs::read_to_string(&log)
                .unwrap_or_default()
                .contains(needle)
        };
        support::until(
            "the executor to tick (behavior-executor.log)",
            Duration::from_secs(120),
            || log_has("ticks"),
        );
        let out = self.run(line, command);
        let stop = || {
            // SAFETY: signalling the session this test started.
            unsafe { libc::kill(session.id() as i32, libc::SIGINT) };
        };
        if !out.status.success() {
            stop();
        }
        self.check(line, command, &out);
        let heard = Instant::now();
        while !log_has("control: load `patrol_simple`") && heard.elapsed() < Duration::from_secs(10)
        {
            std::thread::sleep(Duration::from_millis(50));
        }
        stop();
        let ended = session.wait_with_output().expect("wait for mecha10 dev");
        assert!(
            log_has("control: load `patrol_simple`"),
            "README.md:{line}: the executor did not log the load:\n{}\n{}",
            std::fs::read_to_string(&log).unwrap_or_default(),
            text(&ended)
        );
        assert!(
            ended.status.success(),
            "README.md:{line}: `mecha10 dev --mode simulation` did not stop cleanly on SIGINT:\n{}",
            text(&ended)
        );
    }

    fn file_block(&mut self, block: &Block, what: FileBlock) {
        let body = block.text();
        let done = match what {
            Skip(why) => format!("skipped: {why}"),
            Write(file) => {
                self.project.write(file, &body);
                format!("written to {file}")
            }
            Named => {
                let first = block.body.first().map(String::as_str).unwrap_or_default();
                let file = first
                    .strip_prefix("# ")
                    .or_else(|| first.strip_prefix("// "))
                    .unwrap_or_else(|| panic!("README.md:{}: no `# path` first line", block.line));
                self.project.write(file, &body);
                format!("written to {file}")
            }
            Append(file) => {
                let before = self.project.read(file);
                self.project.write(file, &format!("{before}{body}"));
                format!("added to the end of {file}")
            }
            MergeProject => {
                let mut project = jsonc(&self.project.read("mecha10.json"), "mecha10.json");
                merge(
                    &mut project,
                    jsonc(&body, &format!("README.md:{}", block.line)),
                );
                self.project.write(
                    "mecha10.json",
                    &serde_json::to_string_pretty(&project).expect("json"),
                );
                "merged into mecha10.json".into()
            }
            Workspace => {
                let shown: toml_edit::DocumentMut = body
                    .parse()
                    .unwrap_or_else(|e| panic!("README.md:{}: {e}", block.line));
                let mut cargo = self.project.read("Cargo.toml");
                for list in ["members", "default-members"] {
                    for entry in shown["workspace"]
                        .get(list)
                        .and_then(|l| l.as_array())
                        .into_iter()
                        .flat_map(|a| a.iter())
                    {
                        let entry = entry.as_str().expect("a path");
                        cargo = with_workspace_entry(&cargo, list, entry);
                    }
                }
                self.project.write("Cargo.toml", &cargo);
                "its entries made present in Cargo.toml's [workspace]".into()
            }
            Dependencies => {
                let cargo = self.project.read("Cargo.toml");
                let mut added = cargo.clone();
                for dependency in block.body.iter().skip(1) {
                    let name = dependency.split('=').next().unwrap_or_default().trim();
                    let present = cargo
                        .lines()
                        .any(|l| l.split('=').next().is_some_and(|k| k.trim() == name));
                    if !present {
                        added = added.replacen(
                            "[dependencies]\n",
                            &format!("[dependencies]\n{dependency}\n"),
                            1,
                        );
                    }
                }
                self.project.write("Cargo.toml", &added);
                "the lines Cargo.toml's [dependencies] lacked added to it".into()
            }
            ModelFields(file) => {
                let fields = jsonc(&body, &format!("README.md:{}", block.line));
                let mut config = jsonc(&self.project.read(file), file);
                for section in ["dev", "production"] {
                    let section = config[section].as_object_mut().expect("a section");
                    section.remove("model");
                    for (k, v) in fields.as_object().expect("fields") {
                        section.insert(k.clone(), v.clone());
                    }
                }
                self.project
                    .write(file, &serde_json::to_string_pretty(&config).expect("json"));
                format!("its fields put in both sections of {file}, in place of `model`")
            }
        };
        let first = block.body.first().cloned().unwrap_or_default();
        self.note(block.line, &first, &done);
    }
}

fn first_line(text: &str) -> &str {
    text.lines().next().unwrap_or_default()
}

fn read_all(mut stream: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        let _ = stream.read_to_end(&mut bytes);
        bytes
    })
}

/// A JSON file as the project's reader takes it (comments and trailing commas allowed).
fn jsonc(text: &str, name: &str) -> serde_json::Value {
    mecha10_jsonc::Document::parse(name, text)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .value()
        .clone()
}

/// `patch` laid over `base`: objects merged key by key, a list's entries added where missing,
/// anything else replaced.
fn merge(base: &mut serde_json::Value, patch: serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(base), serde_json::Value::Object(patch)) => {
            for (key, value) in patch {
                merge(base.entry(key).or_insert(serde_json::Value::Null), value);
            }
        }
        (serde_json::Value::Array(base), serde_json::Value::Array(patch)) => {
            for entry in patch {
                if !base.contains(&entry) {
                    base.push(entry);
                }
            }
        }
        (base, patch) => *base = patch,
    }
}

/// `cargo` with `entry` in the `[workspace]` list `list` (`members = [...]`, on one line).
fn with_workspace_entry(cargo: &str, list: &str, entry: &str) -> String {
    let quoted = format!("\"{entry}\"");
    cargo
        .lines()
        .map(|line| {
            let Some(items) = line.strip_prefix(&format!("{list} = [")) else {
                return format!("{line}\n");
            };
            let items = items.trim_end().trim_end_matches(']').trim();
            if items.split(',').any(|i| i.trim() == quoted) {
                return format!("{line}\n");
            }
            match items.is_empty() {
                true => format!("{list} = [{quoted}]\n"),
                false => format!("{list} = [{items}, {quoted}]\n"),
            }
        })
        .collect()
}

#[test]
fn every_command_block_of_the_generated_readme_runs_in_order_on_a_fresh_project() {
    let started = Instant::now();
    let mut walk = Walk::new();
    let readme = walk.project.read("README.md");
    let found = blocks(&readme);
    let mut used = vec![false; FILE_BLOCKS.len()];
    for block in &found {
        if block.is_shell() {
            walk.run_block(block);
            if block.heading == "#### Adding Framework Nodes" {
                build_stays_green(&mut walk, block);
            }
            continue;
        }
        if block.lang == "text" {
            continue;
        }
        let decision = FILE_BLOCKS
            .iter()
            .position(|(heading, n, _)| *heading == block.heading && *n == block.ordinal)
            .unwrap_or_else(|| {
                panic!(
                    "README.md:{}: a ```{} block (block {} under `{}`) that FILE_BLOCKS has no decision for:\n{}",
                    block.line,
                    block.lang,
                    block.ordinal,
                    block.heading,
                    block.text()
                )
            });
        used[decision] = true;
        walk.file_block(block, FILE_BLOCKS[decision].2);
    }
    let stale: Vec<_> = FILE_BLOCKS
        .iter()
        .zip(&used)
        .filter(|(_, used)| !**used)
        .map(|(entry, _)| entry)
        .collect();
    assert!(
        stale.is_empty(),
        "FILE_BLOCKS names blocks the README no longer has (or that are shell blocks): {stale:?}"
    );

    // The README says `mecha10 new node` works anywhere below the root, and so do the others.
    let below = walk.project.path("nodes/my-custom-node");
    let logs = support::mecha10(&below)
        .args(["logs", "my-custom-node"])
        .output()
        .expect("mecha10 logs");
    support::assert_success(
        &logs,
        "mecha10 logs my-custom-node from nodes/my-custom-node",
    );
    eprintln!(
        "the README's {} blocks took {:.0} s:\n{}",
        found.len(),
        started.elapsed().as_secs_f64(),
        walk.journal.join("\n")
    );
}

/// After "Adding Framework Nodes", `mecha10 build` (as the README says to run) passes, and
/// names each vision node's model and the command that gets it.
fn build_stays_green(walk: &mut Walk, block: &Block) {
    let line = block.line + block.body.len() + 2;
    let command = match walk.has_custom_nodes() {
        true => "mecha10 build --debug",
        false => "mecha10 build",
    };
    let out = walk.run(line, command);
    walk.check(line, command, &out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    for (node, model) in [
        ("image-classifier", "mobilenet-v2"),
        ("object-detector", "yolov8n"),
    ] {
        for needle in [
            format!(
                "@mecha10/{node} is in no mode and waits for its model: models/{model}/model.onnx"
            ),
            format!("`mecha10 models pull {model}`"),
        ] {
            assert!(
                stderr.contains(&needle),
                "README.md:{line}: `{command}` after the adds does not say {needle:?}:\n{}",
                text(&out)
            );
        }
    }
    walk.note(
        line,
        command,
        "ran after the adds (\"Run `mecha10 build` afterwards\"): green, naming the vision models",
    );
}
