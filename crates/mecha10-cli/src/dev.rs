//! `mecha10 dev` and `mecha10 run`: a lifecycle mode's nodes supervised until time, a
//! signal or the user ends them; and `mecha10 node list`.

use std::io::IsTerminal as _;

use anyhow::Context as _;
use mecha10_core::bounded::Interval;
use mecha10_core::config::Environment;
use mecha10_runtime::{
    build_node_host, event_channel, plan_mode, supervise, Launchers, Project, RunPlan, Summary,
    SupervisorOptions,
};
use tokio::sync::mpsc;

use crate::args::{RobotArgs, RunArgs};
use crate::project::load_project;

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

fn run_mode(args: RunArgs, flavor: Flavor, release: bool) -> anyhow::Result<()> {
    let project = load_project(args.project.clone())?;
    let environment = Environment::from_env()?;
    let plan = plan_mode(&project, args.mode.as_deref(), environment)?;
    for (node, why) in &plan.skipped {
        eprintln!("mecha10: not starting {node}: {why}");
    }
    if plan.nodes.is_empty() {
        anyhow::bail!("mode `{}` has no nodes to run", plan.mode);
    }
    let launchers = launchers(&project, &plan, release)?;
    let options = SupervisorOptions {
        run_for: args.run_for.map(Interval::duration),
        env: node_environment(&project, &plan, environment, args.clock),
        ..Default::default()
    };
    print_plan(&project, &plan, flavor);
    let summary = run_session(
        &args,
        flavor,
        project,
        plan,
        launchers,
        options,
        environment,
    )?;
    outcome(&summary)
}

/// How the supervisor starts the plan's nodes: framework nodes through this binary, custom
/// ones through the node host, built here if the plan has any.
fn launchers(project: &Project, plan: &RunPlan, release: bool) -> anyhow::Result<Launchers> {
    // Read before the (possibly minutes-long) build: if the mecha10 binary is rebuilt
    // meanwhile, its path gains a " (deleted)" suffix and framework nodes could not start.
    let mecha10_exe =
        std::env::current_exe().context("cannot find the mecha10 binary's own path")?;
    let custom = plan.custom_nodes();
    let custom_host = if custom.is_empty() {
        None
    } else {
        Some(build_node_host(project, &custom, release)?)
    };
    Ok(Launchers {
        framework: (mecha10_exe, vec!["node".into(), "run".into()]),
        custom_host,
    })
}

/// The variables every node process gets: the environment, and the topics the static
/// topology says have subscribers, whose first messages wait (bounded) for them rather than
/// go out while routes form and reach nobody.
fn node_environment(
    project: &Project,
    plan: &RunPlan,
    environment: Environment,
    clock: crate::args::NodeClock,
) -> Vec<(String, String)> {
    let mut env = vec![(
        mecha10_core::config::ENVIRONMENT_VAR.to_string(),
        environment.as_str().to_string(),
    )];
    let clock = match clock {
        crate::args::NodeClock::Wall => "wall",
        crate::args::NodeClock::Bus => "bus",
    };
    env.push((mecha10_runtime::env::CLOCK.to_string(), clock.to_string()));
    if let Ok(topics) = crate::topology::subscribed_topics(project, &plan.mode, environment) {
        if !topics.is_empty() {
            env.push((
                mecha10_messaging::env::AWAIT_SUBSCRIBERS.to_string(),
                topics.join(","),
            ));
        }
    }
    env
}

/// Supervises the plan until time, a signal or a command ends it, with the dashboard on a
/// terminal (`dev` only) or the console printer, the session file and `mecha10 mode`'s
/// switcher beside it.
/// Prints `line` once the router is up: the supervisor listens for Ctrl-C by then, so a script
/// that stops the session as soon as it sees the line stops it cleanly.
fn announce_when_up(mut router: tokio::sync::watch::Receiver<Option<String>>, line: String) {
    tokio::spawn(async move {
        if router.wait_for(Option::is_some).await.is_ok() {
            eprintln!("{line}");
        }
    });
}

fn run_session(
    args: &RunArgs,
    flavor: Flavor,
    project: Project,
    plan: RunPlan,
    launchers: Launchers,
    options: SupervisorOptions,
    environment: Environment,
) -> anyhow::Result<Summary> {
    let what = match flavor {
        Flavor::Dev => "dev",
        Flavor::Robot => "run",
    };
    // Before the session file: a FILE that cannot be written stops the session first.
    let recording = match &args.record {
        Some(file) => {
            let split = crate::record::Split {
                size: args.record_split_size,
                duration: args.record_split_duration.map(Interval::duration),
            };
            let recording =
                crate::record::SessionRecording::create(&project.root, file.as_deref(), split)?;
            eprintln!(
                "mecha10 {what}: recording into {}",
                recording.file().display()
            );
            Some(recording)
        }
        None => None,
    };
    let names: Vec<String> = plan.nodes.iter().map(|n| n.name().to_owned()).collect();
    let recorder = crate::session::Recorder::start(
        &project.root,
        what,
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
            project
                .config
                .lifecycle
                .modes
                .iter()
                .map(|(name, mode)| {
                    let nodes = mode.nodes.iter();
                    let short = nodes.map(|n| n.rsplit('/').next().unwrap_or(n).to_owned());
                    (name.clone(), short.collect())
                })
                .collect(),
        )
    });
    let mut dashboard = dashboard;
    let mut recorder = recorder;
    let network = project.config.network.clone();
    let interactive = std::io::stdout().is_terminal() && std::io::stdin().is_terminal();
    let (viewport, godot_headless) = crate::web::godot(&project.root, environment);
    let web_options = crate::web::options(
        crate::web::WebFlags {
            port: args.web_port,
            listen: args.web_listen,
            off: args.no_web,
        },
        &project.config.web,
        godot_headless,
        interactive,
    );
    let foxglove_options = args.foxglove.map(|port| crate::foxglove::FoxgloveOptions {
        port,
        origins: args.foxglove_origins.clone(),
    });
    let quiet = dashboard.is_some();
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    let summary = runtime.block_on(async move {
        let (events_tx, events_rx) = event_channel();
        // Open while the session runs: the dashboard's keys and `mecha10 mode` switch modes
        // and stop through it.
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
        let recording = recording.map(|r| r.start(network.clone(), recorder.router(), quiet));
        recorder.feed_log(crate::log_topic::LogFeed::start(
            network.clone(),
            recorder.router(),
        ));
        if let Some(options) = web_options {
            let info = crate::web::SessionInfo {
                project: project.config.name.clone(),
                command: what,
                mode: plan.mode.clone(),
                default_mode: project.default_mode().unwrap_or("dev").to_owned(),
                modes: project
                    .config
                    .lifecycle
                    .modes
                    .iter()
                    .map(|(name, mode)| (name.clone(), mode.nodes.clone()))
                    .collect(),
                environment,
                viewport,
                nodes: names.clone(),
                network: network.clone(),
                router: recorder.router(),
                switcher: switcher.clone(),
            };
            match crate::web::start(options, info).await {
                Ok(web) => {
                    let line = format!("mecha10 {what}: web view at {}", web.url);
                    match dashboard.as_mut() {
                        // Before the dashboard takes the screen, so it stays in the scrollback.
                        Some(d) => {
                            eprintln!("{line}");
                            d.web_url = Some(web.url.clone());
                        }
                        None => announce_when_up(recorder.router(), line),
                    }
                    recorder.feed_web(web.hub);
                }
                Err(e) => eprintln!("mecha10: warning: no web view: {e:#}"),
            }
        }
        if let Some(options) = foxglove_options {
            match crate::foxglove::start(options, network.clone(), recorder.router()).await {
                Ok(foxglove) => {
                    let line = format!(
                        "mecha10 {what}: Foxglove at {} (Open connection, Foxglove WebSocket)",
                        foxglove.url
                    );
                    match dashboard.as_ref() {
                        Some(_) => eprintln!("{line}"),
                        None => announce_when_up(recorder.router(), line),
                    }
                }
                Err(e) => eprintln!("mecha10: warning: no Foxglove server: {e:#}"),
            }
        }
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
            None => crate::console::print_events(&handle, events_rx, recorder),
        });
        let summary = supervise(&project, plan, launchers, options, events_tx, commands_rx).await;
        control.abort();
        drop(commands_tx);
        if let Ok(recorder) = printer.await {
            recorder.finish();
        }
        if let Some(recording) = recording {
            recording.finish().await;
        }
        summary
    })?;
    Ok(summary)
}

/// What a finished session says: its restarts, and a failure if a node could not run. The
/// rest ran to the end, but a script or CI job running `dev --for` must not pass with a node
/// missing.
fn outcome(summary: &Summary) -> anyhow::Result<()> {
    let restarts: Vec<String> = summary
        .restarts
        .iter()
        .filter(|(_, n)| **n > 0)
        .map(|(node, n)| format!("{node} restarted {n}×"))
        .collect();
    if !restarts.is_empty() {
        eprintln!("mecha10: {}", restarts.join(", "));
    }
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

pub(crate) fn list_nodes() -> anyhow::Result<()> {
    for node in mecha10_nodes::framework_nodes() {
        println!("{:<28} {}", node.qualified_name(), node.description);
    }
    Ok(())
}
