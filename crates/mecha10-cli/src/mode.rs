//! Switching a running session's mode from outside: `mecha10 mode <name>`.
//!
//! A `mecha10 dev` (or `run`) session answers zenoh queries on `m10/@session/<pid>/mode`
//! through its own bus router: the query's payload is the mode's name, the reply says what
//! changed, or an error says why not. The supervisor then stops the nodes the new mode lacks
//! and starts the ones it adds; nodes in both keep running, with the same pids. (The
//! dashboard's `s`, `t` and `x` keys will send the same command.)

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use clap::Args;
use mecha10_core::config::Environment;
use mecha10_runtime::{plan_mode, Project, SupervisorCommand};
use tokio::sync::{mpsc, watch};
use zenoh::Wait as _;

use crate::session;

/// `mecha10 mode`.
#[derive(Debug, Args)]
pub(crate) struct ModeArgs {
    /// The mode to switch to, one of `lifecycle.modes` in mecha10.json.
    mode: String,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    project: Option<PathBuf>,
}

fn key(pid: u32) -> String {
    format!("m10/@session/{pid}/mode")
}

/// What the session knows to answer a switch.
pub(crate) struct Switcher {
    /// The project as the session started; its `mecha10.json` is read again for each switch,
    /// so a mode added since can be switched to.
    pub(crate) project: Project,
    pub(crate) environment: Environment,
    /// The custom nodes the session's node host has; a mode needing others cannot start.
    pub(crate) built_custom: Vec<String>,
    pub(crate) commands: mpsc::UnboundedSender<SupervisorCommand>,
    /// The nodes of the mode running now.
    pub(crate) running: std::sync::Mutex<Vec<String>>,
}

impl Switcher {
    /// The answer to a switch to `mode`: what changes, or why it cannot.
    pub(crate) fn switch(&self, mode: &str) -> Result<String, String> {
        let mut running = self
            .running
            .lock()
            .map_err(|_| "the session is stopping".to_owned())?;
        let project = crate::project::load_project(Some(self.project.root.clone()))
            .map_err(|e| format!("{e:#}"))?;
        let plan =
            plan_mode(&project, Some(mode), self.environment).map_err(|e| match e.hint() {
                Some(hint) => format!("{e}\n  = hint: {hint}"),
                None => e.to_string(),
            })?;
        let missing: Vec<String> = plan
            .custom_nodes()
            .iter()
            .map(|c| c.name.clone())
            .filter(|n| !self.built_custom.contains(n))
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "mode `{mode}` runs custom node(s) {} that this session did not build; restart with `mecha10 dev --mode {mode}`",
                missing.join(", ")
            ));
        }
        let wanted: Vec<String> = plan.nodes.iter().map(|n| n.name().to_owned()).collect();
        let list = |names: Vec<&String>| {
            if names.is_empty() {
                "nothing".to_owned()
            } else {
                names
                    .iter()
                    .map(|n| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        let stopping = list(running.iter().filter(|n| !wanted.contains(n)).collect());
        let starting = list(wanted.iter().filter(|n| !running.contains(n)).collect());
        self.commands
            .send(SupervisorCommand::SwitchMode(Box::new(plan)))
            .map_err(|_| "the session is stopping".to_owned())?;
        *running = wanted;
        Ok(format!(
            "switching to mode `{mode}`: stopping {stopping}, starting {starting}"
        ))
    }
}

/// Answers mode switches on the router at the endpoint `router` receives, until the session
/// ends (the task is dropped with the runtime).
pub(crate) async fn serve(
    switcher: std::sync::Arc<Switcher>,
    mut router: watch::Receiver<Option<String>>,
) {
    let Ok(endpoint) = router.wait_for(Option::is_some).await.map(|e| e.clone()) else {
        return;
    };
    let Some(endpoint) = endpoint else { return };
    let bus = match session::join_as_tool(&switcher.project.config.network, vec![endpoint]).await {
        Ok(bus) => bus,
        Err(e) => {
            eprintln!("mecha10: `mecha10 mode` will not reach this session: {e}");
            return;
        }
    };
    let Some(zenoh) = bus.zenoh_session() else {
        return;
    };
    let queryable = zenoh
        .declare_queryable(key(std::process::id()))
        .callback(move |query| {
            let mode = query
                .payload()
                .and_then(|p| p.try_to_string().ok().map(|s| s.trim().to_owned()))
                .unwrap_or_default();
            let answer = if mode.is_empty() {
                Err("no mode named".to_owned())
            } else {
                switcher.switch(&mode)
            };
            let sent = match answer {
                Ok(text) => query.reply(query.key_expr().clone(), text).wait(),
                Err(text) => query.reply_err(text).wait(),
            };
            if let Err(e) = sent {
                tracing::debug!("answering a mode switch: {e}");
            }
        })
        .await;
    match queryable {
        Ok(_queryable) => std::future::pending::<()>().await,
        Err(e) => eprintln!("mecha10: `mecha10 mode` will not reach this session: {e}"),
    }
}

/// `mecha10 mode <name>`.
pub(crate) fn run(args: ModeArgs) -> anyhow::Result<()> {
    let project = crate::project::load_project(args.project)?;
    let session = session::live(
        &project.root,
        &format!(
            "start one with `mecha10 dev`, or start this mode with `mecha10 dev --mode {}`",
            args.mode
        ),
    )?;
    let Some(router) = session.router.clone() else {
        anyhow::bail!("the session's bus router is not up yet; try again in a moment");
    };
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(async move {
        let bus = session::join_as_tool(&project.config.network, vec![router.clone()])
            .await
            .with_context(|| format!("cannot join the session's bus at {router}"))?;
        let zenoh = bus
            .zenoh_session()
            .context("the session's bus has no zenoh session")?;
        let replies = zenoh
            .get(key(session.pid))
            .payload(args.mode.clone())
            .timeout(Duration::from_secs(10))
            .await
            .map_err(|e| anyhow::anyhow!("asking the session: {e}"))?;
        let answer = match replies.recv_async().await {
            Ok(reply) => match reply.result() {
                Ok(sample) => Ok(sample
                    .payload()
                    .try_to_string()
                    .map(|s| s.into_owned())
                    .unwrap_or_default()),
                Err(e) => Err(e.payload().try_to_string().map(|s| s.into_owned()).unwrap_or_default()),
            },
            Err(_) => Err(format!(
                "the session (pid {}) did not answer; a `mecha10 dev` older than this command cannot switch modes",
                session.pid
            )),
        };
        bus.close().await;
        match answer {
            Ok(text) => {
                println!("{text}");
                Ok(())
            }
            Err(text) => Err(anyhow::anyhow!("{text}")),
        }
    })
}
