//! `mecha10 check`: everything `mecha10 build` checks, every behavior file, and the
//! topology of the modes in every environment, in one command for the CI of a robot
//! project.
//!
//! It goes on after a mistake, so one run names every broken file: the configs (the checks
//! of `build`, going on past a broken node config to the next), the behavior files (those
//! of `behavior validate`), the custom nodes' configs (built in debug, each checked by its
//! node's own code through the node host's `--check-config`), then the topology (that of
//! `topology`), which is drawn only once all configs check out.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context as _;
use clap::Args;
use mecha10_core::config::Environment;
use mecha10_runtime::{CustomNode, Project, CHECK_CONFIG_FLAG};

use crate::node_host::NodeHost;
use crate::report::print_error;

/// `mecha10 check`.
#[derive(Debug, Args)]
pub(crate) struct CheckArgs {
    /// Check only this mode's topology (the configs and behavior files of the whole project
    /// are checked whatever the mode).
    #[arg(long, short, value_name = "MODE")]
    pub(crate) mode: Option<String>,
    /// Fail on topology warnings too, not only on errors.
    #[arg(long, alias = "deny-warnings")]
    pub(crate) strict: bool,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

pub(crate) fn run(args: CheckArgs) -> anyhow::Result<()> {
    let project = crate::project::load_project(args.project)?;
    let mut failed = Vec::new();
    let configs_ok = match mecha10_runtime::check_project_fully(&project) {
        Ok(check) => {
            eprintln!("mecha10: {check}");
            true
        }
        Err(errors) => {
            for e in &errors {
                eprintln!("{}", mecha10_runtime::render(e));
            }
            failed.push("configs");
            false
        }
    };
    // Built in debug, as `mecha10 dev` builds it, so the build is shared with it.
    let mut host = NodeHost::new(&project, false);
    if let Err(e) = crate::behavior::check_project_behaviors(&project, &mut host) {
        print_error(&e);
        failed.push("behavior files");
    }
    let custom_ok = match build_and_check_custom_configs(&project, &mut host) {
        Ok(()) => true,
        Err(e) => {
            print_error(&e);
            failed.push("custom nodes");
            false
        }
    };
    let mut warnings: Vec<(String, Vec<Environment>)> = Vec::new();
    if configs_ok && custom_ok {
        for environment in Environment::ALL {
            match crate::topology::load(&project, args.mode.as_deref(), environment) {
                Ok(topology) => {
                    for w in &topology.warnings {
                        let line = crate::topology::warning_line(w);
                        match warnings.iter_mut().find(|(l, _)| *l == line) {
                            Some((_, seen)) => seen.push(environment),
                            None => warnings.push((line, vec![environment])),
                        }
                    }
                }
                Err(e) => {
                    print_error(&e);
                    failed.push("topology");
                    break;
                }
            }
        }
    } else {
        eprintln!(
            "mecha10: topology not checked: the configs (custom nodes' too) must check out first"
        );
    }
    for (line, environments) in &warnings {
        match environments.len() == Environment::ALL.len() {
            true => eprintln!("mecha10: {line}"),
            false => eprintln!("mecha10: [{}] {line}", environments[0]),
        }
    }
    let count = warnings.len();
    let plural = if count == 1 { "" } else { "s" };
    if !failed.is_empty() {
        let also = match count > 0 {
            true => format!(" (and {count} topology warning{plural})"),
            false => String::new(),
        };
        anyhow::bail!("check failed: {}{also}", failed.join(", "));
    }
    if args.strict && count > 0 {
        anyhow::bail!(
            "check failed: {count} topology warning{plural}, and --strict fails on warnings"
        );
    }
    let modes = match &args.mode {
        Some(m) => format!("mode `{m}`"),
        None => format!("{} mode(s)", project.config.lifecycle.modes.len()),
    };
    eprintln!(
        "mecha10: check passed: configs, behavior files and the topology of {modes} in {} environments; {count} warning{plural}",
        Environment::ALL.len()
    );
    Ok(())
}

/// The enabled custom nodes of `project`, built into the node `host`, then their configs
/// checked by their own code.
fn build_and_check_custom_configs(
    project: &Project,
    host: &mut NodeHost<'_>,
) -> anyhow::Result<()> {
    let custom: Vec<&CustomNode> = project.enabled_custom_nodes();
    if custom.is_empty() {
        return Ok(());
    }
    eprintln!(
        "mecha10: building {} custom node(s) to check their configs...",
        custom.len()
    );
    let binary = host.binary()?.to_owned();
    check_custom_configs(project, &binary, &custom)
}

/// Each custom node's config in both environments, checked by the node host `binary`
/// (`--check-config`): it decodes as the node's config type, with its `topics`. The host
/// prints each mistake located in the file; a failure names the nodes whose configs fail.
pub(crate) fn check_custom_configs(
    project: &Project,
    binary: &Path,
    nodes: &[&CustomNode],
) -> anyhow::Result<()> {
    let mut failed = Vec::new();
    for node in nodes {
        let status = Command::new(binary)
            .args([CHECK_CONFIG_FLAG, node.name.as_str()])
            .current_dir(&project.root)
            .env(mecha10_runtime::env::PROJECT_ROOT, &project.root)
            .status()
            .with_context(|| format!("cannot run {}", binary.display()))?;
        if !status.success() {
            failed.push(node.name.as_str());
        }
    }
    if !failed.is_empty() {
        anyhow::bail!(
            "the config of custom node(s) {} does not check out",
            failed.join(", ")
        );
    }
    eprintln!(
        "mecha10: {} custom node config(s) check out in {} environments",
        nodes.len(),
        Environment::ALL.len()
    );
    Ok(())
}
