//! `mecha10 behavior validate` and `mecha10 behavior show`: thin shells over
//! `mecha10_behavior_runtime::{validate_behaviors, show_behavior}`, and the check
//! `mecha10 build` makes of every behavior file.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use mecha10_behavior_runtime::{
    register_builtin_actions, show_behavior, validate_behaviors, BehaviorLoader, NodeRegistry,
    ValidationReport,
};
use mecha10_runtime::Project;

use crate::dev::load_project;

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

/// A loader with the built-in actions, looking in the project's `behaviors/`, named the way
/// the user would type it from here (relative when the project is the current directory or
/// below it).
fn loader(project: &Project) -> BehaviorLoader {
    let dir = project.root.join("behaviors");
    let shown = std::env::current_dir()
        .ok()
        .and_then(|cwd| relative_to(&dir, &cwd))
        .unwrap_or(dir);
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    BehaviorLoader::new(registry).behaviors_dir(shown)
}

fn relative_to(path: &Path, base: &Path) -> Option<PathBuf> {
    let path = path.canonicalize().ok()?;
    let base = base.canonicalize().ok()?;
    path.strip_prefix(&base).ok().map(Path::to_owned)
}

fn validate(args: ValidateArgs) -> anyhow::Result<()> {
    let project = load_project(args.project)?;
    let loader = loader(&project);
    let targets: Vec<&str> = args.targets.iter().map(String::as_str).collect();
    let report = validate_behaviors(&loader, &targets);
    print_report(&report)?;
    println!("{}", summary(&report));
    Ok(())
}

/// Prints `ok <file>` for each good file (stdout) and every mistake rendered (stderr);
/// an error with the summary if there were mistakes.
fn print_report(report: &ValidationReport) -> anyhow::Result<()> {
    for file in &report.files {
        if file.errors.is_empty() {
            println!("ok {}", file.path.display());
        }
        for error in &file.errors {
            eprintln!("mecha10: {}", error.render());
        }
    }
    if report.is_ok() {
        Ok(())
    } else {
        anyhow::bail!("{}", summary(report))
    }
}

fn summary(report: &ValidationReport) -> String {
    let plural = |n: usize| if n == 1 { "" } else { "s" };
    let files = report.files.len();
    let bad = report.files.iter().filter(|f| !f.errors.is_empty()).count();
    let errors = report.error_count();
    match (files, bad) {
        (0, _) => "no behavior files to validate".to_string(),
        (n, 0) => format!("{n} behavior file{} valid", plural(n)),
        (n, bad) => format!(
            "{errors} error{} in {bad} of {n} behavior file{}",
            plural(errors),
            plural(n)
        ),
    }
}

fn show(args: ShowArgs) -> anyhow::Result<()> {
    let project = load_project(args.project)?;
    let loader = loader(&project);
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

/// What `mecha10 build` checks: every file of the project's `behaviors/` loads. Prints the
/// mistakes and fails if one does not.
pub(crate) fn check_project_behaviors(project: &Project) -> anyhow::Result<()> {
    let report = validate_behaviors(&loader(project), &[]);
    if report.is_ok() {
        eprintln!("mecha10: {}", summary(&report));
        return Ok(());
    }
    for error in report.files.iter().flat_map(|f| &f.errors) {
        eprintln!("mecha10: {}", error.render());
    }
    anyhow::bail!("{}", summary(&report))
}
