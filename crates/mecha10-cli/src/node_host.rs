//! The project's node host as the commands use it: built once per command on first need, and
//! asked what only a binary that links the project's crates can answer (its behavior
//! actions: see `mecha10_runtime::BehaviorCheck` and `SimRun`).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context as _;
use mecha10_runtime::{
    build_node_host, BehaviorCheck, Episode, EpisodePlan, Project, SimRun, LIST_ACTIONS_FLAG,
    SIM_EPISODES_FLAG, SIM_RUN_FLAG, VALIDATE_BEHAVIORS_FLAG,
};

/// The node host of one project, built on first use.
pub(crate) struct NodeHost<'a> {
    project: &'a Project,
    release: bool,
    binary: Option<PathBuf>,
}

impl<'a> NodeHost<'a> {
    /// The node host of `project`, to be built in release or debug (as `mecha10 dev` builds
    /// it, sharing that build) when first needed.
    pub(crate) fn new(project: &'a Project, release: bool) -> Self {
        Self {
            project,
            release,
            binary: None,
        }
    }

    /// The binary, built with every enabled custom node and every crate that registers
    /// actions, on the first call.
    pub(crate) fn binary(&mut self) -> anyhow::Result<&Path> {
        let binary = match self.binary.take() {
            Some(binary) => binary,
            None => {
                let custom = self.project.enabled_custom_nodes();
                build_node_host(self.project, &custom, self.release)?
            }
        };
        Ok(self.binary.insert(binary))
    }

    fn command(&mut self) -> anyhow::Result<Command> {
        let root = self.project.root.clone();
        let mut command = Command::new(self.binary()?);
        command.env(mecha10_runtime::env::PROJECT_ROOT, root);
        Ok(command)
    }

    /// The behavior files of `dir` (`targets`, or all of them) checked with the project's
    /// actions and the built-ins, `dir` as the user sees it from the current directory.
    pub(crate) fn validate_behaviors(
        &mut self,
        dir: &Path,
        targets: &[&str],
    ) -> anyhow::Result<BehaviorCheck> {
        let mut command = self.command()?;
        command.arg(VALIDATE_BEHAVIORS_FLAG).arg(dir).args(targets);
        ask(command, "check the behavior files")
    }

    /// An evaluation's episodes, run by the node host with the project's actions.
    pub(crate) fn episodes(&mut self, plan: &EpisodePlan) -> anyhow::Result<Vec<Episode>> {
        let mut command = self.command()?;
        command
            .arg(SIM_EPISODES_FLAG)
            .arg(serde_json::to_string(plan).context("cannot encode the evaluation")?);
        let out = command
            .stderr(std::process::Stdio::inherit())
            .output()
            .context("cannot run the node host to run the episodes")?;
        if !out.status.success() {
            anyhow::bail!("the node host could not run the episodes ({})", out.status);
        }
        let text = String::from_utf8_lossy(&out.stdout);
        text.lines()
            .map(|line| {
                serde_json::from_str(line)
                    .with_context(|| format!("the node host's episode is not one: {line}"))
            })
            .collect()
    }

    /// The names of the actions the project's crates register.
    pub(crate) fn action_names(&mut self) -> anyhow::Result<Vec<String>> {
        let mut command = self.command()?;
        command.arg(LIST_ACTIONS_FLAG);
        ask(command, "list the project's behavior actions")
    }

    /// Runs `run` in the node host in place of this process (its output, its signals, its
    /// exit code); returns only if that cannot be done.
    pub(crate) fn exec_sim_run(&mut self, run: &SimRun) -> anyhow::Error {
        let request = match serde_json::to_string(run) {
            Ok(request) => request,
            Err(e) => return anyhow::Error::from(e).context("cannot encode the simulation"),
        };
        let mut command = match self.command() {
            Ok(command) => command,
            Err(e) => return e,
        };
        command.arg(SIM_RUN_FLAG).arg(request);
        let e = std::os::unix::process::CommandExt::exec(&mut command);
        anyhow::Error::from(e).context("cannot start the node host")
    }
}

/// Whether the project has crates that register behavior actions, which only the node host
/// can load.
pub(crate) fn has_project_actions(project: &Project) -> anyhow::Result<bool> {
    let custom = project.enabled_custom_nodes();
    Ok(!mecha10_project::action_crates(&project.root, &custom)?.is_empty())
}

/// Runs `command` and decodes the JSON it prints; its stderr goes to ours.
fn ask<T: serde::de::DeserializeOwned>(mut command: Command, what: &str) -> anyhow::Result<T> {
    let out = command
        .stderr(std::process::Stdio::inherit())
        .output()
        .with_context(|| format!("cannot run the node host to {what}"))?;
    if !out.status.success() {
        anyhow::bail!("the node host could not {what} ({})", out.status);
    }
    serde_json::from_slice(&out.stdout)
        .with_context(|| format!("the node host's answer to `{what}` is not what was asked"))
}
