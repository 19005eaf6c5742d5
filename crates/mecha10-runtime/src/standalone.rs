//! The standalone robot binary: every node of a mode in one process, without the CLI.
//!
//! A project's `src/main.rs` (built with `--features target-robot`) calls [`robot_main`]. Nodes
//! run as tasks on one bus; a node that fails or panics is restarted with the same backoff as
//! under `mecha10 dev`, and the others keep running. (A node that aborts the process takes the
//! process down: that is the price of one binary, and why `mecha10 dev` uses processes.)

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use mecha10_core::config::Environment;
use mecha10_core::{Clock, NodeEntry, NodeLaunch};
use mecha10_messaging::Bus;
use tokio::sync::watch;

use crate::node_process::{init_logging, render, stop_signal};
use crate::plan::{plan_mode, NodeKind, NodePlan};
use crate::project::Project;
use crate::supervisor::SupervisorOptions;

const USAGE: &str = "usage: {bin} <command>\n\ncommands:\n  run [--mode MODE] [--for SECONDS]   start every node of the mode (default: the project's default mode)\n  list                                 list the nodes of every mode and whether this binary has them\n  info                                 show the project's name, modes and environment\n\nThe project directory is MECHA10_PROJECT_ROOT, else the current directory or its nearest parent with a mecha10.json.";

/// Runs the robot binary's command line; its custom nodes are those the library crates
/// `linked_crates` register (`mecha10_core::registered_nodes`), `unlinked` the enabled
/// custom nodes that are not linked in (name, path). `mecha10-build` generates both lists.
pub fn robot_main(binary: &str, linked_crates: &[&str], unlinked: &[(&str, &str)]) -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = USAGE.replace("{bin}", binary);
    let Some(command) = args.first() else {
        eprintln!("{usage}");
        return ExitCode::from(2);
    };
    let project =
        match project_root().and_then(|root| Project::discover(&root).map_err(|e| render(&e))) {
            Ok(p) => p,
            Err(message) => {
                eprintln!("{message}");
                return ExitCode::from(1);
            }
        };
    let custom = match mecha10_core::registered_nodes(linked_crates) {
        Ok(entries) => entries,
        Err(e) => {
            eprintln!("mecha10: {e}");
            return ExitCode::from(1);
        }
    };
    match command.as_str() {
        "run" => run(&project, &custom, &args[1..]),
        "list" => list(&project, &custom, unlinked),
        "info" => info(&project, &custom),
        "-h" | "--help" | "help" => {
            println!("{usage}");
            ExitCode::SUCCESS
        }
        other => {
            eprintln!("{binary}: unknown command `{other}`\n\n{usage}");
            ExitCode::from(2)
        }
    }
}

fn project_root() -> Result<PathBuf, String> {
    match std::env::var_os(crate::node_process::env::PROJECT_ROOT) {
        Some(p) => Ok(PathBuf::from(p)),
        None => std::env::current_dir()
            .map_err(|e| format!("mecha10: cannot read the current directory: {e}")),
    }
}

fn info(project: &Project, custom: &[NodeEntry]) -> ExitCode {
    let environment = Environment::from_env()
        .map(|e| e.to_string())
        .unwrap_or_else(|e| e.to_string());
    println!(
        "project:     {} {}",
        project.config.name, project.config.version
    );
    println!("root:        {}", project.root.display());
    println!("environment: {environment}");
    println!(
        "default mode: {}",
        project.default_mode().unwrap_or("(none)")
    );
    for (name, mode) in &project.config.lifecycle.modes {
        println!("mode {name}: {}", mode.nodes.join(", "));
    }
    let framework: Vec<_> = mecha10_nodes::framework_nodes()
        .iter()
        .map(|n| n.name)
        .collect();
    println!("framework nodes in this binary: {}", framework.join(", "));
    let names: Vec<_> = custom.iter().map(|e| e.name).collect();
    println!(
        "custom nodes in this binary: {}",
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    );
    ExitCode::SUCCESS
}

fn list(project: &Project, custom: &[NodeEntry], unlinked: &[(&str, &str)]) -> ExitCode {
    for (mode, spec) in &project.config.lifecycle.modes {
        println!("{mode}:");
        for node in &spec.nodes {
            let short = mecha10_project::layout::log_name(node);
            let status = if node.starts_with("@mecha10/") {
                if mecha10_nodes::framework_node(short).is_some() {
                    "framework"
                } else {
                    "unknown framework node"
                }
            } else if custom.iter().any(|e| e.name == short) {
                "custom, linked"
            } else if project.custom_node(short).is_some_and(|c| !c.enabled) {
                "custom, disabled"
            } else {
                "custom, NOT linked into this binary"
            };
            println!("  {node:<32} {status}");
        }
    }
    for (name, path) in unlinked {
        println!("note: `{name}` is enabled but not a dependency of this crate; add `{name} = {{ path = \"{path}\" }}` under [dependencies] in Cargo.toml");
    }
    ExitCode::SUCCESS
}

fn run(project: &Project, custom: &[NodeEntry], args: &[String]) -> ExitCode {
    let mut mode = None;
    let mut run_for = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match (a.as_str(), it.clone().next()) {
            ("--mode", Some(m)) => {
                mode = Some(m.clone());
                it.next();
            }
            ("--for", Some(s)) => match s.parse::<f64>() {
                Ok(v) if v > 0.0 && v.is_finite() => {
                    run_for = Some(Duration::from_secs_f64(v));
                    it.next();
                }
                _ => {
                    eprintln!("mecha10: --for takes a positive number of seconds, got `{s}`");
                    return ExitCode::from(2);
                }
            },
            (other, _) => {
                eprintln!("mecha10: unexpected argument `{other}` (run takes --mode MODE and --for SECONDS)");
                return ExitCode::from(2);
            }
        }
    }
    init_logging();
    let environment = match Environment::from_env() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("mecha10: {e}");
            return ExitCode::from(1);
        }
    };
    let plan = match plan_mode(project, mode.as_deref(), environment) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{}", render(&e));
            return ExitCode::from(1);
        }
    };
    let mut runnable = Vec::new();
    for node in plan.nodes {
        let entry = match &node.kind {
            NodeKind::Framework(f) => Some((f.entry)()),
            NodeKind::Custom(_) => custom.iter().find(|e| e.name == node.name()).copied(),
        };
        match entry {
            Some(e) => runnable.push((node, e)),
            None => {
                eprintln!("mecha10: custom node `{}` is not linked into this binary; add it under [dependencies] in Cargo.toml and rebuild", node.name());
                return ExitCode::from(1);
            }
        }
    }
    let runtime = match tokio::runtime::Runtime::new() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("mecha10: cannot start the async runtime: {e}");
            return ExitCode::from(1);
        }
    };
    runtime.block_on(run_in_process(project, runnable, run_for))
}

async fn run_in_process(
    project: &Project,
    nodes: Vec<(NodePlan, NodeEntry)>,
    run_for: Option<Duration>,
) -> ExitCode {
    let bus = match Bus::connect(&project.config.network).await {
        Ok(b) => b,
        Err(e) => {
            eprintln!("mecha10: cannot join the bus: {e}");
            return ExitCode::from(1);
        }
    };
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut tasks = Vec::new();
    let mut counted = Vec::new();
    for (plan, entry) in nodes {
        tracing::info!("starting {}", plan.node);
        let name = plan.name().to_string();
        let traffic = mecha10_core::Traffic::default();
        counted.push(traffic.clone());
        let task = tokio::spawn(keep_in_process(
            plan,
            entry,
            bus.clone(),
            stop_rx.clone(),
            traffic,
        ));
        tasks.push((name, task));
    }
    let _answering = crate::traffic::serve(&bus, counted).await;
    let until = async {
        match run_for {
            Some(d) => tokio::time::sleep(d).await,
            None => std::future::pending().await,
        }
    };
    tokio::select! {
        _ = until => tracing::info!("time is up"),
        signal = stop_signal() => tracing::info!("received {signal}, stopping"),
    }
    let _ = stop_tx.send(true);
    let mut config_failed = Vec::new();
    for (name, task) in tasks {
        if let Ok(Ok(Some(message))) =
            tokio::time::timeout(crate::node_process::STOP_GRACE, task).await
        {
            config_failed.push((name, message));
        }
    }
    let _ = tokio::time::timeout(Duration::from_millis(500), bus.close()).await;
    if config_failed.is_empty() {
        return ExitCode::SUCCESS;
    }
    // The others ran to the end, but a robot missing a node is not a successful run.
    for (name, message) in &config_failed {
        eprintln!("mecha10: {name} failed on its config and was not restarted:");
        for line in message.lines() {
            eprintln!("  {line}");
        }
    }
    let names: Vec<&str> = config_failed.iter().map(|(n, _)| n.as_str()).collect();
    eprintln!(
        "mecha10: node(s) failed on their config: {}",
        names.join(", ")
    );
    ExitCode::from(1)
}

/// Runs one node until told to stop, restarting it when it fails; returns the message of its
/// config error if that is why it stopped.
async fn keep_in_process(
    plan: NodePlan,
    entry: NodeEntry,
    bus: Bus,
    mut stop: watch::Receiver<bool>,
    traffic: mecha10_core::Traffic,
) -> Option<String> {
    let options = SupervisorOptions::default();
    let mut restarts = 0u32;
    let mut crashes_in_a_row = 0u32;
    loop {
        let started = std::time::Instant::now();
        let launch = NodeLaunch {
            config: plan.config.as_ref().map(|c| c.value()).unwrap_or_default(),
            config_source: plan.config.clone(),
            bus: bus.clone(),
            clock: Clock::wall(),
            shutdown: stop.clone(),
            traffic: traffic.clone(),
        };
        // Every node shares this process's log: its lines carry the node's name.
        let span = tracing::info_span!("node", name = %plan.name());
        let outcome =
            tokio::spawn(tracing::Instrument::instrument((entry.run)(launch), span)).await;
        if *stop.borrow() {
            return None;
        }
        match outcome {
            Ok(Ok(())) => {
                tracing::info!("{} finished", plan.node);
                return None;
            }
            Ok(Err(e)) => {
                if let Some(c) = mecha10_core::config_error(&e) {
                    // Restarting cannot fix a config; say so once and leave the node stopped.
                    let message = c.render();
                    tracing::error!(
                        "{} has a bad config and is not restarted: {message}",
                        plan.node
                    );
                    return Some(message);
                }
                tracing::error!("{} failed: {e:#}", plan.node);
            }
            Err(panic) => tracing::error!("{} panicked: {panic}", plan.node),
        }
        restarts += 1;
        if started.elapsed() >= options.healthy_after {
            crashes_in_a_row = 0;
        }
        crashes_in_a_row += 1;
        let delay = crate::supervisor::backoff(&options, crashes_in_a_row);
        tracing::warn!(
            "restarting {} in {:.1}s (restart {restarts})",
            plan.node,
            delay.as_secs_f64()
        );
        tokio::select! {
            _ = tokio::time::sleep(delay) => {}
            _ = stop.wait_for(|s| *s) => return None,
        }
    }
}
