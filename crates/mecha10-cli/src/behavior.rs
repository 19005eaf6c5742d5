//! `mecha10 behavior validate` and `mecha10 behavior show`: thin shells over
//! `mecha10_behavior_runtime::{validate_behaviors, show_behavior}`, and the check
//! `mecha10 build` makes of every behavior file.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use mecha10_behavior_runtime::{
    register_builtin_actions, show_behavior, validate_behaviors, BehaviorLoader, NodeRegistry,
    NodeStatus, SyncAction, Tick,
};
use mecha10_runtime::{BehaviorCheck, Project};

use crate::node_host::{has_project_actions, NodeHost};
use crate::project::load_project;

/// `mecha10 behavior ...`.
#[derive(Debug, Subcommand)]
pub(crate) enum BehaviorCommand {
    /// Check behavior files: every mistake with its file, line:column and JSON path.
    ///
    /// Checks every file of `behaviors/` when given no arguments. A NAME is a behavior of
    /// `behaviors/` (`patrol_simple`); a FILE is a path (anything ending in `.json` or
    /// holding a `/`). Subtrees are checked with the files that use them. Exits with 1 if
    /// any file has a mistake.
    Validate(ValidateArgs),
    /// Print a behavior as an indented outline, subtrees expanded.
    Show(ShowArgs),
}

#[derive(Debug, Args)]
pub(crate) struct ValidateArgs {
    /// Behaviors to check, by NAME or FILE (default: all of `behaviors/`).
    #[arg(value_name = "NAME|FILE")]
    pub(crate) targets: Vec<String>,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub(crate) struct ShowArgs {
    /// The behavior, by NAME (a file of `behaviors/` without `.json`) or FILE.
    #[arg(value_name = "NAME|FILE")]
    pub(crate) target: String,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

pub(crate) fn run(command: BehaviorCommand) -> anyhow::Result<()> {
    match command {
        BehaviorCommand::Validate(args) => validate(args),
        BehaviorCommand::Show(args) => show(args),
    }
}

/// The project's `behaviors/`, named the way the user would type it from here (relative
/// when the project is the current directory or below it).
fn shown_dir(project: &Project) -> PathBuf {
    let dir = project.root.join("behaviors");
    std::env::current_dir()
        .ok()
        .and_then(|cwd| relative_to(&dir, &cwd))
        .unwrap_or(dir)
}

/// A loader with the built-in actions, and `extra` as actions that load from any config,
/// looking in the project's `behaviors/` as [`shown_dir`] names it.
fn loader(project: &Project, extra: &[String]) -> BehaviorLoader {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    for name in extra {
        registry.register_sync(name.as_str(), |_config| Ok(Box::new(ProjectAction)));
    }
    BehaviorLoader::new(registry).behaviors_dir(shown_dir(project))
}

/// A project action's stand-in where only the tree's shape matters (`behavior show`): the
/// real one is in the project's crates, which only the node host links.
struct ProjectAction;

impl SyncAction for ProjectAction {
    fn tick(&mut self, _tick: &mut Tick<'_>) -> anyhow::Result<NodeStatus> {
        anyhow::bail!("a project action's stand-in is never ticked")
    }
}

/// The behaviors `targets` of the project (all of `behaviors/` when empty), checked with the
/// built-in actions, and when they do not all load and the project's crates register
/// actions of their own, with those too, by the node `host` (built for it if need be).
pub(crate) fn check_behaviors(
    project: &Project,
    targets: &[&str],
    host: &mut NodeHost<'_>,
) -> anyhow::Result<BehaviorCheck> {
    let check = BehaviorCheck::of(&validate_behaviors(&loader(project, &[]), targets));
    if check.is_ok() || !has_project_actions(project)? {
        return Ok(check);
    }
    eprintln!("mecha10: checking the behavior files with the project's own actions too");
    host.validate_behaviors(&shown_dir(project), targets)
}

/// A loader that knows the project's actions by name (asking the node `host` for them when
/// the project's crates register any): for commands that need a tree's shape, not its
/// actions' code.
fn shape_loader(project: &Project, host: &mut NodeHost<'_>) -> anyhow::Result<BehaviorLoader> {
    let names = match has_project_actions(project)? {
        true => host.action_names()?,
        false => Vec::new(),
    };
    Ok(loader(project, &names))
}

fn relative_to(path: &Path, base: &Path) -> Option<PathBuf> {
    let path = path.canonicalize().ok()?;
    let base = base.canonicalize().ok()?;
    path.strip_prefix(&base).ok().map(Path::to_owned)
}

fn validate(args: ValidateArgs) -> anyhow::Result<()> {
    let project = load_project(args.project)?;
    let targets: Vec<&str> = args.targets.iter().map(String::as_str).collect();
    let check = check_behaviors(&project, &targets, &mut NodeHost::new(&project, false))?;
    print_report(&check)?;
    println!("{}", check.summary());
    Ok(())
}

/// Prints `ok <file>` for each good file (stdout) and every mistake rendered (stderr);
/// an error with the summary if there were mistakes.
fn print_report(check: &BehaviorCheck) -> anyhow::Result<()> {
    for file in &check.files {
        if file.errors.is_empty() {
            println!("ok {}", file.path.display());
        }
        for error in &file.errors {
            eprintln!("mecha10: {error}");
        }
    }
    if check.is_ok() {
        Ok(())
    } else {
        anyhow::bail!("{}", check.summary())
    }
}

fn show(args: ShowArgs) -> anyhow::Result<()> {
    let project = load_project(args.project)?;
    let builtins = loader(&project, &[]);
    let loader = match show_behavior(&builtins, &args.target) {
        Err(_) if has_project_actions(&project)? => {
            shape_loader(&project, &mut NodeHost::new(&project, false))?
        }
        _ => builtins,
    };
    match show_behavior(&loader, &args.target) {
        Ok(outline) => {
            print!("{outline}");
            if !outline.ends_with('\n') {
                println!();
            }
            Ok(())
        }
        Err(e) => {
            let errors = e.errors();
            for error in errors {
                eprintln!("mecha10: {}", error.render());
            }
            anyhow::bail!(
                "behavior `{}` does not load ({} error{})",
                args.target,
                errors.len(),
                if errors.len() == 1 { "" } else { "s" }
            )
        }
    }
}

/// What `mecha10 build` checks: every file of the project's `behaviors/` loads, with the
/// project's own actions where it has them (asking the node `host`). Prints the mistakes and
/// fails if one does not.
pub(crate) fn check_project_behaviors(
    project: &Project,
    host: &mut NodeHost<'_>,
) -> anyhow::Result<()> {
    let check = check_behaviors(project, &[], host)?;
    if check.is_ok() {
        eprintln!("mecha10: {}", check.summary());
        return Ok(());
    }
    for error in check.files.iter().flat_map(|f| &f.errors) {
        eprintln!("mecha10: {error}");
    }
    anyhow::bail!("{}", check.summary())
}
