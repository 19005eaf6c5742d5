//! `mecha10 build`: every config and behavior file checked, then the custom nodes compiled
//! (release unless `--debug`) and their configs checked by their own code; `--prepare`
//! compiles the framework into the shared build directory ahead of any project.

use anyhow::Context as _;
use mecha10_runtime::{check_project, Project};

use crate::args::BuildArgs;
use crate::project::load_project;

pub(crate) fn build(args: BuildArgs) -> anyhow::Result<()> {
    if args.prepare {
        return prepare(args);
    }
    let project = load_project(args.project)?;
    check_configs(&project)?;
    let mut host = crate::node_host::NodeHost::new(&project, !args.debug);
    crate::behavior::check_project_behaviors(&project, &mut host)?;
    let custom: Vec<_> = project.enabled_custom_nodes();
    if custom.is_empty() {
        eprintln!("mecha10: no custom nodes to build");
        return Ok(());
    }
    let binary = host.binary()?.to_owned();
    eprintln!(
        "mecha10: built {} custom node(s) into {}",
        custom.len(),
        binary.display()
    );
    crate::check::check_custom_configs(&project, &binary, &custom)
}

/// `mecha10 build --prepare`: the framework compiled into the shared build directory: the
/// project's (its `.cargo/config.toml`) when run in a project (or `--project`), else the
/// default one.
fn prepare(args: BuildArgs) -> anyhow::Result<()> {
    let root = match args.project {
        Some(dir) => dir,
        None => {
            let here = std::env::current_dir().context("cannot read the current directory")?;
            Project::discover(&here).map_or(here, |p| p.root)
        }
    };
    let profiles: &[bool] = if args.debug { &[false] } else { &[false, true] };
    let mut target = None;
    for &release in profiles {
        target = Some(mecha10_runtime::prepare_framework(&root, release)?);
    }
    if let Some(target) = target {
        eprintln!(
            "mecha10: ready: custom-node builds in every project now start from {}",
            target.display()
        );
    }
    Ok(())
}

/// What `mecha10 build` and `mecha10 check` check of the configs: mecha10.json, every mode
/// in every environment, every framework node's config and the simulation. Prints what
/// checked out.
pub(crate) fn check_configs(project: &Project) -> anyhow::Result<()> {
    let check = check_project(project)?;
    eprintln!("mecha10: {check}");
    Ok(())
}
