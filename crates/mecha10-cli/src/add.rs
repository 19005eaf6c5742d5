//! `mecha10 add <node>`: a framework node into the project, in one command.
//!
//! It lists the node in `mecha10.json` (`nodes.framework`, and the modes it should run in),
//! and writes its environment-aware config file from the node's own defaults. The project
//! file is edited in place through [`mecha10_runtime::Project`], the reader `dev` and `build`
//! use, so comments and layout stay as the user wrote them.
//!
//! A node that needs a model the project lacks (a vision node before `mecha10 models pull`)
//! goes in no mode unless `--mode` names one: it would fail `build` and the start of every
//! mode it is in. `add` says which file is missing and the command that gets it; `add` again
//! once the model is there puts it in the default mode.

use std::path::{Path, PathBuf};

use clap::Args;
use mecha10_core::config::{resolve_node_config, Environment, NodeRef, NodeScope, ResolvedConfig};
use mecha10_nodes::{framework_node, framework_nodes, FrameworkNode, MissingModel};
use mecha10_project::layout;

use crate::report::UsageError;

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["node", "list"])))]
pub(crate) struct AddArgs {
    /// The framework node, e.g. `camera` or `@mecha10/camera` (`--list` shows them all).
    pub(crate) node: Option<String>,
    /// A lifecycle mode to run the node in; repeat for several. Default: the default mode
    /// (`lifecycle.default_mode`), the one `mecha10 dev` starts.
    #[arg(long, short, value_name = "MODE", conflicts_with = "no_mode")]
    pub(crate) mode: Vec<String>,
    /// Add the node to no mode: only list it and write its config.
    #[arg(long)]
    pub(crate) no_mode: bool,
    /// List every framework node with what it does.
    #[arg(long)]
    pub(crate) list: bool,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

pub(crate) fn run(args: AddArgs) -> anyhow::Result<()> {
    let Some(name) = args.node.as_deref().filter(|_| !args.list) else {
        print_list();
        return Ok(());
    };
    let node = find(name)?;
    let project = crate::project::load_project(args.project)?;
    let missing = missing_model(&project.root, node)?;
    let default_mode = project.default_mode().map(str::to_string);
    // A node whose model is not there would fail every build and start of its mode: until
    // the user fetches it, or names a mode, it waits in none.
    let waits = !args.no_mode && args.mode.is_empty() && missing.is_some();
    let modes = if args.no_mode || waits {
        Vec::new()
    } else if args.mode.is_empty() {
        default_mode.clone().into_iter().collect()
    } else {
        args.mode.clone()
    };
    let qualified = node.qualified_name();
    let edit = project.with_framework_node(&qualified, &modes)?;
    let config = write_config(&project.root, node)?;
    if let Some(text) = &edit.text {
        project.write_project_file(text)?;
    }
    let changed = edit.text.is_some() || config.written;
    for line in &edit.changed {
        println!("mecha10.json: {line}");
    }
    match config.written {
        true => println!("wrote {}", config.path.display()),
        false => println!("kept {} (already there)", config.path.display()),
    }
    if let Some(missing) = &missing {
        println!(
            "note: {qualified} needs its model, {}, which is not here: {}",
            missing.file.display(),
            missing.hint.strip_prefix("run ").unwrap_or(&missing.hint)
        );
        if waits {
            let mode = default_mode.as_deref().unwrap_or("MODE");
            println!(
                "note: so it is in no mode yet, and `mecha10 build` stays green; once the model is there, `mecha10 add {}` puts it in mode `{mode}` (or `--mode MODE` in another)",
                node.name
            );
        } else if !modes.is_empty() {
            println!(
                "note: until then `mecha10 build` fails, and so does `mecha10 dev` in its mode"
            );
        }
    }
    if !changed {
        println!("{qualified} was added already: nothing changed");
        return Ok(());
    }
    if waits {
        println!("next: get its model; `mecha10 build` checks the rest");
        return Ok(());
    }
    if modes.is_empty() && !args.no_mode {
        println!(
            "note: the project has no default mode; add it to one with `mecha10 add {} --mode <MODE>`",
            node.name
        );
    }
    println!("next: `mecha10 build` checks it; `mecha10 dev` runs it");
    Ok(())
}

fn print_list() {
    let width = framework_nodes()
        .iter()
        .map(|n| n.name.len())
        .max()
        .unwrap_or(0);
    for node in framework_nodes() {
        println!("{:width$}  {}", node.name, node.description);
    }
}

fn find(name: &str) -> anyhow::Result<&'static FrameworkNode> {
    let bare = name.strip_prefix("@mecha10/").unwrap_or(name);
    if let Some(node) = framework_node(bare) {
        return Ok(node);
    }
    let names = framework_nodes().iter().map(|n| n.name);
    let hint = match mecha10_jsonc::suggest(bare, names.clone()) {
        Some(close) => format!("did you mean `{close}`? "),
        None => String::new(),
    };
    Err(UsageError(format!(
        "unknown framework node `{name}`\n  = hint: {hint}the framework nodes are: {} (`mecha10 add --list` says what each does)",
        names.collect::<Vec<_>>().join(", ")
    ))
    .into())
}

/// The model the node's config names and the project lacks, in either environment: read from
/// the project's config file, or from the one `add` would write.
fn missing_model(root: &Path, node: &FrameworkNode) -> anyhow::Result<Option<MissingModel>> {
    let node_ref = NodeRef {
        scope: NodeScope::Framework,
        name: node.name.to_string(),
    };
    let default = std::sync::Arc::new(mecha10_jsonc::Document::parse(
        "default config",
        mecha10_jsonc::to_string_pretty(&(node.default_config)()),
    )?);
    for environment in Environment::ALL {
        let config = match resolve_node_config(root, &node_ref, environment)? {
            Some(config) => config,
            None => ResolvedConfig {
                file: PathBuf::from("default config"),
                document: default.clone(),
                section: mecha10_jsonc::JsonPath::root().key(environment.as_str()),
                environment,
            },
        };
        if let Some(missing) = (node.missing_model)(root, Some(&config)) {
            return Ok(Some(missing));
        }
    }
    Ok(None)
}

struct ConfigFile {
    path: PathBuf,
    written: bool,
}

/// Writes the node's default config file unless the project has one: the user's own is never
/// replaced.
fn write_config(root: &Path, node: &FrameworkNode) -> anyhow::Result<ConfigFile> {
    let path = layout::node_config_file(layout::FRAMEWORK_SCOPE_DIR, node.name);
    if mecha10_core::config::file_exists(root, &path)? {
        return Ok(ConfigFile {
            path,
            written: false,
        });
    }
    let text = mecha10_jsonc::to_string_pretty(&(node.default_config)());
    mecha10_runtime::write_atomically(&root.join(&path), &text)?;
    Ok(ConfigFile {
        path,
        written: true,
    })
}
