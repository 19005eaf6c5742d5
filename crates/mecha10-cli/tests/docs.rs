//! The docs tell the truth: the README `mecha10 init` writes has the spec's structure, its Rust
//! snippets are the code the tests compile, and what the guides quote (help texts, reports,
//! error messages, output lines) is what the binary prints.

mod support;

use std::path::{Path, PathBuf};

use support::{assert_success, mecha10, text, TestProject};

/// Every heading of the spec's README (the generated project's README), in its order.
const SPEC_HEADINGS: &[&str] = &[
    "# {{project_name}}",
    "## Table of Contents",
    "## Getting Started",
    "### Setup",
    "### Development",
    "### Building",
    "### Running",
    "## Project Structure",
    "## Configuration System",
    "### Lifecycle Configuration (`mecha10.json`)",
    "### Node Configuration Files",
    "### Node Configuration Pattern",
    "### Simulation Configuration",
    "## Behavior Trees",
    "### Quick Start",
    "### Behavior Tree Structure",
    "### Built-in Action Nodes",
    "#### WanderNode",
    "#### MoveNode",
    "#### TimerNode",
    "#### SensorCheckNode",
    "### Composition Nodes",
    "#### Sequence",
    "#### Selector",
    "#### Parallel",
    "### Modifying Behaviors",
    "### Creating Custom Behaviors",
    "## Behavior Executors",
    "### Configuration",
    "### Switching Behaviors",
    "### Creating Custom Executors",
    "## Working with Components",
    "### Nodes",
    "#### Adding Framework Nodes",
    "#### Creating Custom Nodes",
    "#### Modifying Nodes",
    "### Simulation Models",
    "#### Using Existing Models",
    "#### Customizing Models",
    "### Simulation Environments",
    "#### Using Existing Environments",
    "#### Customizing Environments",
    "### ML Models",
    "#### Using ML Models in Nodes",
    "#### Using Custom ML Models",
    "## Project Cleanup",
    "### Safe to Delete",
    "### About `src/main.rs`",
    "## Troubleshooting",
    "### Behavior not loading",
    "### Config not loading",
    "## Documentation",
    "### Framework Guides",
];

/// The spec's Table of Contents.
const SPEC_CONTENTS: &[&str] = &[
    "- [Getting Started](#getting-started)",
    "- [Project Structure](#project-structure)",
    "- [Configuration System](#configuration-system)",
    "- [Behavior Trees](#behavior-trees)",
    "- [Behavior Executors](#behavior-executors)",
    "- [Working with Components](#working-with-components)",
    "- [Project Cleanup](#project-cleanup)",
    "- [Troubleshooting](#troubleshooting)",
    "- [Documentation](#documentation)",
];

fn workspace_file(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(relative)
}

fn read_workspace_file(relative: &str) -> String {
    std::fs::read_to_string(workspace_file(relative))
        .unwrap_or_else(|e| panic!("reading {relative}: {e}"))
}

/// The markdown headings of `text`, outside fenced code blocks.
fn headings(text: &str) -> Vec<&str> {
    let mut in_fence = false;
    let mut found = Vec::new();
    for line in text.lines() {
        if line.starts_with("```") {
            in_fence = !in_fence;
        } else if !in_fence && line.starts_with('#') {
            found.push(line);
        }
    }
    found
}

/// The fenced blocks of `text` whose info string is `lang`, without their fences.
fn fenced_blocks<'a>(text: &'a str, lang: &str) -> Vec<&'a str> {
    let opening = format!("```{lang}\n");
    text.split(opening.as_str())
        .skip(1)
        .map(|b| b.split_once("\n```").map_or(b, |(inside, _)| inside))
        .collect()
}

/// The first ```text block after the heading line `heading` of the workspace file `file` that
/// starts with `starting`, with its final newline.
fn doc_block(file: &str, heading: &str, starting: &str) -> String {
    let doc = read_workspace_file(file);
    let section = doc
        .split_once(&format!("\n{heading}\n"))
        .map(|(_, rest)| rest)
        .unwrap_or_else(|| panic!("no `{heading}` in {file}"));
    let block = fenced_blocks(section, "text")
        .into_iter()
        .find(|b| b.starts_with(starting))
        .unwrap_or_else(|| panic!("no block starting {starting:?} under `{heading}` in {file}"));
    format!("{block}\n")
}

/// Code lines with their indentation, blank lines and comment-only lines left out: the README
/// indents the spec's snippets, which the compiled copies keep flush left.
fn code_lines(code: &str) -> Vec<&str> {
    code.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//") && !l.starts_with('#'))
        .collect()
}

/// Like [`code_lines`], keeping `#[...]` attributes (for Rust).
fn rust_lines(code: &str) -> Vec<&str> {
    code.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .collect()
}

fn contains_run(haystack: &[&str], needle: &[&str]) -> bool {
    needle.is_empty() || haystack.windows(needle.len()).any(|w| w == needle)
}

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn the_generated_readme_has_every_heading_of_the_spec_in_the_specs_order() {
    let project = TestProject::init("robot");
    let readme = project.read("README.md");
    assert!(!readme.contains("{{"), "a placeholder was left unfilled");
    let found = headings(&readme);
    let expected: Vec<String> = SPEC_HEADINGS
        .iter()
        .map(|h| h.replace("{{project_name}}", "robot"))
        .collect();
    // Every spec heading, in order; the README may add headings of its own between them.
    let mut next = expected.iter().peekable();
    for heading in &found {
        if next.peek().is_some_and(|h| h == heading) {
            next.next();
        }
    }
    let missing: Vec<&String> = next.collect();
    assert!(
        missing.is_empty(),
        "the README lacks (or has out of order) the spec's headings {missing:?}; it has:\n{}",
        found.join("\n")
    );
    // The top level is exactly the spec's, so its Table of Contents holds.
    let top: Vec<&str> = found
        .iter()
        .copied()
        .filter(|h| h.starts_with("## "))
        .collect();
    let spec_top: Vec<&str> = SPEC_HEADINGS
        .iter()
        .copied()
        .filter(|h| h.starts_with("## "))
        .collect();
    assert_eq!(top, spec_top);
    let contents = readme
        .split_once("## Table of Contents\n")
        .map(|(_, rest)| rest)
        .expect("a table of contents");
    let entries: Vec<&str> = contents
        .lines()
        .skip_while(|l| l.is_empty())
        .take_while(|l| l.starts_with("- "))
        .collect();
    assert_eq!(entries, SPEC_CONTENTS);
}

#[test]
fn the_readme_rust_snippets_are_the_code_the_tests_compile() {
    let readme = read_workspace_file("templates/project/README.md");
    let node =
        read_workspace_file("crates/mecha10-cli/tests/fixtures/my-custom-node/crate/src/lib.rs");
    let executor = read_workspace_file("crates/mecha10-behavior-runtime/tests/spec_api.rs");
    let compiled = [rust_lines(&node), rust_lines(&executor)];
    let snippets = fenced_blocks(&readme, "rust");
    assert_eq!(snippets.len(), 4, "the README's Rust blocks");
    for snippet in snippets {
        let lines = rust_lines(snippet);
        assert!(
            compiled.iter().any(|c| contains_run(c, &lines)),
            "this README snippet is not what tests/fixtures/my-custom-node or \
             mecha10-behavior-runtime's tests/spec_api.rs compile:\n{snippet}"
        );
    }
    // The whole custom node is the fixture, not a piece of it.
    assert!(readme.contains("#[node(name = \"my-custom-node\")]"));
    let fixture_manifest =
        read_workspace_file("crates/mecha10-cli/tests/fixtures/my-custom-node/crate/Cargo.toml");
    let manifest = fenced_blocks(&readme, "toml")
        .into_iter()
        .find(|b| b.contains("name = \"my-custom-node\""))
        .expect("the custom node's Cargo.toml in the README");
    assert_eq!(code_lines(manifest), code_lines(&fixture_manifest));
    let fixture_config =
        read_workspace_file("crates/mecha10-cli/tests/fixtures/my-custom-node/config.json");
    let config: serde_json::Value = serde_json::from_str(&fixture_config).expect("fixture json");
    let heredoc = readme
        .split_once("cat > configs/nodes/@local/my-custom-node/config.json <<EOF\n")
        .and_then(|(_, rest)| rest.split_once("\nEOF\n"))
        .map(|(json, _)| json)
        .expect("the README's config heredoc");
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(heredoc).expect("README config json"),
        config
    );
}

/// The subcommand words of a `Usage: mecha10 ...` line: up to the first `[` or `<`.
fn usage_words(usage: &str) -> Vec<&str> {
    usage
        .split_whitespace()
        .skip(2)
        .take_while(|w| !w.starts_with('[') && !w.starts_with('<'))
        .collect()
}

#[test]
fn the_guide_quotes_every_help_text_as_the_binary_prints_it() {
    let guide = read_workspace_file("docs/CLI_GUIDE.md");
    let dir = tempfile::tempdir().expect("temp dir");
    let mut checked = 0;
    for block in fenced_blocks(&guide, "text") {
        let first = block.lines().next().unwrap_or_default();
        if let Some(command) = first.strip_prefix("$ mecha10 ") {
            if !command.ends_with("--help") {
                continue;
            }
            // The whole output, as the block shows it.
            let args: Vec<&str> = command.split_whitespace().collect();
            let out = mecha10(dir.path()).args(&args).output().expect("run");
            assert_success(&out, first);
            let quoted = block.split_once('\n').map_or("", |(_, rest)| rest);
            assert_eq!(
                format!("{quoted}\n"),
                stdout(&out),
                "docs/CLI_GUIDE.md quotes `{first}`"
            );
            checked += 1;
        } else if first.starts_with("Usage: mecha10") {
            // From `Usage:` on, without the `--help`/`--version` lines every command has.
            let mut args = usage_words(first);
            args.push("--help");
            let out = mecha10(dir.path()).args(&args).output().expect("run");
            assert_success(&out, &args.join(" "));
            let help = support::quoted_help(&out);
            assert_eq!(
                format!("{block}\n"),
                help,
                "docs/CLI_GUIDE.md quotes `mecha10 {}`'s help",
                args.join(" ")
            );
            checked += 1;
        }
    }
    assert!(
        checked >= 19,
        "only {checked} help texts found in the guide"
    );
}

/// The report SIMULATION.md shows, and the command it says printed it.
fn simulation_guide_report() -> (serde_json::Value, Vec<String>) {
    let guide = read_workspace_file("docs/SIMULATION.md");
    let after = guide
        .split_once("The report:\n")
        .map(|(_, rest)| rest)
        .expect("`The report:` in SIMULATION.md");
    let json = fenced_blocks(after, "json")[0];
    let report = serde_json::from_str(json).expect("the guide's report is JSON");
    let command = after
        .split_once("(`mecha10 ")
        .and_then(|(_, rest)| rest.split_once('`'))
        .map(|(args, _)| args.split_whitespace().map(String::from).collect())
        .expect("the command under the report");
    (report, command)
}

/// `actual` has `quoted`'s shape: the same keys in every object, the same type of every
/// value, and the same value except where the wall clock decides it.
fn assert_same_report(quoted: &serde_json::Value, actual: &serde_json::Value, path: &str) {
    use serde_json::Value;
    match (quoted, actual) {
        (Value::Object(q), Value::Object(a)) => {
            let qk: Vec<&String> = q.keys().collect();
            let ak: Vec<&String> = a.keys().collect();
            assert_eq!(qk, ak, "the keys of {path}");
            for (k, v) in q {
                assert_same_report(v, &a[k], &format!("{path}.{k}"));
            }
        }
        (Value::Number(q), Value::Number(a)) => {
            if path.ends_with("wall_seconds") || path.ends_with("real_time_factor") {
                return;
            }
            if q.is_f64() || a.is_f64() {
                let (q, a) = (q.as_f64().unwrap_or(0.0), a.as_f64().unwrap_or(0.0));
                assert!(
                    (q - a).abs() <= 1e-6 * q.abs().max(1.0),
                    "{path}: {q} vs {a}"
                );
            } else {
                assert_eq!(q, a, "{path}");
            }
        }
        (q, a) => assert_eq!(q, a, "{path}"),
    }
}

#[test]
fn the_simulation_guide_report_is_what_sim_run_headless_prints() {
    let (quoted, command) = simulation_guide_report();
    assert_eq!(command[..2], ["sim", "run"], "{command:?}");
    let project = TestProject::init("robot");
    let args: Vec<&str> = command.iter().map(String::as_str).collect();
    let out = project.run(&args);
    assert_success(&out, "mecha10 sim run --headless");
    // Nothing but the report on stdout.
    let actual: serde_json::Value = serde_json::from_str(&stdout(&out))
        .unwrap_or_else(|e| panic!("stdout is not one JSON report ({e}):\n{}", text(&out)));
    assert_same_report(&quoted, &actual, "report");
}

#[test]
fn node_lines_have_one_space_after_the_node_prefix_as_the_docs_show() {
    let project = TestProject::init("robot");
    let out = project.run(&["dev", "--for", "3", "--headless"]);
    assert_success(&out, "mecha10 dev --for 3");
    let printed = stdout(&out);
    assert!(
        printed.lines().any(|l| l.starts_with("[listener] INFO ")),
        "{}",
        text(&out)
    );
    // `[speaker]  INFO`: a node's name in brackets, then two spaces.
    let two_spaces = |l: &str| {
        l.strip_prefix('[')
            .and_then(|rest| rest.split_once("]  "))
            .is_some_and(|(name, after)| {
                !name.is_empty()
                    && name
                        .chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
                    && after.starts_with(|c: char| c.is_ascii_uppercase())
            })
    };
    assert!(!printed.lines().any(two_spaces), "{printed}");
    for doc in [
        "templates/project/README.md",
        "docs/CLI_GUIDE.md",
        "docs/architecture/CONFIGURATION.md",
        "docs/SIMULATION.md",
        "docs/BEHAVIOR_TREES_GUIDE.md",
        "docs/AI_GUIDE.md",
        "docs/NODES.md",
    ] {
        let text = read_workspace_file(doc);
        let bad: Vec<&str> = text.lines().filter(|l| two_spaces(l)).collect();
        assert!(
            bad.is_empty(),
            "{doc} shows two spaces after `[node]`: {bad:?}"
        );
    }
}

#[test]
fn the_configuration_guide_quotes_our_endpoint_error_as_dev_prints_it() {
    let project = TestProject::init("robot");
    project.with_network(r#"{ "listen": ["tcp/0.0.0.0:74470"] }"#);
    let out = project.run(&["dev", "--for", "1"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let quoted = doc_block(
        "docs/architecture/CONFIGURATION.md",
        "## Several machines: `network`",
        "mecha10: mecha10.json:",
    );
    assert_eq!(stderr(&out), quoted);
}

#[test]
fn node_run_with_a_malformed_endpoint_variable_exits_78_with_the_guides_message() {
    let project = TestProject::init("robot");
    let out = project.run_env(
        &["node", "run", "@mecha10/speaker"],
        &[("MECHA10_ZENOH_CONNECT", "tcp/127.0.0.1")],
    );
    assert_eq!(out.status.code(), Some(78), "{}", text(&out));
    let message = stderr(&out);
    let guide = read_workspace_file("docs/architecture/CONFIGURATION.md");
    let flowed = guide.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        flowed.contains(message.trim()),
        "CONFIGURATION.md should quote:\n{message}"
    );
}
