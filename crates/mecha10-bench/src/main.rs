//! `mecha10-bench <suite> [--json]`.
use std::process::ExitCode;

const USAGE: &str = "usage: mecha10-bench <pubsub|bt|sim|vision|all> [--json]\n\nPrints one JSON object per suite (pretty-printed without --json).";

/// A suite: runs and returns its one JSON object.
type Suite = fn() -> anyhow::Result<serde_json::Value>;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("__pubsub-peer") {
        return match mecha10_bench::pubsub::peer_main(&args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("mecha10-bench peer: {e:#}");
                ExitCode::from(1)
            }
        };
    }
    let json = args.iter().any(|a| a == "--json");
    let suites: Vec<&str> = args
        .iter()
        .map(String::as_str)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let [suite] = suites.as_slice() else {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    };
    let run: Vec<(&str, Suite)> = match *suite {
        "pubsub" => vec![("pubsub", mecha10_bench::pubsub::run)],
        "bt" => vec![("bt", mecha10_bench::bt::run)],
        "sim" => vec![("sim", mecha10_bench::sim::run)],
        "vision" => vec![("vision", mecha10_bench::vision::run)],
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
    for (name, suite) in run {
        match suite() {
            Ok(mut value) => {
                value["machine"] = machine();
                let text = if json {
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
    })
}
