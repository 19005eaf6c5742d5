//! `mecha10 new node NAME` and `mecha10 new behavior NAME`: what the README's "Creating Custom
//! Nodes" does by hand, in one command, and a starter behavior tree.
//!
//! `new node` checks everything before it writes anything: the name (a crate name that clashes
//! with no node, crate or directory of the project), the modes, and the edits of
//! `mecha10.json` (through the same [`Project`] edit as `mecha10 add`) and of `Cargo.toml`
//! ([`workspace_manifest`]). Then it writes the crate, its config and the two edits, and says
//! what it wrote.

mod workspace_manifest;

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::{Args, Subcommand};
use mecha10_core::messages::topics;
use mecha10_project::{layout, CustomNode, NodeCrate, PROJECT_FILE};
use mecha10_runtime::{write_atomically, Project};

use crate::report::UsageError;

/// `mecha10 new ...`.
#[derive(Debug, Subcommand)]
pub(crate) enum NewCommand {
    /// Create a custom node: its crate `nodes/NAME` (a node that publishes on `output` and
    /// logs what arrives on `input`), its place in the workspace of the project's Cargo.toml
    /// and in mecha10.json (`nodes.custom` and a mode), and its config file
    /// `configs/nodes/@local/NAME/config.json`. Writes nothing if any of it clashes with what
    /// the project has.
    Node(NewNodeArgs),
    /// Create a behavior tree `behaviors/NAME.json` to start from: back away from an
    /// obstacle, wander otherwise. Never replaces a file.
    Behavior(NewBehaviorArgs),
}

#[derive(Debug, Args)]
pub(crate) struct NewNodeArgs {
    /// The node's name, also its crate's: letters, digits, `-` and `_`, starting with a
    /// letter, e.g. `scout`.
    pub(crate) name: String,
    /// A lifecycle mode to run the node in; repeat for several. Default: the default mode
    /// (`lifecycle.default_mode`), the one `mecha10 dev` starts.
    #[arg(long, short, value_name = "MODE", conflicts_with = "no_mode")]
    pub(crate) mode: Vec<String>,
    /// Add the node to no mode: only list it in `nodes.custom`.
    #[arg(long)]
    pub(crate) no_mode: bool,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub(crate) struct NewBehaviorArgs {
    /// The behavior's name, also its file's (`behaviors/NAME.json`): letters, digits, `-`
    /// and `_`.
    pub(crate) name: String,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

pub(crate) fn run(command: NewCommand) -> anyhow::Result<()> {
    match command {
        NewCommand::Node(args) => new_node(args),
        NewCommand::Behavior(args) => new_behavior(args),
    }
}

const NODE_MANIFEST: &str = include_str!("../../../templates/node/Cargo.toml");
const NODE_LIB: &str = include_str!("../../../templates/node/src/lib.rs");
const NODE_CONFIG: &str = include_str!("../../../templates/node/config.json");
const BEHAVIOR: &str = include_str!("../../../templates/behavior.json");

/// The files of a new node, by their path in the project.
fn node_files(name: &str) -> [(PathBuf, String); 3] {
    let node_type = node_type(name);
    let fill = |template: &str| {
        template
            .replace("{{node_name}}", name)
            .replace("{{config_type}}", &format!("{}Config", camel_case(name)))
            .replace("{{node_type}}", &node_type)
    };
    let dir = node_dir(name);
    [
        (dir.join("Cargo.toml"), fill(NODE_MANIFEST)),
        (dir.join("src").join("lib.rs"), fill(NODE_LIB)),
        (
            layout::node_config_file(layout::LOCAL_SCOPE_DIR, name),
            fill(NODE_CONFIG),
        ),
    ]
}

fn node_dir(name: &str) -> PathBuf {
    Path::new(layout::NODES_DIR).join(name)
}

fn new_node(args: NewNodeArgs) -> anyhow::Result<()> {
    let name = args.name.as_str();
    let project = crate::project::load_project(args.project)?;
    check_node_name(name)?;
    check_node_is_new(&project, name)?;
    let modes = if args.no_mode {
        Vec::new()
    } else if args.mode.is_empty() {
        project
            .default_mode()
            .map(str::to_string)
            .into_iter()
            .collect()
    } else {
        args.mode.clone()
    };
    let node = CustomNode {
        name: name.to_string(),
        path: node_dir(name),
        enabled: true,
    };
    let project_edit = project.with_custom_node(&node, &modes)?;
    let manifest_path = project.root.join("Cargo.toml");
    let manifest_edit = match std::fs::read_to_string(&manifest_path) {
        Ok(text) => Some(
            workspace_manifest::with_member(&text, &slashed(&node.path)).map_err(|why| {
                UsageError(format!(
                    "cannot add `{name}` to the workspace: Cargo.toml: {why}\n  = hint: fix \
                     the project's Cargo.toml and run `mecha10 new node {name}` again"
                ))
            })?,
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => {
            return Err(e).with_context(|| format!("cannot read {}", manifest_path.display()))
        }
    };

    for (path, text) in node_files(name) {
        write_atomically(&project.root.join(&path), &text)?;
        println!("wrote {}", path.display());
    }
    match &manifest_edit {
        Some(edit) => {
            if let Some(text) = &edit.text {
                write_atomically(&manifest_path, text)?;
            }
            for line in &edit.changed {
                println!("Cargo.toml: {line}");
            }
        }
        None => println!(
            "note: the project has no Cargo.toml, so the node's crate is in no workspace \
             (`mecha10 dev` builds it all the same)"
        ),
    }
    if let Some(text) = &project_edit.text {
        project.write_project_file(text)?;
    }
    for line in &project_edit.changed {
        println!("{PROJECT_FILE}: {line}");
    }
    if modes.is_empty() && !args.no_mode {
        println!(
            "note: the project has no default mode; add `{name}` to a mode's `nodes` to run it"
        );
    }
    println!(
        "next: edit {}; `mecha10 dev` builds and runs it",
        node_dir(name).join("src").join("lib.rs").display()
    );
    Ok(())
}

/// `path` with `/` between its parts, as Cargo.toml and mecha10.json write paths.
fn slashed(path: &Path) -> String {
    path.iter()
        .map(|part| part.to_string_lossy())
        .collect::<Vec<_>>()
        .join("/")
}

/// Crate names a node cannot take: the crates its own manifest depends on, and the names
/// cargo or rustc keep for themselves.
const TAKEN_CRATE_NAMES: &[&str] = &[
    "anyhow",
    "serde",
    "serde_json",
    "tokio",
    "std",
    "core",
    "alloc",
    "proc_macro",
    "test",
    "build",
];

const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub",
    "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "gen", "macro",
    "override", "priv", "try", "typeof", "unsized", "virtual", "yield",
];

/// A node's name must be a crate name (it names the crate and its directory) that is free.
fn check_node_name(name: &str) -> anyhow::Result<()> {
    let invalid = |why: String| {
        UsageError(format!(
            "cannot create node `{name}`: {why}\n  = hint: a node's name is also its crate's: \
             letters, digits, `-` and `_`, starting with a letter, e.g. `scout` or `arm-driver`"
        ))
    };
    let lib_name = name.replace('-', "_");
    if !name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(invalid("it is not a crate name".into()).into());
    }
    if RUST_KEYWORDS.contains(&lib_name.as_str()) {
        return Err(invalid("it is a Rust keyword".into()).into());
    }
    if TAKEN_CRATE_NAMES.contains(&lib_name.as_str()) || lib_name.starts_with("mecha10") {
        return Err(invalid(
            "the node's crate would have the name of a crate it is built with".into(),
        )
        .into());
    }
    Ok(())
}

/// Nothing of the project has the node's name yet: no node (framework or custom), no crate,
/// no directory, no config file.
fn check_node_is_new(project: &Project, name: &str) -> anyhow::Result<()> {
    let clash = |why: String, hint: String| {
        anyhow::Error::from(UsageError(format!(
            "cannot create node `{name}`: {why}\n  = hint: {hint}"
        )))
    };
    if mecha10_nodes::framework_node(name).is_some() {
        return Err(clash(
            format!("`@mecha10/{name}` is a framework node, and the two would share a log file"),
            format!(
                "did you mean `mecha10 add {name}`? Otherwise choose another name, e.g. `my-{name}`"
            ),
        ));
    }
    let lib_name = name.replace('-', "_");
    let customs = &project.config.nodes.custom;
    if let Some(existing) = customs
        .iter()
        .find(|n| n.name.replace('-', "_") == lib_name)
    {
        let others: Vec<&str> = customs.iter().map(|n| n.name.as_str()).collect();
        return Err(clash(
            format!(
                "the project has a custom node `{}` already ({})",
                existing.name,
                existing.path.display()
            ),
            format!(
                "its custom nodes are: {}; choose another name",
                others.join(", ")
            ),
        ));
    }
    for custom in customs {
        if let Ok(c) = NodeCrate::read(&project.root, custom) {
            if c.lib_name == lib_name || c.package.replace('-', "_") == lib_name {
                return Err(clash(
                    format!(
                        "the crate of custom node `{}` ({}) is called `{}`",
                        custom.name,
                        custom.path.display(),
                        c.package
                    ),
                    "two crates of one workspace cannot share a name; choose another".into(),
                ));
            }
        }
    }
    if let Some(package) = project_package(&project.root) {
        if package.replace('-', "_") == lib_name {
            return Err(clash(
                format!("the project's own crate (Cargo.toml) is called `{package}`"),
                "two crates of one workspace cannot share a name; choose another".into(),
            ));
        }
    }
    for (path, _) in node_files(name)
        .iter()
        .map(|(p, t)| (p.clone(), t))
        .chain([(node_dir(name), &String::new())])
    {
        if project.root.join(&path).symlink_metadata().is_ok() {
            return Err(clash(
                format!("{} exists already", path.display()),
                "choose another name, or move it away first".into(),
            ));
        }
    }
    Ok(())
}

/// `[package] name` of the project's own Cargo.toml, if it has one.
fn project_package(root: &Path) -> Option<String> {
    let text = std::fs::read_to_string(root.join("Cargo.toml")).ok()?;
    let doc: toml_edit::DocumentMut = text.parse().ok()?;
    doc.get("package")?
        .get("name")?
        .as_str()
        .map(str::to_string)
}

/// `my-custom-node` → `MyCustomNode`.
fn camel_case(name: &str) -> String {
    name.split(['-', '_'])
        .filter(|part| !part.is_empty())
        .map(|part| {
            let mut chars = part.chars();
            chars
                .next()
                .map(|first| first.to_ascii_uppercase().to_string() + chars.as_str())
                .unwrap_or_default()
        })
        .collect()
}

/// The node's type: `scout` → `ScoutNode`, `my-custom-node` → `MyCustomNode`.
fn node_type(name: &str) -> String {
    let camel = camel_case(name);
    if camel.ends_with("Node") {
        camel
    } else {
        camel + "Node"
    }
}

fn new_behavior(args: NewBehaviorArgs) -> anyhow::Result<()> {
    let name = args.name.as_str();
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(UsageError(format!(
            "cannot create behavior `{name}`: it cannot name a file of behaviors/\n  = hint: \
             use letters, digits, `-` and `_`, e.g. `explore`"
        ))
        .into());
    }
    let project = crate::project::load_project(args.project)?;
    let path = Path::new(layout::BEHAVIORS_DIR).join(format!("{name}.json"));
    let target = project.root.join(&path);
    if target.symlink_metadata().is_ok() {
        return Err(UsageError(format!(
            "cannot create behavior `{name}`: {} exists already\n  = hint: choose another \
             name; `mecha10 behavior show {name}` prints the one there",
            path.display()
        ))
        .into());
    }
    write_atomically(&target, &behavior_text(name))?;
    println!("wrote {}", path.display());
    println!(
        "next: `mecha10 behavior validate {name}` checks it; to run it, set `behavior_name` to \
         `{name}` in {} and run `mecha10 dev --mode simulation`",
        layout::node_config_file(layout::FRAMEWORK_SCOPE_DIR, "behavior-executor").display()
    );
    Ok(())
}

fn behavior_text(name: &str) -> String {
    BEHAVIOR
        .replace("{{behavior_name}}", name)
        .replace("{{obstacle_topic}}", topics::OBSTACLE)
        .replace("{{cmd_vel_topic}}", topics::CMD_VEL)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn types_are_named_after_the_node() {
        assert_eq!(node_type("scout"), "ScoutNode");
        assert_eq!(node_type("my-custom-node"), "MyCustomNode");
        assert_eq!(node_type("arm_driver2"), "ArmDriver2Node");
        let [_, (_, lib), _] = node_files("my-custom-node");
        assert!(lib.contains("#[node(name = \"my-custom-node\")]\npub struct MyCustomNode {"));
        assert!(lib.contains("type Config = MyCustomNodeConfig;"));
        assert!(!lib.contains("{{"), "{lib}");
    }

    /// Code lines without comments and blank lines.
    fn code(text: &str) -> Vec<&str> {
        text.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .collect()
    }

    #[test]
    fn the_node_manifest_is_the_readmes() {
        let fixture = include_str!("../tests/fixtures/my-custom-node/crate/Cargo.toml");
        let [(path, manifest), _, (config_path, config)] = node_files("my-custom-node");
        assert_eq!(path, Path::new("nodes/my-custom-node/Cargo.toml"));
        assert_eq!(code(&manifest), code(fixture));
        assert_eq!(
            config_path,
            Path::new("configs/nodes/@local/my-custom-node/config.json")
        );
        let config: serde_json::Value = serde_json::from_str(&config).expect("json");
        assert_eq!(
            config["dev"]["topics"]["publishes"][0]["output"],
            "/my-custom-node/output"
        );
        assert_eq!(config["production"]["rate_hz"], 30.0);
    }

    #[test]
    fn names_that_cannot_be_crates_are_refused() {
        for bad in [
            "9lives",
            "my node",
            "-x",
            "",
            "fn",
            "tokio",
            "serde-json",
            "mecha10-core",
        ] {
            assert!(check_node_name(bad).is_err(), "{bad}");
        }
        for good in ["scout", "arm-driver", "Rover_2"] {
            check_node_name(good).unwrap_or_else(|e| panic!("{good}: {e}"));
        }
    }

    #[test]
    fn the_starter_behavior_is_a_valid_tree() {
        let text = behavior_text("explore");
        let mut registry = mecha10_behavior_runtime::NodeRegistry::new();
        mecha10_behavior_runtime::register_builtin_actions(&mut registry);
        let loader = mecha10_behavior_runtime::BehaviorLoader::new(registry);
        loader
            .load_tree_from_str("explore.json", &text)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}
