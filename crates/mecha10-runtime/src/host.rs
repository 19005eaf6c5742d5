//! The node host: one generated binary that runs any of the project's custom nodes.
//!
//! A custom node is a library crate (the README's `nodes/my-custom-node` has only a
//! `src/lib.rs`), so something must turn it into a process. `mecha10 dev` writes a small crate
//! under `target/mecha10/node-host/` that depends on every custom node crate and on the
//! framework, and whose `main` links them (`mecha10_project::link_source`) and runs the nodes
//! they register (see `mecha10-macros`), then builds it with cargo into the shared build
//! cache (`build_cache`). The node host is started once per custom node, with the node's name
//! as its argument.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use std::time::Instant;

use crate::build_cache;
use crate::error::{Error, Result};
use crate::project::Project;
use mecha10_project::{
    action_crates, actions_source, layout, link_source, ActionCrate, CustomNode, NodeCrate,
    LINKED_CRATES, REGISTER_PROJECT_ACTIONS,
};

/// The framework crates a generated project may depend on by version; each is patched to the
/// framework's own source so that `mecha10-core = "0.1"` means this checkout.
pub const FRAMEWORK_CRATES: &[&str] = &[
    "mecha10-behavior-runtime",
    "mecha10-build",
    "mecha10-core",
    "mecha10-jsonc",
    "mecha10-macros",
    "mecha10-messaging",
    "mecha10-nodes",
    "mecha10-project",
    "mecha10-runtime",
    "mecha10-sim",
];

/// The environment variable that points at the framework's source checkout.
pub const FRAMEWORK_PATH_VAR: &str = "MECHA10_FRAMEWORK_PATH";

/// Where the framework's source is: `MECHA10_FRAMEWORK_PATH`, else the checkout this binary
/// was built from.
pub fn framework_root() -> PathBuf {
    if let Some(p) = std::env::var_os(FRAMEWORK_PATH_VAR) {
        return PathBuf::from(p);
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// The `[patch.crates-io]` table that points the framework crates at `framework`.
pub fn patch_table(framework: &Path) -> String {
    let mut out = String::from("[patch.crates-io]\n");
    for name in FRAMEWORK_CRATES {
        let _ = writeln!(
            out,
            "{name} = {{ path = {} }}",
            toml_string(&framework.join("crates").join(name))
        );
    }
    out
}

fn toml_string(path: &Path) -> String {
    format!("{:?}", path.display().to_string())
}

/// The features of `mecha10-runtime` the node host asks for: those of this binary's own
/// framework that change what a node does, so a custom node that uses the framework's vision
/// code runs `"backend": "auto"` on the engine the framework's nodes use. `tract` when this
/// binary has the vision nodes' tract backend.
fn runtime_features() -> &'static [&'static str] {
    if mecha10_nodes::vision::BackendKind::Tract.is_built() {
        &["tract"]
    } else {
        &[]
    }
}

fn manifest(
    framework: &Path,
    package: &str,
    features: &[&str],
    crates: &[NodeCrate],
    actions: &[ActionCrate],
) -> String {
    let mut out = String::from(
        "# Written by `mecha10 dev`: the binary that runs this project's custom nodes.\n\
         # Do not edit; it is rewritten on every build.\n",
    );
    let _ = write!(
        out,
        "[package]\nname = \"{package}\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\
         publish = false\n\n[dependencies]\n"
    );
    let features = match features {
        [] => String::new(),
        some => {
            let quoted: Vec<String> = some.iter().map(|f| format!("{f:?}")).collect();
            format!(", features = [{}]", quoted.join(", "))
        }
    };
    let _ = writeln!(
        out,
        "mecha10-runtime = {{ path = {}{features} }}",
        toml_string(&framework.join("crates/mecha10-runtime"))
    );
    let _ = writeln!(
        out,
        "mecha10-core = {{ path = {} }}",
        toml_string(&framework.join("crates/mecha10-core"))
    );
    // With its default features, as a node crate's `mecha10-messaging = "0.1"` asks for it:
    // the framework itself turns them off, and a feature set that changed with the first node
    // crate that names the bus would compile the framework again for it.
    let _ = writeln!(
        out,
        "mecha10-messaging = {{ path = {} }}",
        toml_string(&framework.join("crates/mecha10-messaging"))
    );
    // The generated `register_project_actions` names the registry's type.
    let _ = writeln!(
        out,
        "mecha10-behavior-runtime = {{ path = {} }}",
        toml_string(&framework.join("crates/mecha10-behavior-runtime"))
    );
    for (package, dir) in linked_packages(crates, actions) {
        let _ = writeln!(out, "{package} = {{ path = {} }}", toml_string(dir));
    }
    // The project's crate builds its robot binary with `mecha10-build` as a build dependency.
    // Build dependencies unify features on the host's side (serde_json's `std`, which the
    // proc macros below zenoh then see), so the node host takes it too: otherwise the robot
    // binary's graph differs from this one from zenoh's macros up, and cargo compiles the
    // framework a second time for it in the shared build directory.
    let _ = write!(
        out,
        "\n[build-dependencies]\nmecha10-build = {{ path = {} }}\n",
        toml_string(&framework.join("crates/mecha10-build"))
    );
    out.push_str("\n[workspace]\n\n");
    out.push_str(&patch_table(framework));
    out.push_str(&profiles(framework, crates, actions));
    out
}

/// Each package the node host depends on, once: the custom nodes' crates, then the crates
/// that register actions and are not among them.
fn linked_packages<'a>(
    crates: &'a [NodeCrate],
    actions: &'a [ActionCrate],
) -> Vec<(&'a str, &'a Path)> {
    let mut out: Vec<(&str, &Path)> = crates
        .iter()
        .map(|c| (c.package.as_str(), c.dir.as_path()))
        .collect();
    for a in actions {
        if !out.iter().any(|(package, _)| *package == a.package) {
            out.push((a.package.as_str(), a.dir.as_path()));
        }
    }
    out
}

/// The framework workspace's `[profile]` tables, as TOML: what a generated project's
/// `Cargo.toml` carries so that its builds compile the framework as the node host does, and
/// find the node host's artifacts in the shared build directory.
pub fn profile_tables(framework: &Path) -> String {
    render_profiles(framework_profiles(framework))
}

fn framework_profiles(framework: &Path) -> toml::Table {
    std::fs::read_to_string(framework.join("Cargo.toml"))
        .ok()
        .and_then(|text| text.parse::<toml::Table>().ok())
        .and_then(|mut t| t.remove("profile"))
        .and_then(|p| p.as_table().cloned())
        .unwrap_or_default()
}

fn render_profiles(profile: toml::Table) -> String {
    let mut root = toml::Table::new();
    root.insert("profile".into(), toml::Value::Table(profile));
    format!("\n{root}")
}

/// The framework workspace's `[profile]` tables (so its crates are compiled as the framework
/// compiles them, e.g. without debug info for dependencies), plus line tables for the custom
/// node crates, whose backtraces a developer reads (as the project's own `[profile.dev]`
/// gives them to its workspace members, so the two builds' units are the same).
fn profiles(framework: &Path, crates: &[NodeCrate], actions: &[ActionCrate]) -> String {
    let mut profile = framework_profiles(framework);
    let dev = profile
        .entry("dev")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let Some(dev) = dev.as_table_mut() {
        let packages = dev
            .entry("package")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let Some(packages) = packages.as_table_mut() {
            for (package, _) in linked_packages(crates, actions) {
                let mut line_tables = toml::Table::new();
                line_tables.insert("debug".into(), toml::Value::Integer(1));
                packages.insert(package.to_owned(), toml::Value::Table(line_tables));
            }
        }
    }
    render_profiles(profile)
}

/// The node host's build script: nothing to do; it exists so that its build dependency (see
/// `manifest`) is part of the graph.
const BUILD_RS: &str =
    "// Written by `mecha10 dev`; do not edit. The build dependency on mecha10-build\n\
                        // makes this graph the robot binary's, so the two share compiled crates.\n\
                        fn main() {}\n";

fn main_rs(crates: &[NodeCrate], actions: &[ActionCrate]) -> String {
    let libs: Vec<&str> = crates.iter().map(|c| c.lib_name.as_str()).collect();
    let mut out = String::from("// Written by `mecha10 dev`; do not edit.\n");
    out.push_str(&link_source(&libs));
    out.push_str(&actions_source(
        actions,
        "::mecha10_behavior_runtime::NodeRegistry",
    ));
    let _ = write!(
        out,
        "\nfn main() -> std::process::ExitCode {{\n    \
         let args: Vec<String> = std::env::args().skip(1).collect();\n    \
         mecha10_runtime::node_host_main({LINKED_CRATES}, {REGISTER_PROJECT_ACTIONS}, &args)\n}}\n"
    );
    out
}

/// Writes and builds the node host for `nodes`; returns the binary's path. cargo's own
/// progress shows while it runs; a line before says where, and warns when the framework is not
/// compiled there yet (see [`prepare_framework`]).
pub fn build_node_host(project: &Project, nodes: &[&CustomNode], release: bool) -> Result<PathBuf> {
    let crates: Vec<NodeCrate> = nodes
        .iter()
        .map(|n| NodeCrate::read(&project.root, n).map_err(Error::from))
        .collect::<Result<_>>()?;
    let actions = action_crates(&project.root, &project.enabled_custom_nodes())?;
    let build = build_cache::build_dir(&project.root);
    let target = build_cache::target_dir(&project.root);
    let dir = project.root.join(layout::node_host_dir());
    let package = build_cache::host_package(&project.config.name, &project.root);
    let names: Vec<&str> = crates.iter().map(|c| c.node.as_str()).collect();
    let with_actions = match actions.as_slice() {
        [] => String::new(),
        some => {
            let packages: Vec<&str> = some.iter().map(|a| a.package.as_str()).collect();
            format!(" and the behavior actions of {}", packages.join(", "))
        }
    };
    eprintln!(
        "mecha10: building {} custom node(s) ({}){with_actions} in {}",
        crates.len(),
        names.join(", "),
        build.display()
    );
    if !build_cache::is_prepared(&build, release) {
        eprintln!(
            "mecha10: the framework is not compiled there yet; this first build compiles it \
             too, which takes minutes on a small machine (`mecha10 build --prepare` does it once \
             for all your projects)"
        );
    }
    let started = Instant::now();
    let binary = cargo_build(
        Some(&project.root),
        &dir,
        &package,
        &crates,
        &actions,
        &build,
        &target,
        release,
    )?;
    eprintln!(
        "mecha10: custom node(s) built in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(binary)
}

/// Compiles the framework's part of every node host (zenoh, the runtime, the framework
/// nodes) into the shared build directory, for the debug profile (`mecha10 dev`) or the
/// release one (`mecha10 build`), so that a project's first custom-node build compiles only
/// its own crates. `root` is the project directory, or any directory outside a project.
/// Returns the build directory.
pub fn prepare_framework(root: &Path, release: bool) -> Result<PathBuf> {
    let build = build_cache::build_dir(root);
    let dir = build.join("mecha10-prepare");
    eprintln!(
        "mecha10: compiling the framework for {} builds in {}",
        if release { "release" } else { "debug" },
        build.display()
    );
    let started = Instant::now();
    cargo_build(
        None,
        &dir,
        "mecha10-node-host-prepare",
        &[],
        &[],
        &build,
        &build,
        release,
    )?;
    eprintln!(
        "mecha10: framework compiled in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(build)
}

/// Writes the node host crate for `crates` in `dir` and builds it, its intermediate files in
/// the build directory `build` and its binary in `target`. The files of the project at
/// `owner` are recorded as its own, for `mecha10 clean`.
#[allow(clippy::too_many_arguments)]
fn cargo_build(
    owner: Option<&Path>,
    dir: &Path,
    package: &str,
    crates: &[NodeCrate],
    actions: &[ActionCrate],
    build: &Path,
    target: &Path,
    release: bool,
) -> Result<PathBuf> {
    let framework = framework_root();
    std::fs::create_dir_all(dir.join("src"))
        .map_err(Error::io(format!("creating {}", dir.display())))?;
    write_if_changed(
        &dir.join("Cargo.toml"),
        &manifest(&framework, package, runtime_features(), crates, actions),
    )?;
    write_if_changed(&dir.join("src/main.rs"), &main_rs(crates, actions))?;
    write_if_changed(&dir.join("build.rs"), BUILD_RS)?;
    let lock = dir.join("Cargo.lock");
    if !lock.exists() {
        // Start from the framework's own resolution: every node host then asks for the same
        // versions with the same features, and a shared target directory reuses what the
        // framework already compiled instead of building newer versions of everything.
        let _ = std::fs::copy(framework.join("Cargo.lock"), &lock);
    }
    let mut cargo = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    cargo
        .arg("build")
        .arg("--manifest-path")
        .arg(dir.join("Cargo.toml"))
        .env("CARGO_BUILD_BUILD_DIR", build)
        .env("CARGO_TARGET_DIR", target);
    if release {
        cargo.arg("--release");
    }
    // cargo's JSON messages on stdout say which compiled files are the project's own (see
    // `build_owners`); it still renders its diagnostics and progress on stderr, as usual.
    cargo
        .arg("--message-format=json-render-diagnostics")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::inherit());
    let started = std::time::SystemTime::now();
    let output = cargo
        .output()
        .map_err(|e| Error::Build(format!("cannot run cargo: {e}")))?;
    let status = output.status;
    if let Some(root) = owner {
        if let Err(e) = crate::build_owners::record_build(build, root, &output.stdout, started) {
            eprintln!(
                "mecha10: warning: cannot record this project's files in {} for `mecha10 \
                 clean`: {e}",
                build.display()
            );
        }
    }
    if !status.success() {
        return Err(Error::Build(format!(
            "cargo could not build the custom nodes ({}); see cargo's messages above",
            status
        )));
    }
    let binary = target.join(build_cache::profile_dir(release)).join(package);
    if !binary.is_file() {
        return Err(Error::Build(format!(
            "cargo built, but {} is missing",
            binary.display()
        )));
    }
    build_cache::mark_prepared(build, release);
    Ok(binary)
}

fn write_if_changed(path: &Path, content: &str) -> Result<()> {
    if std::fs::read_to_string(path).ok().as_deref() == Some(content) {
        return Ok(());
    }
    std::fs::write(path, content).map_err(Error::io(format!("writing {}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_main_links_each_crate_and_runs_what_they_register() {
        let crates = vec![NodeCrate {
            node: "my-custom-node".into(),
            package: "my-custom-node".into(),
            lib_name: "my_custom_node".into(),
            dir: PathBuf::from("/p/nodes/my-custom-node"),
        }];
        let actions = vec![ActionCrate {
            package: "custom-behaviors".into(),
            lib_name: "custom_behaviors".into(),
            dir: PathBuf::from("/p/nodes/custom-behaviors"),
        }];
        let main = main_rs(&crates, &actions);
        assert!(main.contains("extern crate my_custom_node;"));
        assert!(main.contains("pub const LINKED_CRATES: &[&str] = &[\"my_custom_node\"];"));
        assert!(main.contains("::custom_behaviors::register_custom_behaviors(registry);"));
        assert!(main.contains(
            "mecha10_runtime::node_host_main(LINKED_CRATES, register_project_actions, &args)"
        ));
        assert!(!main.contains("unsafe"));
        let manifest = manifest(
            Path::new("/fw"),
            "mecha10-node-host-p-1",
            &[],
            &crates,
            &actions,
        );
        assert!(manifest.contains("custom-behaviors = { path = \"/p/nodes/custom-behaviors\" }"));
        assert!(manifest.contains("my-custom-node = { path = \"/p/nodes/my-custom-node\" }"));
        assert!(manifest.contains("mecha10-core = { path = \"/fw/crates/mecha10-core\" }"));
        assert!(manifest.contains("[workspace]"));
        assert!(manifest.contains("name = \"mecha10-node-host-p-1\""));
        let parsed: toml::Table = manifest.parse().expect("a valid manifest");
        assert_eq!(
            parsed["profile"]["dev"]["package"]["my-custom-node"]["debug"].as_integer(),
            Some(1)
        );
    }

    #[test]
    fn node_hosts_compile_the_framework_with_its_own_profiles() {
        let manifest = manifest(
            &framework_root(),
            "mecha10-node-host-prepare",
            runtime_features(),
            &[],
            &[],
        );
        let parsed: toml::Table = manifest.parse().expect("a valid manifest");
        assert_eq!(
            parsed["profile"]["dev"]["package"]["*"]["debug"].as_integer(),
            Some(0)
        );
        assert!(manifest.contains("mecha10-messaging = { path = "));
        assert!(main_rs(&[], &[]).contains("pub const LINKED_CRATES: &[&str] = &[];"));
    }

    #[test]
    fn the_node_host_has_tract_exactly_when_this_binary_does() {
        let features = |manifest: &str| {
            let parsed: toml::Table = manifest.parse().expect("a valid manifest");
            parsed["dependencies"]["mecha10-runtime"]
                .get("features")
                .and_then(|f| f.as_array())
                .map(|f| f.iter().filter_map(|f| f.as_str()).map(str::to_string))
                .into_iter()
                .flatten()
                .collect::<Vec<_>>()
        };
        let with = manifest(Path::new("/fw"), "h", &["tract"], &[], &[]);
        assert_eq!(features(&with), ["tract"]);
        let without = manifest(Path::new("/fw"), "h", &[], &[], &[]);
        assert!(features(&without).is_empty());
        let built = mecha10_nodes::vision::BackendKind::Tract.is_built();
        assert_eq!(runtime_features() == ["tract"], built);
        assert_eq!(runtime_features().is_empty(), !built);
    }
}
