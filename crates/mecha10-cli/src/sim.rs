//! `mecha10 sim run`: the project's simulation, live in real time or as a headless batch.
//! The work is in `mecha10_nodes::sim_batch`; this is the command line around it.

use clap::{ArgGroup, Args, Subcommand};
use mecha10_behavior_runtime::LoadError;
use mecha10_core::bounded::Interval;
use mecha10_core::config::Environment;
use mecha10_nodes::sim_batch::{self, Speed};
use mecha10_runtime::{SimExtras, SimRun};
use std::path::{Path, PathBuf};

use crate::node_host::{has_project_actions, NodeHost};
use crate::record::{self, SimRecording};
use crate::report::UsageError;

#[derive(Debug, Subcommand)]
pub(crate) enum SimCommand {
    /// Run the simulation with a behavior tree.
    ///
    /// Live (the default): the simulation bridge and the behavior tree in this process on one
    /// in-process bus, in real time, until Ctrl-C or `--duration`; the bridge logs the pose
    /// every 2 s. For the bus across processes use `mecha10 dev --mode simulation`.
    ///
    /// Headless (`--headless --duration SECS`): a batch on a simulated clock, one physics step
    /// at a time, the tree ticked at the behavior executor's `tick_rate_hz` in lockstep, as
    /// fast as the machine allows with `--speed max`; prints a JSON report (or writes it to
    /// `--report`) and with `--trajectory` draws the run as a PNG. The report's
    /// `trajectory_hash` tells two runs' paths apart to the last bit.
    ///
    /// `--record FILE` records the run's bus as MCAP (a batch's on its simulated clock).
    /// `--inputs FILE` re-simulates: the recording's commands (`/cmd_vel`, `/teleop/estop`)
    /// are fed in at their recorded times on the simulated clock, with no tree, for as long
    /// as the recording lasts; the same seed and inputs give the same trajectory_hash.
    #[command(verbatim_doc_comment)]
    Run(SimRunArgs),
    /// Run a behavior over many seeds, headless and in parallel, and sum it up.
    ///
    /// Episode S is `sim run --headless --seed S` of the same behavior and duration, which
    /// replays it exactly. Prints a Markdown summary (or `--json`): the success rate with its
    /// Wilson 95 % interval, when the environment has `goals`; the medians of collisions,
    /// coverage, displacement, minimum clearance, path length and time to goal with
    /// bootstrap 95 % intervals. `--out DIR` also writes `episodes.jsonl`, `summary.json`,
    /// `summary.md`, a contact sheet and a histogram. `--compare A B` and
    /// `--compare-configs A B` rank two trees or two configurations seed by seed.
    /// `--min-success P` fails (exit 1) when the interval's lower bound is below P: a gate
    /// for CI.
    #[command(verbatim_doc_comment)]
    Eval(crate::sim_eval::SimEvalArgs),
}

#[derive(Debug, Args)]
#[command(group(ArgGroup::new("batch").args(["headless", "inputs"]).multiple(true)))]
pub(crate) struct SimRunArgs {
    /// Run a batch on a simulated clock instead of live.
    #[arg(long, requires = "duration")]
    headless: bool,
    /// Re-simulate: feed FILE's recorded commands (`/cmd_vel`, `/teleop/estop`) in at their
    /// recorded times on the simulated clock, instead of a tree; a batch, as long as the
    /// recording unless `--duration` says.
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "behavior")]
    inputs: Option<PathBuf>,
    /// Record the run's bus into FILE (MCAP, as `mecha10 record` writes it; a batch's
    /// messages at their simulated times).
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// The behavior to run, `behaviors/<NAME>.json` (default: the behavior executor's
    /// `behavior_name`).
    #[arg(long, value_name = "NAME")]
    behavior: Option<String>,
    /// Simulated seconds to run, 0.001 to 604800 (live: stop after this long).
    #[arg(long, value_name = "SECS")]
    duration: Option<Interval>,
    /// Headless only: `max` (as fast as possible) or simulated seconds per wall-clock second
    /// (1 = real time).
    #[arg(long, value_name = "max|FACTOR", requires = "batch", value_parser = parse_speed)]
    speed: Option<Speed>,
    /// Noise seed of the world and of `wander` nodes without a seed of their own.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Headless only: write the JSON report to FILE instead of stdout.
    #[arg(long, value_name = "FILE", requires = "batch")]
    report: Option<PathBuf>,
    /// Headless only: draw the arena, the objects and the path to FILE (PNG).
    #[arg(long, value_name = "FILE", requires = "batch")]
    trajectory: Option<PathBuf>,
    /// Do not render the camera (faster; nothing is published on `/camera/rgb`).
    #[arg(long)]
    no_camera: bool,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    project: Option<PathBuf>,
}

fn parse_speed(text: &str) -> Result<Speed, String> {
    if text == "max" {
        return Ok(Speed::Max);
    }
    match text.parse::<mecha10_core::bounded::Speed>() {
        Ok(f) => f
            .factor()
            .map(Speed::Factor)
            .ok_or_else(|| "as fast as possible is written `max`, not 0".to_owned()),
        Err(why) => Err(format!("expected `max` or a factor: {why}")),
    }
}

pub(crate) fn run(command: SimCommand) -> anyhow::Result<()> {
    match command {
        SimCommand::Run(args) => run_sim(args),
        SimCommand::Eval(args) => crate::sim_eval::run(args),
    }
}

fn run_sim(args: SimRunArgs) -> anyhow::Result<()> {
    let project = crate::project::load_project(args.project.clone())?;
    let environment = Environment::from_env()?;
    let inputs = args
        .inputs
        .as_deref()
        .map(record::load_inputs)
        .transpose()?;
    let behavior = match (&args.behavior, &inputs) {
        (Some(name), _) => name.clone(),
        // A re-simulation ticks no tree.
        (None, Some(_)) => String::new(),
        (None, None) => configured_behavior(&project.root, environment)?,
    };
    let duration_secs = match (args.duration, &inputs) {
        (Some(d), _) => Some(d.get()),
        (None, Some(inputs)) => Some(resim_duration(inputs.span)?),
        (None, None) => None,
    };
    let run = SimRun {
        root: project.root.clone(),
        environment,
        behavior,
        headless: args.headless || inputs.is_some(),
        // `requires = "duration"` makes it present when headless.
        duration_secs,
        speed: match args.speed {
            None | Some(Speed::Max) => None,
            Some(Speed::Factor(f)) => Some(f),
        },
        seed: args.seed,
        report: args.report,
        trajectory: args.trajectory,
        camera: !args.no_camera,
    };
    // Made before the run, so that a path that cannot be written stops it before it starts.
    let mut recording = args
        .record
        .as_deref()
        .map(SimRecording::create)
        .transpose()?;
    let extras = SimExtras {
        inputs: inputs.as_ref().map(|i| i.messages.as_slice()),
        tap: recording.as_mut().map(|r| r as &mut dyn sim_batch::Tap),
    };
    let result = match run.run_with(sim_batch::no_project_actions, extras) {
        // A tree that does not load with the built-in actions alone may use the project's
        // own: the node host, which links the crates that register them, runs it instead.
        Err(e) if e.downcast_ref::<LoadError>().is_some() && has_project_actions(&project)? => {
            if let Some(recording) = recording.take() {
                recording.discard();
                return Err(UsageError(format!(
                    "`{}` needs the project's own actions, which only the node host runs, and the node host does not record yet: record the run with `mecha10 dev --mode simulation --record` instead",
                    run.behavior
                ))
                .into());
            }
            eprintln!(
                "mecha10: `{}` needs the project's own actions: running it in the node host",
                run.behavior
            );
            Err(NodeHost::new(&project, false).exec_sim_run(&run))
        }
        other => other,
    };
    // What was recorded stays readable, also after an error.
    if let Some(recording) = recording {
        recording.finish()?;
    }
    result
}

/// The simulated seconds a re-simulation runs without `--duration`: the recording's span,
/// which holds every input (a batch covers `[0, duration]`).
fn resim_duration(span: std::time::Duration) -> anyhow::Result<f64> {
    let secs = span.as_secs_f64();
    mecha10_core::bounded::ranges::INTERVAL
        .check(secs)
        .map_err(|why| {
            UsageError(format!(
                "the recording spans {secs} s, which is no run: {why}; give --duration SECS"
            ))
            .into()
        })
}

/// The behavior executor's `behavior_name`, for a run that names none. Its config is decoded
/// as the node decodes it, in every section: a section without `behavior_name` is reported at
/// its place in the file, as `dev` and `build` report it.
pub(crate) fn configured_behavior(root: &Path, environment: Environment) -> anyhow::Result<String> {
    let executor = sim_batch::executor_settings(root, environment)?;
    executor.behavior_name.ok_or_else(|| {
        UsageError(
            "name a behavior with --behavior NAME (the behavior executor's config names none)"
                .into(),
        )
        .into()
    })
}
