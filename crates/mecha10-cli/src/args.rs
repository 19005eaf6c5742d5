//! The command line's shape.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Mecha10: build robots in Rust.
#[derive(Debug, Parser)]
#[command(name = "mecha10", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Create a new robot project.
    Init(InitArgs),
    /// Run the project's nodes for development: build custom nodes, start every node of the
    /// mode as its own process, restart crashed ones, stop all on Ctrl-C.
    Dev(RunArgs),
    /// Run the robot: like `dev` but with release builds and no development extras.
    // `run` never draws the dashboard, so `--headless` means nothing to it: accepted (with a
    // warning) for the scripts that pass it, but not offered.
    #[command(mut_arg("headless", |a| a.hide(true)))]
    Run(RobotArgs),
    /// Build the project's custom nodes and check mecha10.json, every mode, every framework
    /// node's config, every behavior file and, with the nodes' own code, every custom node's
    /// config.
    Build(BuildArgs),
    /// Check the whole project: what `build` checks (custom nodes are built in debug to check
    /// their configs), and the topology of every mode in both environments. For CI: exits
    /// with 1 on an error, and on a topology warning with `--strict`.
    Check(crate::check::CheckArgs),
    /// Draw the static pub/sub graph of the modes from the nodes' `topics` and the behavior
    /// trees, and warn about topics that look miswired.
    Topology(crate::topology::TopologyArgs),
    /// Look at the topics of a running session or robot: list them, echo, measure, publish.
    #[command(subcommand)]
    Topics(crate::introspect::TopicsCommand),
    /// The nodes of a running session or robot, with their live state.
    #[command(subcommand)]
    Nodes(crate::introspect::NodesCommand),
    /// What the project's running session is doing: mode, bus router, nodes.
    Status(crate::introspect::StatusArgs),
    /// Switch the running `mecha10 dev` session to another mode: stop the nodes it lacks,
    /// start the ones it adds, keep the rest running.
    Mode(crate::mode::ModeArgs),
    /// Record a running session's topics into an MCAP file (Foxglove opens it), say what a
    /// recording holds (`record info FILE`), or recover a damaged one (`record recover
    /// FILE`). See docs/VISUALIZE.md.
    Record(crate::record::RecordArgs),
    /// Publish a recording's messages into a running session, byte for byte, at their
    /// recorded times (or `--rate` times as fast), on their topics or others (`--remap`).
    Replay(crate::record::ReplayArgs),
    /// Show a node's log (`logs/<node>.log`), or all of them interleaved by time; filter by
    /// text, level and time.
    Logs(crate::logs::LogsArgs),
    /// Check behavior trees (`validate`) and print them as outlines (`show`).
    #[command(subcommand)]
    Behavior(crate::behavior::BehaviorCommand),
    /// Run or list single nodes.
    #[command(subcommand)]
    Node(NodeCommand),
    /// Run the project's simulation: live in real time, or as a headless batch.
    #[command(subcommand)]
    Sim(crate::sim::SimCommand),
    /// Add a framework node: list it in mecha10.json and its mode, write its config file.
    Add(crate::add::AddArgs),
    /// Create a custom node (its crate, config and place in the workspace, mecha10.json and
    /// a mode) or a behavior tree to start from.
    #[command(subcommand)]
    New(crate::new::NewCommand),
    /// Create the project's Python environment for AI nodes: `.venv` with the packages of
    /// `requirements.txt` (onnx, onnxruntime).
    Setup(crate::setup::SetupArgs),
    /// List, download, import and quantize the ML models in `models/<name>/`; `demo` builds one
    /// offline.
    #[command(subcommand)]
    Models(crate::models::ModelsCommand),
    /// Remove the project's build outputs (its `target/` and its own files in the shared build
    /// directory), or with `--cache` what the shared build directory holds for projects that
    /// no longer exist and for other toolchains. Says how much it freed.
    Clean(crate::clean::CleanArgs),
}

#[derive(Debug, Args)]
pub(crate) struct InitArgs {
    /// Directory to create; its last component is the project's name.
    pub(crate) name: PathBuf,
    /// Write into a directory that is not empty (existing files are kept unless they are
    /// files the template writes).
    #[arg(long)]
    pub(crate) force: bool,
}

#[derive(Debug, Args)]
pub(crate) struct RunArgs {
    /// Lifecycle mode to start (default: `lifecycle.default_mode`).
    #[arg(long, short)]
    pub(crate) mode: Option<String>,
    /// Stop after this many seconds, 0.001 to 604800 (for scripts and tests).
    #[arg(long = "for", value_name = "SECONDS")]
    pub(crate) run_for: Option<mecha10_core::bounded::Interval>,
    /// Never start the interactive dashboard, even on a terminal: print every node's output
    /// prefixed with `[node]`, as without a terminal.
    #[arg(long)]
    pub(crate) headless: bool,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
    /// Serve the live web view on this port (default: mecha10.json's `web.port`, else 8710
    /// or the next free one; 0 for any free port). The URL is printed when it starts.
    #[arg(long, value_name = "PORT", conflicts_with = "no_web")]
    pub(crate) web_port: Option<u16>,
    /// Serve the web view on this address instead of 127.0.0.1, e.g. 0.0.0.0 to reach it from
    /// another machine. Any address other than loopback makes the view require the token
    /// printed in its URL.
    #[arg(long, value_name = "ADDR", conflicts_with = "no_web")]
    pub(crate) web_listen: Option<std::net::IpAddr>,
    /// Serve no web view.
    #[arg(long)]
    pub(crate) no_web: bool,
    /// Speak Foxglove's WebSocket protocol on 127.0.0.1:PORT (default 8765, what Foxglove's
    /// "Open connection" offers), with every topic in the shapes `mecha10 record` writes; its
    /// Teleop panel drives through teleop's keyboard source.
    #[arg(long, value_name = "PORT", num_args = 0..=1, default_missing_value = "8765")]
    pub(crate) foxglove: Option<u16>,
    /// With --foxglove: also take connections from pages of this Origin (e.g. a self-hosted
    /// Foxglove); Foxglove's own and tools without an Origin are always taken. Repeatable.
    #[arg(long = "foxglove-origin", value_name = "ORIGIN", requires = "foxglove")]
    pub(crate) foxglove_origins: Vec<String>,
    /// Record every topic of the session, from when its bus is up until it stops, into FILE
    /// (default: `recordings/<UTC time>.mcap` in the project), as `mecha10 record --all`
    /// does; its summary is printed at the end.
    #[arg(long, value_name = "FILE", num_args = 0..=1)]
    pub(crate) record: Option<Option<PathBuf>>,
    /// With --record: start a new file once the current one holds this many megabytes, as
    /// `mecha10 record --split-size` does.
    #[arg(long, value_name = "MB", requires = "record", value_parser = crate::record::parse_megabytes)]
    pub(crate) record_split_size: Option<u64>,
    /// With --record: start a new file once the current one's messages span SECS seconds, as
    /// `mecha10 record --split-duration` does.
    #[arg(long, value_name = "SECS", requires = "record")]
    pub(crate) record_split_duration: Option<mecha10_core::bounded::Interval>,
    /// The nodes' clock: `wall`, or `bus` to live by the recorded time that
    /// `mecha10 replay --clock` publishes on `/clock` (ROS 2's `use_sim_time`): time starts at
    /// 0 with the first `/clock` message and stands still without one.
    #[arg(long, value_enum, default_value_t = NodeClock::Wall)]
    pub(crate) clock: NodeClock,
}

/// `--clock`: which clock the nodes' contexts have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum NodeClock {
    // The machine's. (No doc comments here: they would turn `--help` into its long form.)
    Wall,
    // A replay's `/clock`.
    Bus,
}

#[derive(Debug, Args)]
pub(crate) struct RobotArgs {
    #[command(flatten)]
    pub(crate) run: RunArgs,
    /// Build custom nodes without optimisations (faster to build, slower to run), as
    /// `mecha10 build --debug` does.
    #[arg(long)]
    pub(crate) debug: bool,
}

#[derive(Debug, Args)]
pub(crate) struct BuildArgs {
    /// Build custom nodes without optimisations (faster to build, slower to run). With
    /// `--prepare`: prepare only the debug builds that `mecha10 dev` makes.
    #[arg(long)]
    pub(crate) debug: bool,
    /// Compile the framework once, in advance, into the build directory all your projects share
    /// (for `mecha10 dev`'s debug builds, and the release ones of `mecha10 build` and the robot
    /// binary), so a project's first build compiles only its own crates. Needs no project.
    #[arg(long)]
    pub(crate) prepare: bool,
    /// The project directory.
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
pub(crate) enum NodeCommand {
    /// Run one framework node in this process, configured from the project here
    /// (this is what `mecha10 dev` starts for each framework node).
    Run {
        /// The node, e.g. `@mecha10/speaker`.
        node: String,
    },
    /// List the framework nodes.
    List,
}
