//! `mecha10 clean`: a project's build outputs, or (`--cache`) the shared build directory's
//! files that nothing will use again. See `mecha10_runtime::build_owners`.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use clap::Args;
use mecha10_runtime::build_owners::{self, human_bytes};
use mecha10_runtime::Project;

#[derive(Debug, Args)]
pub(crate) struct CleanArgs {
    /// Sweep the shared build directory instead of one project: remove the compiled files of
    /// projects that no longer exist and the builds of other toolchains. Runs anywhere.
    #[arg(long)]
    cache: bool,
    /// With `--cache`: also remove whatever no build has used for DAYS days (it is compiled
    /// again when a build needs it).
    #[arg(long, value_name = "DAYS", requires = "cache")]
    older_than: Option<u32>,
    /// The project (default: the one containing the current directory).
    #[arg(long)]
    project: Option<PathBuf>,
}

pub(crate) fn run(args: CleanArgs) -> anyhow::Result<()> {
    let start = match &args.project {
        Some(dir) => dir.clone(),
        None => std::env::current_dir().context("cannot read the current directory")?,
    };
    if args.cache {
        let root = Project::discover(&start).map_or(start, |p| p.root);
        return sweep(&mecha10_runtime::build_dir(&root), args.older_than);
    }
    let project = Project::discover(&start)?;
    let build = mecha10_runtime::build_dir(&project.root);
    let target = mecha10_runtime::target_dir(&project.root);
    let clean = build_owners::clean_project(&build, &project.root, &target)
        .with_context(|| format!("cannot clean this project's files in {}", build.display()))?;
    let target_part = match &clean.target {
        Some(freed) => format!("{} ({})", target.display(), human_bytes(freed.bytes)),
        None if target.is_dir() => format!(
            "nothing of {} (the shared build directory is inside it)",
            target.display()
        ),
        None => format!("no {} (there was none)", target.display()),
    };
    let total = clean.target.as_ref().map_or(0, |f| f.bytes) + clean.own.bytes;
    println!(
        "mecha10: removed {target_part} and {} of this project's files in the shared build \
         directory {} ({}); freed {}. The framework stays compiled there for every project.",
        clean.own.entries,
        build.display(),
        human_bytes(clean.own.bytes),
        human_bytes(total)
    );
    Ok(())
}

fn sweep(build: &std::path::Path, older_than: Option<u32>) -> anyhow::Result<()> {
    if !build.is_dir() {
        println!(
            "mecha10: nothing to clean: {} does not exist",
            build.display()
        );
        return Ok(());
    }
    let age = older_than.map(|d| Duration::from_secs(u64::from(d) * 86_400));
    let sweep = build_owners::clean_cache(build, age)
        .with_context(|| format!("cannot clean {}", build.display()))?;
    println!(
        "mecha10: swept the shared build directory {}:",
        build.display()
    );
    if sweep.deleted_projects.is_empty() {
        println!("  projects that no longer exist: none");
    } else {
        println!(
            "  projects that no longer exist: {}",
            sweep.deleted_projects.len()
        );
        for (root, freed) in &sweep.deleted_projects {
            println!("    {} ({})", root.display(), human_bytes(freed.bytes));
        }
    }
    match &sweep.old_toolchains {
        Some(f) => println!(
            "  other toolchains' builds: {} files ({})",
            f.entries,
            human_bytes(f.bytes)
        ),
        None => println!(
            "  other toolchains' builds: kept (the current toolchain has not built a node host \
             here yet, so its files cannot be told apart)"
        ),
    }
    if let (Some(f), Some(days)) = (&sweep.unused, older_than) {
        println!(
            "  unused for {days} days or more: {} files ({})",
            f.entries,
            human_bytes(f.bytes)
        );
    }
    println!("  freed {}", human_bytes(sweep.total().bytes));
    Ok(())
}
