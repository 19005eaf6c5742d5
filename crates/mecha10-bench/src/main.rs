//! `mecha10-bench <suite> [--json] [--load <threads>]`; see `mecha10_bench::bench_args`.
use std::process::ExitCode;

use mecha10_bench::bench_args::{BenchArgs, USAGE};
use mecha10_bench::load::{no_load_report, Load};

/// A suite: runs and returns its one JSON object.
type Suite = fn() -> anyhow::Result<serde_json::Value>;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(result) = mecha10_bench::child_main(&args) {
        return match result {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("mecha10-bench {}: {e:#}", args[0]);
                ExitCode::from(1)
            }
        };
    }
    let args = match BenchArgs::parse(&args) {
        Ok(args) => args,
        Err(e) => {
            eprintln!("mecha10-bench: {e}\n\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    if args.help {
        println!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    let run: Vec<(&str, Suite)> = match args.suite.as_str() {
        "pubsub" => vec![("pubsub", mecha10_bench::pubsub::run)],
        "bt" => vec![("bt", mecha10_bench::bt::run)],
        "sim" => vec![("sim", mecha10_bench::sim::run)],
        "vision" => vec![("vision", mecha10_bench::vision::run)],
        "record" => vec![("record", mecha10_bench::record::run)],
        "all" => vec![
            ("pubsub", mecha10_bench::pubsub::run),
            ("bt", mecha10_bench::bt::run),
            ("sim", mecha10_bench::sim::run),
            ("vision", mecha10_bench::vision::run),
        ],
        other => {
            eprintln!("mecha10-bench: unknown suite `{other}`\n\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let load = match args.load_threads {
        0 => None,
        threads => match Load::start(threads) {
            Ok(load) => Some(load),
            Err(e) => {
                eprintln!("mecha10-bench: {e:#}");
                return ExitCode::from(1);
            }
        },
    };
    for (name, suite) in run {
        let load_average_at_start = load_average();
        match suite() {
            Ok(mut value) => {
                value["machine"] = machine();
                value["machine"]["load_average_at_start"] = load_average_at_start;
                value["load"] = load.as_ref().map_or_else(no_load_report, Load::report);
                let text = if args.json {
                    serde_json::to_string(&value)
                } else {
                    serde_json::to_string_pretty(&value)
                };
                println!("{}", text.unwrap_or_default());
            }
            Err(e) => {
                eprintln!("mecha10-bench: {name}: {e:#}");
                return ExitCode::from(1);
            }
        }
    }
    ExitCode::SUCCESS
}

/// `/proc/loadavg`'s 1, 5 and 15 minute load averages, null where it cannot be read.
fn load_average() -> serde_json::Value {
    let averages: Option<Vec<f64>> = std::fs::read_to_string("/proc/loadavg").ok().and_then(|t| {
        t.split_whitespace()
            .take(3)
            .map(|x| x.parse().ok())
            .collect()
    });
    serde_json::json!(averages)
}

/// What the numbers were measured on.
fn machine() -> serde_json::Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    serde_json::json!({
        "cpu": cpu,
        "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0),
        "os": std::env::consts::OS,
        "load_average_at_end": load_average(),
    })
}
