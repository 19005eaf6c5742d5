//! `mecha10 dev`, `mecha10 run`, `mecha10 build` and `mecha10 node list`.

use std::io::{IsTerminal as _, Write as _};
use std::path::PathBuf;

use anyhow::Context as _;
use mecha10_core::bounded::Interval;
use mecha10_core::config::Environment;
use mecha10_runtime::{
    build_node_host, check_project, event_channel, plan_mode, supervise, EventReceiver, Launchers,
    Project, RunPlan, SupervisorEvent, SupervisorOptions,
};
use tokio::sync::mpsc;

use crate::args::{BuildArgs, RobotArgs, RunArgs};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flavor {
    Dev,
    Robot,
}

pub(crate) fn run_dev(args: RunArgs) -> anyhow::Result<()> {
    run_mode(args, Flavor::Dev, false)
}

pub(crate) fn run_robot(args: RobotArgs) -> anyhow::Result<()> {
    if args.run.headless {
        eprintln!(
            "mecha10: warning: `run --headless` does nothing: `mecha10 run` never draws the \
             dashboard (that is `mecha10 dev`'s), it always prints the nodes' lines; drop the flag"
        );
    }
    run_mode(args.run, Flavor::Robot, !args.debug)
}

pub(crate) fn load_project(dir: Option<PathBuf>) -> anyhow::Result<Project> {
    let start = match dir {
        Some(d) => d,
        None => std::env::current_dir().context("cannot read the current directory")?,
    };
    Ok(Project::discover(&start)?)
}

fn run_mode(args: RunArgs, flavor: Flavor, release: bool) -> anyhow::Result<()> {
    let run_for = args.run_for.map(Interval::duration);
    let project = load_project(args.project)?;
    let environment = Environment::from_env()?;
    let plan = plan_mode(&project, args.mode.as_deref(), environment)?;
    for (node, why) in &plan.skipped {
        eprintln!("mecha10: not starting {node}: {why}");
    }
    if plan.nodes.is_empty() {
        anyhow::bail!("mode `{}` has no nodes to run", plan.mode);
    }
    // Read before the (possibly minutes-long) build: if the mecha10 binary is rebuilt
    // meanwhile, its path gains a " (deleted)" suffix and framework nodes could not start.
    let mecha10_exe =
        std::env::current_exe().context("cannot find the mecha10 binary's own path")?;
    let custom = plan.custom_nodes();
    let custom_host = if custom.is_empty() {
        None
    } else {
        Some(build_node_host(&project, &custom, release)?)
    };
    let launchers = Launchers {
        framework: (mecha10_exe, vec!["node".into(), "run".into()]),
        custom_host,
    };
    let mut env = vec![(
        mecha10_core::config::ENVIRONMENT_VAR.to_string(),
        environment.as_str().to_string(),
    )];
    // The static topology says which topics have subscribers: their first messages wait
    // (bounded) for them, rather than go out while routes form and reach nobody.
    if let Ok(topics) = crate::topology::subscribed_topics(&project, &plan.mode, environment) {
        if !topics.is_empty() {
            env.push((
                mecha10_messaging::env::AWAIT_SUBSCRIBERS.to_string(),
                topics.join(","),
            ));
        }
    }
    let options = SupervisorOptions {
        run_for,
        env,
        ..Default::default()
    };
    print_plan(&project, &plan, flavor);
    let names: Vec<String> = plan.nodes.iter().map(|n| n.name().to_owned()).collect();
    let recorder = crate::session::Recorder::start(
        &project.root,
        match flavor {
            Flavor::Dev => "dev",
            Flavor::Robot => "run",
        },
        &plan.mode,
        environment.as_str(),
        &names,
    );
    // The dashboard on a terminal; lines elsewhere (pipes, CI, tests) and with --headless.
    let dashboard = (flavor == Flavor::Dev
        && !args.headless
        && std::io::stdout().is_terminal()
        && std::io::stdin().is_terminal())
    .then(|| {
        crate::dashboard::Dashboard::new(
            &plan.mode,
            project.default_mode().unwrap_or("dev"),
            environment.as_str(),
            &names,
            project.config.lifecycle.modes.keys().cloned().collect(),
        )
    });
    let network = project.config.network.clone();
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    let summary = runtime.block_on(async move {
        let (events_tx, events_rx) = event_channel();
        // Kept open so the supervisor runs until time, signal or a dashboard's command; the
        // interactive dashboard will send mode switches through it.
        let (commands_tx, commands_rx) = mpsc::unbounded_channel();
        // `mecha10 mode <name>` from another terminal.
        let switcher = std::sync::Arc::new(crate::mode::Switcher {
            project: project.clone(),
            environment,
            built_custom: plan.custom_nodes().iter().map(|c| c.name.clone()).collect(),
            commands: commands_tx.clone(),
            running: std::sync::Mutex::new(names.clone()),
        });
        let control = tokio::spawn(crate::mode::serve(switcher.clone(), recorder.router()));
        // A thread of its own: a terminal that cannot keep up stalls only the printer, and the
        // channel drops nodes' lines (with a count) rather than grow or hold anything up.
        let handle = tokio::runtime::Handle::current();
        let printer = tokio::task::spawn_blocking(move || match dashboard {
            Some(dashboard) => crate::dashboard::run(
                &handle,
                events_rx,
                recorder,
                dashboard,
                switcher,
                network,
                environment,
            ),
            None => print_events(&handle, events_rx, recorder),
        });
        let summary = supervise(&project, plan, launchers, options, events_tx, commands_rx).await;
        control.abort();
        drop(commands_tx);
        if let Ok(recorder) = printer.await {
            recorder.finish();
        }
        summary
    })?;
    let restarts: Vec<String> = summary
        .restarts
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(node, n)| format!("{node} restarted {n}×"))
        .collect();
    if !restarts.is_empty() {
        eprintln!("mecha10: {}", restarts.join(", "));
    }
    // The rest ran to the end, but a node that could not run makes the run a failure: a
    // script or CI job running `dev --for` must not pass with a node missing.
    for (node, message) in &summary.config_failed {
        eprintln!("mecha10: {node} failed on its config and was not restarted:");
        for line in message.lines() {
            eprintln!("  {line}");
        }
    }
    let mut failures = Vec::new();
    if !summary.config_failed.is_empty() {
        let names: Vec<&str> = summary.config_failed.keys().map(String::as_str).collect();
        failures.push(format!(
            "node(s) failed on their config: {}",
            names.join(", ")
        ));
    }
    if !summary.gave_up.is_empty() {
        let names: Vec<&str> = summary.gave_up.keys().map(String::as_str).collect();
        failures.push(format!("node(s) gave up: {}", names.join(", ")));
    }
    if !failures.is_empty() {
        anyhow::bail!("{}", failures.join("; "));
    }
    Ok(())
}

fn print_plan(project: &Project, plan: &RunPlan, flavor: Flavor) {
    let what = match flavor {
        Flavor::Dev => "dev",
        Flavor::Robot => "run",
    };
    eprintln!(
        "mecha10 {what}: project `{}`, mode `{}`, environment `{}`, {} node(s); logs in {}",
        project.config.name,
        plan.mode,
        plan.environment,
        plan.nodes.len(),
        project.logs_dir().display()
    );
    for node in &plan.nodes {
        let mut config = node
            .config
            .as_ref()
            .map(|c| format!("{} ({})", c.file.display(), c.section))
            .unwrap_or_else(|| "defaults".to_string());
        // The bridge's world comes from the project's simulation file, not a node config.
        let simulation = project
            .root
            .join(mecha10_nodes::simulation_bridge::SIMULATION_CONFIG);
        if node.node.to_string() == "@mecha10/simulation-bridge" && simulation.is_file() {
            config = format!(
                "{config}; simulation: {} ({})",
                mecha10_nodes::simulation_bridge::SIMULATION_CONFIG,
                plan.environment
            );
        }
        eprintln!("  {:<24} config: {config}", node.node.to_string());
    }
}

/// Prints the supervisor's events as lines and keeps the session file; gives the recorder
/// back at the end, to remove the file.
pub(crate) fn print_events(
    runtime: &tokio::runtime::Handle,
    mut events: EventReceiver,
    mut recorder: crate::session::Recorder,
) -> crate::session::Recorder {
    let mut out = std::io::stdout().lock();
    while let Some(event) = runtime.block_on(events.recv()) {
        recorder.observe(&event);
        let line = match event {
            SupervisorEvent::RouterUp { endpoint } => format!("[mecha10] bus router on {endpoint}"),
            SupervisorEvent::Started {
                node,
                pid,
                restarts: 0,
            } => {
                format!("[mecha10] started {node} (pid {pid})")
            }
            SupervisorEvent::Started {
                node,
                pid,
                restarts,
            } => {
                format!("[mecha10] started {node} (pid {pid}, restart {restarts})")
            }
            SupervisorEvent::Output { node, line } => format!("[{node}] {}", line.trim_start()),
            SupervisorEvent::OutputDropped { node, lines } => format!(
                "[mecha10] {node}: {} dropped (console could not keep up)",
                count(lines, "output line")
            ),
            SupervisorEvent::LogFailing {
                node,
                path,
                error,
                lost,
            } => format!(
                "[mecha10] {node}: cannot write {path}: {error}; {} lost so far",
                count(lost, "line")
            ),
            SupervisorEvent::LogRecovered { node, path, lost } => format!(
                "[mecha10] {node}: writing {path} again; {} lost in all",
                count(lost, "line")
            ),
            SupervisorEvent::LogLost {
                node,
                path,
                error,
                lost,
            } => format!(
                "[mecha10] {node}: {} lost in all; still cannot write {path}: {error}",
                count(lost, "line")
            ),
            SupervisorEvent::Exited { node, status, .. } => format!("[mecha10] {node} {status}"),
            SupervisorEvent::Restarting {
                node,
                restart,
                delay,
            } => format!(
                "[mecha10] restarting {node} in {:.1}s (restart {restart})",
                delay.as_secs_f64()
            ),
            SupervisorEvent::ConfigFailed { node, .. } => format!(
                "[mecha10] {node} failed on its config (exit code {}); not restarting it",
                mecha10_runtime::EXIT_CONFIG
            ),
            SupervisorEvent::GaveUp { node, reason } => {
                format!("[mecha10] not restarting {node}: {reason}")
            }
            SupervisorEvent::ModeActive { mode, .. } => format!("[mecha10] mode `{mode}` running"),
            SupervisorEvent::Stopping { reason } => format!("[mecha10] stopping: {reason}"),
            _ => continue,
        };
        // Stdout is line-buffered: each line leaves at once.
        let _ = writeln!(out, "{line}");
    }
    let _ = out.flush();
    recorder
}

/// `1 line`, `2 lines`.
fn count(n: u64, what: &str) -> String {
    if n == 1 {
        format!("1 {what}")
    } else {
        format!("{n} {what}s")
    }
}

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

/// `mecha10 build --prepare`: the framework compiled into the shared build cache, for the
/// project's toolchain when run in a project (or `--project`), else the one here.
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

pub(crate) fn list_nodes() -> anyhow::Result<()> {
    for node in mecha10_nodes::framework_nodes() {
        println!("{:<28} {}", node.qualified_name(), node.description);
    }
    Ok(())
}
