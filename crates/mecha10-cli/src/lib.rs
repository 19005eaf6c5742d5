//! The `mecha10` command line.
//!
//! `main.rs` only calls [`main`]; every command is a module here. Exit codes: `0` success,
//! `1` an error in the user's project (bad config, build failure, a node that gave up),
//! `2` a usage error.
#![warn(missing_docs, unreachable_pub)]

mod add;
mod args;
mod behavior;
mod build;
mod check;
mod clean;
mod console;
mod dashboard;
mod dev;
mod foxglove;
mod init;
mod introspect;
mod log_topic;
mod logs;
mod mode;
mod models;
mod new;
mod node_host;
mod project;
#[doc(hidden)]
pub mod record;
mod report;
mod session;
mod setup;
mod sim;
mod sim_eval;
mod topology;
mod traffic;
mod venv;
mod web;

use std::process::ExitCode;

use clap::Parser;

pub use args::Cli;

/// Parses the command line and runs the command.
pub fn main() -> ExitCode {
    // Like every Unix tool: `mecha10 ... | head` ends quietly when the reader goes away,
    // instead of panicking on the failed write.
    // SAFETY: setting a signal disposition before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    run(cli)
}

/// Runs a parsed command.
pub fn run(cli: Cli) -> ExitCode {
    use args::Command;
    let result = match cli.command {
        Command::Init(a) => init::run(a),
        Command::Dev(a) => dev::run_dev(a),
        Command::Run(a) => dev::run_robot(a),
        Command::Build(a) => build::build(a),
        Command::Check(a) => check::run(a),
        Command::Topology(a) => topology::run(a),
        Command::Topics(c) => introspect::run_topics(c),
        Command::Nodes(c) => introspect::run_nodes(c),
        Command::Status(a) => introspect::run_status(a),
        Command::Mode(a) => mode::run(a),
        Command::Record(a) => record::run_record(a),
        Command::Replay(a) => record::run_replay(a),
        Command::Logs(a) => logs::run(a),
        Command::Behavior(c) => behavior::run(c),
        Command::Node(args::NodeCommand::Run { node }) => {
            return mecha10_runtime::node_process_main(&framework_entries(), &node);
        }
        Command::Node(args::NodeCommand::List) => dev::list_nodes(),
        Command::Sim(c) => sim::run(c),
        Command::Add(a) => add::run(a),
        Command::New(c) => new::run(c),
        Command::Setup(a) => setup::run(a),
        Command::Models(c) => models::run(c),
        Command::Clean(a) => clean::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => report::print_error(&e),
    }
}

fn framework_entries() -> Vec<mecha10_core::NodeEntry> {
    mecha10_nodes::framework_nodes()
        .iter()
        .map(|n| (n.entry)())
        .collect()
}
