//! `mecha10 sim eval`: a behavior over many seeds, headless, in parallel, summed up with
//! intervals (docs/SIMULATION.md, "Evaluating over many seeds").
//!
//! Episode `s` is `mecha10 sim run --headless --seed s` of the same behavior and duration: the
//! seed is the world's noise seed and seeds every `wander` without a seed of its own, so
//! `sim run --seed s` replays it exactly (the same `trajectory_hash`). The summary is computed
//! from the episodes alone, with no wall-clock time in it, so an evaluation gives the same
//! summary every time.

mod stats;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use mecha10_behavior_runtime::LoadError;
use mecha10_core::bounded::Interval;
use mecha10_core::config::Environment;
use mecha10_nodes::sim_batch;
use mecha10_nodes::simulation_bridge::SimulationSetup;
use mecha10_runtime::{Episode, EpisodePlan};
use serde_json::{json, Value};

use crate::node_host::{has_project_actions, NodeHost};
use crate::report::UsageError;

/// `mecha10 sim eval`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub(crate) struct SimEvalArgs {
    #[command(subcommand)]
    command: Option<EvalCommand>,
    /// The seeds: `A..B` (A to B-1, as Rust writes ranges) or `A..=B` (B included).
    #[arg(long, value_name = "A..B", value_parser = parse_seeds, required = true)]
    seeds: Option<Seeds>,
    /// Run only the K-th of N slices of the seeds (1 to N), each with its `--out` DIR, for a
    /// CI matrix or a cluster's array job; `mecha10 sim eval merge` sums the slices up.
    #[arg(long, value_name = "K/N", value_parser = parse_shard, requires = "out")]
    shard: Option<Shard>,
    /// The behavior, `behaviors/<NAME>.json` (default: the behavior executor's
    /// `behavior_name`).
    #[arg(long, value_name = "NAME")]
    behavior: Option<String>,
    /// Run two behaviors over the same seeds and compare them, episode by episode: B's
    /// difference from A with its interval, and how likely B is the better. `--min-success`
    /// then gates B. Each is a name in the behaviors directory or the path of a tree's file
    /// (`old/explore.json`: yesterday's version of it, or one with other settings).
    #[arg(long, num_args = 2, value_names = ["A", "B"], conflicts_with_all = ["behavior", "shard"])]
    compare: Vec<String>,
    /// Run the behavior under two simulation configurations over the same seeds and compare
    /// them as `--compare` does: each file is read instead of
    /// `configs/simulation/config.json` (the same format, with its `dev` and `production`
    /// sections), so that they may differ in the model, the environment, the noise, the
    /// physics rate.
    #[arg(long, num_args = 2, value_names = ["A.json", "B.json"], conflicts_with_all = ["compare", "shard"])]
    compare_configs: Vec<PathBuf>,
    /// Simulated seconds per episode.
    #[arg(long, value_name = "SECS", default_value = "60")]
    duration: Interval,
    /// Episodes run at once, 1 to 256 (default: the machine's cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    jobs: Option<u16>,
    /// Render the camera in each episode (slower; no tree of a batch reads it).
    #[arg(long)]
    camera: bool,
    #[command(flatten)]
    summary: SummaryArgs,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    project: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
enum EvalCommand {
    /// Sum up the slices of an evaluation run with `--shard K/N`, from their `--out` DIRs,
    /// into the summary one run of all the seeds gives.
    Merge {
        /// The slices' `--out` directories, every slice once.
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
        #[command(flatten)]
        summary: SummaryArgs,
        /// The project, for the arenas the contact sheet draws (default: the nearest
        /// directory with a mecha10.json; without one, `--out` gets no pictures).
        #[arg(long, value_name = "DIR")]
        project: Option<PathBuf>,
    },
}

/// Where an evaluation's summary goes, and its gate: the same for a run and a merge.
#[derive(Debug, Args)]
struct SummaryArgs {
    /// Write `episodes.jsonl` (one line per episode), `summary.json`, `summary.md`,
    /// `contact_sheet.png` (every episode's path) and `histogram.png` (of the time to the
    /// goal, or of coverage without goals) into DIR (made if missing).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print the summary as JSON instead of Markdown.
    #[arg(long)]
    json: bool,
    /// Fail (exit 1) unless the success rate's 95 % interval lies wholly at or above P (0 to
    /// 1): a CI gate. Needs goals in the environment.
    #[arg(long, value_name = "P", value_parser = parse_fraction)]
    min_success: Option<f64>,
}

/// `--shard K/N`: the K-th (1 to N) of N contiguous slices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Shard {
    index: u64,
    of: u64,
}

fn parse_shard(text: &str) -> Result<Shard, String> {
    let (k, n) = text
        .split_once('/')
        .ok_or("write K/N: the K-th of N slices, e.g. 2/4")?;
    let number = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|e| format!("`{t}` is not a count: {e}"))
    };
    let (index, of) = (number(k)?, number(n)?);
    if of == 0 || index == 0 || index > of {
        return Err(format!("{text}: K runs from 1 to N, and N from 1"));
    }
    Ok(Shard { index, of })
}

impl Seeds {
    /// The `shard`'s slice: N nearly equal contiguous slices, the first ones a seed longer.
    fn slice(self, shard: Shard) -> Seeds {
        let count = self.end - self.start;
        let (base, longer) = (count / shard.of, count % shard.of);
        let k = shard.index - 1;
        let start = self.start + k * base + k.min(longer);
        let len = base + u64::from(k < longer);
        Seeds {
            start,
            end: start + len,
        }
    }

    fn count(self) -> usize {
        (self.end - self.start) as usize
    }
}

/// A range of seeds, `start..end` (`end` excluded), not empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Seeds {
    start: u64,
    end: u64,
}

impl std::fmt::Display for Seeds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}..{}", self.start, self.end)
    }
}

/// The most episodes one evaluation runs.
const MAX_EPISODES: u64 = 100_000;

fn parse_seeds(text: &str) -> Result<Seeds, String> {
    let (a, b, inclusive) = match text.split_once("..=") {
        Some((a, b)) => (a, b, true),
        None => match text.split_once("..") {
            Some((a, b)) => (a, b, false),
            None => return Err("write a range: A..B (B not included) or A..=B".into()),
        },
    };
    let number = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|e| format!("`{t}` is not a seed (0 or more): {e}"))
    };
    let (start, last) = (number(a)?, number(b)?);
    let end = if inclusive {
        last.checked_add(1)
            .ok_or("the range ends past the last seed")?
    } else {
        last
    };
    if end <= start {
        return Err(format!(
            "{text} holds no seed: the end must come after the start (e.g. {start}..{})",
            start.saturating_add(20)
        ));
    }
    if end - start > MAX_EPISODES {
        return Err(format!(
            "{text} holds {} seeds; at most {MAX_EPISODES} in one evaluation",
            end - start
        ));
    }
    Ok(Seeds { start, end })
}

fn parse_fraction(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(p) if (0.0..=1.0).contains(&p) => Ok(p),
        Ok(p) => Err(format!("{p} is not a fraction from 0 to 1 (0.8 is 80 %)")),
        Err(e) => Err(format!("expected a fraction from 0 to 1: {e}")),
    }
}

pub(crate) fn run(args: SimEvalArgs) -> anyhow::Result<()> {
    if let Some(EvalCommand::Merge {
        dirs,
        summary,
        project,
    }) = &args.command
    {
        return merge(dirs, summary, project.clone());
    }
    let seeds = args.seeds.context("--seeds A..B is required")?;
    let slice = match args.shard {
        Some(shard) => {
            let slice = seeds.slice(shard);
            if slice.count() == 0 {
                return Err(UsageError(format!(
                    "--shard {}/{} of {seeds} holds no seed: there are fewer seeds than slices",
                    shard.index, shard.of
                ))
                .into());
            }
            slice
        }
        None => seeds,
    };
    let project = crate::project::load_project(args.project.clone())?;
    let environment = Environment::from_env()?;
    let root = project.root.as_path();
    let executor = sim_batch::executor_settings(root, environment)?;
    let behaviors_dir = root.join(&executor.behaviors_dir);
    let configured = || match &args.behavior {
        Some(name) => Ok(name.clone()),
        None => crate::sim::configured_behavior(root, environment),
    };
    // (what the summary calls it, the behavior, the simulation config)
    let wanted: Vec<(String, String, Option<PathBuf>)> =
        match (args.compare.as_slice(), args.compare_configs.as_slice()) {
            ([a, b], _) => vec![(a.clone(), a.clone(), None), (b.clone(), b.clone(), None)],
            (_, [a, b]) => {
                let behavior = configured()?;
                let mut sides = Vec::new();
                for file in [a, b] {
                    if !file.is_file() {
                        return Err(UsageError(format!(
                            "there is no simulation config {}",
                            file.display()
                        ))
                        .into());
                    }
                    let label = format!("{behavior} with {}", file.display());
                    let absolute = std::path::absolute(file)
                        .with_context(|| format!("cannot resolve {}", file.display()))?;
                    sides.push((label, behavior.clone(), Some(absolute)));
                }
                sides
            }
            _ => {
                let behavior = configured()?;
                vec![(behavior.clone(), behavior, None)]
            }
        };
    let mut sides = Vec::new();
    for (label, behavior, config) in wanted {
        let (dir, name) = behavior_source(&behaviors_dir, &behavior)?;
        let setup = SimulationSetup::load_with(root, environment, config.as_deref())?;
        sides.push(Side {
            label,
            dir,
            name,
            config,
            setup,
            in_host: false,
        });
    }
    // Loaded once before any episode, so that a mistake is told once: with the built-in
    // actions, or else in the node host, which links the crates that register the project's.
    for side in &mut sides {
        match sim_batch::load_behavior(
            &side.dir,
            &side.name,
            Some(slice.start),
            sim_batch::no_project_actions,
        ) {
            Ok(_) => {}
            Err(e) if e.downcast_ref::<LoadError>().is_some() && has_project_actions(&project)? => {
                eprintln!(
                    "mecha10: `{}` needs the project's own actions: running its episodes in the node host",
                    side.label
                );
                side.in_host = true;
            }
            Err(e) => return Err(e),
        }
    }
    let mut host = NodeHost::new(&project, false);
    // The gate is the last side's (B's, comparing).
    if let (Some(_), Some(side)) = (args.summary.min_success, sides.last()) {
        if side.setup.environment.goals.is_empty() {
            return Err(UsageError(format!(
                "--min-success needs goals: the environment `{}` has none, so no episode can succeed (add `goals` to its environment.json)",
                side.setup.environment.name
            ))
            .into());
        }
    }
    let out = args.summary.out.as_deref().map(prepare_out).transpose()?;
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        usize::from,
    );
    let count = slice.count();
    let jobs = jobs.min(count);
    let duration = args.duration.get();
    let mut results = Vec::new();
    let started = Instant::now();
    for side in &sides {
        eprintln!(
            "mecha10: evaluating `{}` over seeds {slice} ({count} episodes of {duration} s) in {jobs} job(s)",
            side.label
        );
        let plan = EpisodePlan {
            root: project.root.clone(),
            environment,
            behavior: side.name.clone(),
            behaviors_dir: (side.dir != behaviors_dir).then(|| side.dir.clone()),
            simulation_config: side.config.clone(),
            start: slice.start,
            end: slice.end,
            duration_secs: duration,
            camera: args.camera,
            jobs,
        };
        let episodes = if side.in_host {
            host.episodes(&plan)?
        } else {
            plan.run(sim_batch::no_project_actions)?
        };
        let meta = Meta {
            behavior: side.label.clone(),
            environment: side.setup.environment.name.clone(),
            has_goals: !side.setup.environment.goals.is_empty(),
            seeds: slice,
            duration,
        };
        results.push((meta, episodes));
    }
    let wall = started.elapsed().as_secs_f64();
    eprintln!(
        "mecha10: {} episodes in {wall:.1} s wall, {:.0}x real time over {jobs} job(s){}",
        count * sides.len(),
        duration * (count * sides.len()) as f64 / wall.max(1e-9),
        out.as_ref()
            .map(|d| format!("; written to {}", d.display()))
            .unwrap_or_default()
    );
    if let Some(out) = &out {
        let suffixes: &[&str] = if results.len() == 2 {
            &["-a", "-b"]
        } else {
            &[""]
        };
        for (((meta, episodes), suffix), side) in results.iter().zip(suffixes).zip(&sides) {
            write_pictures(out, &side.setup, meta, episodes, suffix)?;
        }
    }
    if let [(meta_a, a), (meta_b, b)] = results.as_slice() {
        return compare(
            meta_a,
            a,
            meta_b,
            b,
            args.summary.min_success,
            out.as_deref(),
            args.summary.json,
        );
    }
    let Some((meta, episodes)) = results.pop() else {
        anyhow::bail!("no behavior to evaluate");
    };
    let mut summary = summary(&meta, &episodes, args.summary.min_success);
    if let Some(shard) = args.shard {
        summary["shard"] = json!({
            "index": shard.index,
            "of": shard.of,
            "seeds": seeds.to_string(),
        });
    }
    let markdown = markdown(&summary);
    let files = [("episodes.jsonl", episodes.as_slice())];
    finish(
        &summary,
        &markdown,
        &files,
        out.as_deref(),
        args.summary.json,
    )
}

/// One of the (one or two) evaluations a run makes.
struct Side {
    /// What the summary calls it.
    label: String,
    /// The behavior's directory and its name there.
    dir: PathBuf,
    name: String,
    /// The simulation config read instead of the project's, if any.
    config: Option<PathBuf>,
    setup: SimulationSetup,
    /// Whether its tree needs the project's own actions, and so the node host.
    in_host: bool,
}

/// Where `behavior` is: a name in `behaviors_dir`, or a tree's file by its path (it ends in
/// `.json` or has a `/`), as its directory and its name there.
fn behavior_source(behaviors_dir: &Path, behavior: &str) -> anyhow::Result<(PathBuf, String)> {
    let is_path = behavior.ends_with(".json") || behavior.contains(std::path::MAIN_SEPARATOR);
    if !is_path {
        return Ok((behaviors_dir.to_owned(), behavior.to_owned()));
    }
    let file = Path::new(behavior);
    let name = file
        .file_name()
        .and_then(|n| n.to_str())
        .and_then(|n| n.strip_suffix(".json"))
        .filter(|n| !n.is_empty());
    let Some(name) = name else {
        return Err(UsageError(format!(
            "`{behavior}` is neither a behavior's name nor a tree's file: a file's name ends in .json"
        ))
        .into());
    };
    if !file.is_file() {
        return Err(UsageError(format!("there is no behavior file {behavior}")).into());
    }
    // Absolute, for the node host, which runs elsewhere.
    let file = std::path::absolute(file).with_context(|| format!("cannot resolve {behavior}"))?;
    let dir = file
        .parent()
        .map_or_else(|| PathBuf::from("/"), Path::to_owned);
    Ok((dir, name.to_owned()))
}

/// `--compare A B`: both summaries, and B against A seed by seed, for each metric that has a
/// better direction. `min_success` gates B.
fn compare(
    meta_a: &Meta,
    a: &[Episode],
    meta_b: &Meta,
    b: &[Episode],
    min_success: Option<f64>,
    out: Option<&Path>,
    json: bool,
) -> anyhow::Result<()> {
    let summary_a = summary(meta_a, a, None);
    let summary_b = summary(meta_b, b, min_success);
    // (name, the value of an episode, whether more is better)
    type Metric = (&'static str, fn(&Episode) -> f64, bool);
    let mut metrics: Vec<Metric> = Vec::new();
    if meta_a.has_goals {
        metrics.push((
            "success",
            |e| f64::from(u8::from(e.success == Some(true))),
            true,
        ));
    }
    metrics.push(("collisions", |e| e.collisions as f64, false));
    metrics.push(("coverage", |e| e.coverage, true));
    metrics.push(("min_clearance_m", |e| e.min_clearance_m, true));
    let mut paired = serde_json::Map::new();
    for (name, value, higher) in metrics {
        let xs: Vec<f64> = a.iter().map(value).collect();
        let ys: Vec<f64> = b.iter().map(value).collect();
        paired.insert(name.to_owned(), json!(stats::paired(&xs, &ys, higher)));
    }
    // The better of the two: by success where there are goals, else by collisions.
    let deciding = if meta_a.has_goals {
        "success"
    } else {
        "collisions"
    };
    let p_b = paired[deciding]["p_b_better"].as_f64().unwrap_or(0.5);
    let ranking = if p_b > 0.5 {
        [&meta_b.behavior, &meta_a.behavior]
    } else {
        [&meta_a.behavior, &meta_b.behavior]
    };
    let summary = json!({
        "a": summary_a,
        "b": summary_b,
        "paired": paired,
        "decided_by": deciding,
        "ranking": ranking,
        "gate": summary_b["gate"].clone(),
    });
    let mut markdown = format!(
        "# `{}` (A) against `{}` (B) over seeds {}\n\n",
        meta_a.behavior, meta_b.behavior, meta_a.seeds
    );
    markdown.push_str(
        "| metric | B − A, mean per seed | 95 % interval (paired bootstrap) | P(B better) |\n",
    );
    markdown.push_str("|---|---|---|---|\n");
    for (name, p) in &paired {
        markdown.push_str(&format!(
            "| {name} | {:+.3} | {:+.3} to {:+.3} | {:.3} |\n",
            p["mean_difference"].as_f64().unwrap_or(0.0),
            p["ci95"][0].as_f64().unwrap_or(0.0),
            p["ci95"][1].as_f64().unwrap_or(0.0),
            p["p_b_better"].as_f64().unwrap_or(0.0),
        ));
    }
    markdown.push_str(&format!(
        "\nFirst: `{}` (by {deciding})\n\n## A\n\n{}\n## B\n\n{}",
        ranking[0],
        self::markdown(&summary_a).trim_start_matches("# "),
        self::markdown(&summary_b).trim_start_matches("# "),
    ));
    let files = [("episodes-a.jsonl", a), ("episodes-b.jsonl", b)];
    finish(&summary, &markdown, &files, out, json)
}

/// Writes the episodes and `summary` into `out`, if given, and prints `summary`; then fails
/// if its gate did.
/// `files` names each list of episodes' file in `out`.
fn finish(
    summary: &Value,
    markdown: &str,
    files: &[(&str, &[Episode])],
    out: Option<&Path>,
    json: bool,
) -> anyhow::Result<()> {
    if let Some(out) = out {
        write_out(out, files, summary, markdown)?;
    }
    if json {
        println!("{}", serde_json::to_string_pretty(summary)?);
    } else {
        print!("{markdown}");
    }
    gate(summary)
}

/// Fails if `summary`'s gate did.
fn gate(summary: &Value) -> anyhow::Result<()> {
    if let Some(gate) = summary.get("gate").filter(|g| !g.is_null()) {
        if gate["passed"] != true {
            anyhow::bail!(
                "the success rate's 95 % interval starts at {:.3}, below --min-success {}",
                gate["lower_bound"].as_f64().unwrap_or(0.0),
                gate["min_success"]
            );
        }
    }
    Ok(())
}

fn episode_lines(episodes: &[Episode]) -> anyhow::Result<String> {
    let mut lines = String::new();
    for episode in episodes {
        lines.push_str(&serde_json::to_string(episode)?);
        lines.push('\n');
    }
    Ok(lines)
}

/// What a summary says of the evaluation beside its episodes.
#[derive(Debug, Clone, PartialEq)]
struct Meta {
    behavior: String,
    environment: String,
    has_goals: bool,
    seeds: Seeds,
    duration: f64,
}

/// `mecha10 sim eval merge`: the slices' episodes, checked to be one evaluation's, every
/// seed once, summed up as one run of them all would be.
fn merge(dirs: &[PathBuf], args: &SummaryArgs, project: Option<PathBuf>) -> anyhow::Result<()> {
    let (out, json, min_success) = (args.out.as_deref(), args.json, args.min_success);
    let mut meta: Option<(Meta, u64, PathBuf)> = None;
    let mut slices = std::collections::BTreeSet::new();
    let mut episodes: Vec<Episode> = Vec::new();
    for dir in dirs {
        let file = dir.join("summary.json");
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("cannot read {}", file.display()))?;
        let summary: Value = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a summary", file.display()))?;
        let shard = &summary["shard"];
        let field = |v: &Value, name: &str| -> anyhow::Result<String> {
            v.as_str().map(str::to_owned).ok_or_else(|| {
                anyhow::anyhow!("{}: `{name}` is missing or not a string", file.display())
            })
        };
        if shard.is_null() {
            anyhow::bail!(
                "{} is not a slice: it has no `shard` (run the slices with --shard K/N)",
                file.display()
            );
        }
        let seeds = parse_seeds(&field(&shard["seeds"], "shard.seeds")?)
            .map_err(|e| anyhow::anyhow!("{}: shard.seeds: {e}", file.display()))?;
        let (index, of) = match (shard["index"].as_u64(), shard["of"].as_u64()) {
            (Some(k), Some(n)) if k >= 1 && k <= n => (k, n),
            _ => anyhow::bail!("{}: `shard` has no K/N", file.display()),
        };
        let this = Meta {
            behavior: field(&summary["behavior"], "behavior")?,
            environment: field(&summary["environment"], "environment")?,
            has_goals: !summary["success"].is_null(),
            seeds,
            duration: summary["duration_s"].as_f64().unwrap_or(f64::NAN),
        };
        match &meta {
            None => meta = Some((this.clone(), of, dir.clone())),
            Some((first, first_of, first_dir)) => {
                if *first != this || *first_of != of {
                    anyhow::bail!(
                        "{} and {} are slices of different evaluations: {:?} of {first_of} against {:?} of {of}",
                        first_dir.display(),
                        dir.display(),
                        first,
                        this
                    );
                }
            }
        }
        if !slices.insert(index) {
            anyhow::bail!(
                "slice {index}/{of} is given twice (again in {})",
                dir.display()
            );
        }
        let expected = seeds.slice(Shard { index, of });
        let lines = dir.join("episodes.jsonl");
        let text = std::fs::read_to_string(&lines)
            .with_context(|| format!("cannot read {}", lines.display()))?;
        let mut count = 0;
        for (n, line) in text.lines().enumerate() {
            let episode: Episode = serde_json::from_str(line)
                .with_context(|| format!("{}:{}: not an episode", lines.display(), n + 1))?;
            if !(expected.start..expected.end).contains(&episode.seed) {
                anyhow::bail!(
                    "{}:{}: seed {} is not in slice {index}/{of}, {expected}",
                    lines.display(),
                    n + 1,
                    episode.seed
                );
            }
            episodes.push(episode);
            count += 1;
        }
        if count != expected.count() {
            anyhow::bail!(
                "{} holds {count} episodes; slice {index}/{of} has {}",
                lines.display(),
                expected.count()
            );
        }
    }
    let Some((meta, of, _)) = meta else {
        anyhow::bail!("no slices to merge");
    };
    let missing: Vec<String> = (1..=of)
        .filter(|k| !slices.contains(k))
        .map(|k| format!("{k}/{of}"))
        .collect();
    if !missing.is_empty() {
        anyhow::bail!("slice(s) {} are missing", missing.join(", "));
    }
    episodes.sort_by_key(|e| e.seed);
    if episodes.windows(2).any(|w| w[0].seed == w[1].seed) {
        anyhow::bail!("a seed appears twice among the slices");
    }
    if min_success.is_some() && !meta.has_goals {
        return Err(UsageError(format!(
            "--min-success needs goals: the environment `{}` has none",
            meta.environment
        ))
        .into());
    }
    let summary = summary(&meta, &episodes, min_success);
    if let Some(out) = out {
        prepare_out(out)?;
        let setup = crate::project::load_project(project)
            .and_then(|project| SimulationSetup::load(&project.root, Environment::from_env()?));
        match setup {
            Ok(setup) => write_pictures(out, &setup, &meta, &episodes, "")?,
            Err(e) => eprintln!(
                "mecha10: no contact sheet or histogram: the project's arena cannot be read ({e:#})"
            ),
        }
    }
    let markdown = markdown(&summary);
    finish(
        &summary,
        &markdown,
        &[("episodes.jsonl", &episodes)],
        out,
        json,
    )
}

/// The summary: what the episodes say, with intervals, and the gate's verdict.
fn summary(meta: &Meta, episodes: &[Episode], min_success: Option<f64>) -> Value {
    let success = meta.has_goals.then(|| {
        let successes = episodes.iter().filter(|e| e.success == Some(true)).count();
        stats::wilson(successes as u64, episodes.len() as u64)
    });
    let metric = |values: Vec<f64>| stats::spread(&values);
    let metrics = json!({
        "collisions": metric(episodes.iter().map(|e| e.collisions as f64).collect()),
        "coverage": metric(episodes.iter().map(|e| e.coverage).collect()),
        "displacement_m": metric(episodes.iter().map(|e| e.displacement_m).collect()),
        "min_clearance_m": metric(episodes.iter().map(|e| e.min_clearance_m).collect()),
        "path_length_m": metric(episodes.iter().map(|e| e.path_length_m).collect()),
        "time_to_goal_s": metric(episodes.iter().filter_map(|e| e.time_to_goal_s).collect()),
    });
    let gate = match (min_success, &success) {
        (Some(p), Some(s)) => json!({
            "min_success": p,
            "lower_bound": s.ci95[0],
            "passed": s.ci95[0] >= p,
        }),
        _ => Value::Null,
    };
    json!({
        "behavior": meta.behavior,
        "environment": meta.environment,
        "seeds": meta.seeds.to_string(),
        "episodes": episodes.len(),
        "duration_s": meta.duration,
        "success": success,
        "metrics": metrics,
        "gate": gate,
    })
}

/// The summary for people: a line on the success rate, a table of the metrics.
fn markdown(summary: &Value) -> String {
    let mut text = format!(
        "# `{}` over seeds {} ({} episodes of {} s in `{}`)\n\n",
        summary["behavior"].as_str().unwrap_or_default(),
        summary["seeds"].as_str().unwrap_or_default(),
        summary["episodes"],
        summary["duration_s"],
        summary["environment"].as_str().unwrap_or_default(),
    );
    let success = &summary["success"];
    if success.is_null() {
        text.push_str("No goals in the environment: no success rate, only the metrics.\n\n");
    } else {
        let pct = |v: &Value| v.as_f64().unwrap_or(0.0) * 100.0;
        text.push_str(&format!(
            "**Success: {} of {} ({:.1} %), 95 % interval {:.1}–{:.1} %** (Wilson)\n\n",
            success["successes"],
            success["trials"],
            pct(&success["rate"]),
            pct(&success["ci95"][0]),
            pct(&success["ci95"][1]),
        ));
    }
    text.push_str(
        "| metric | episodes | median | 95 % interval (bootstrap) | mean | min | max |\n",
    );
    text.push_str("|---|---|---|---|---|---|---|\n");
    if let Some(metrics) = summary["metrics"].as_object() {
        for (name, m) in metrics {
            if m.is_null() {
                text.push_str(&format!("| {name} | 0 | – | – | – | – | – |\n"));
                continue;
            }
            let f = |v: &Value| format!("{:.3}", v.as_f64().unwrap_or(0.0));
            text.push_str(&format!(
                "| {name} | {} | {} | {}–{} | {} | {} | {} |\n",
                m["n"],
                f(&m["median"]),
                f(&m["ci95"][0]),
                f(&m["ci95"][1]),
                f(&m["mean"]),
                f(&m["min"]),
                f(&m["max"]),
            ));
        }
    }
    let gate = &summary["gate"];
    if !gate.is_null() {
        text.push_str(&format!(
            "\nGate: --min-success {} {} (the interval starts at {:.3})\n",
            gate["min_success"],
            if gate["passed"] == true {
                "passed"
            } else {
                "FAILED"
            },
            gate["lower_bound"].as_f64().unwrap_or(0.0),
        ));
    }
    text
}

/// The metric the histogram shows: the time to the goal where there are goals, else the
/// coverage; with the value of each episode that has one.
fn main_metric(meta: &Meta, episodes: &[Episode]) -> (&'static str, Vec<f64>) {
    if meta.has_goals {
        (
            "time_to_goal_s",
            episodes.iter().filter_map(|e| e.time_to_goal_s).collect(),
        )
    } else {
        ("coverage", episodes.iter().map(|e| e.coverage).collect())
    }
}

/// Draws `contact_sheet{suffix}.png` (each episode's path in its arena as the seed made it)
/// and `histogram{suffix}.png` (of the main metric) into `out`.
fn write_pictures(
    out: &Path,
    setup: &SimulationSetup,
    meta: &Meta,
    episodes: &[Episode],
    suffix: &str,
) -> anyhow::Result<()> {
    let runs: Vec<(mecha10_sim::Environment, mecha10_sim::Trace)> = episodes
        .iter()
        .map(|e| (setup.environment.randomized(e.seed).0, e.trace()))
        .collect();
    let title = format!(
        "{} over seeds {} in {}",
        meta.behavior, meta.seeds, meta.environment
    );
    let sheet = mecha10_sim::contact_sheet(&title, &setup.model, &runs)?;
    let (metric, values) = main_metric(meta, episodes);
    let histogram = mecha10_sim::histogram_png(
        &format!("{metric} of {} over seeds {}", meta.behavior, meta.seeds),
        metric,
        &values,
    )?;
    for (name, bytes) in [("contact_sheet", sheet), ("histogram", histogram)] {
        let path = out.join(format!("{name}{suffix}.png"));
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Makes `dir`, so that a path that cannot be written stops the evaluation before it runs.
fn prepare_out(dir: &Path) -> anyhow::Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    Ok(dir.to_owned())
}

fn write_out(
    dir: &Path,
    files: &[(&str, &[Episode])],
    summary: &Value,
    markdown: &str,
) -> anyhow::Result<()> {
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    for (name, episodes) in files {
        write(name, episode_lines(episodes)?)?;
    }
    write(
        "summary.json",
        format!("{}\n", serde_json::to_string_pretty(summary)?),
    )?;
    write("summary.md", markdown.to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_ranges_as_rust_writes_them() {
        assert_eq!(parse_seeds("0..20"), Ok(Seeds { start: 0, end: 20 }));
        assert_eq!(parse_seeds("5..=9"), Ok(Seeds { start: 5, end: 10 }));
        let empty = parse_seeds("5..1").unwrap_err();
        assert!(empty.contains("holds no seed"), "{empty}");
        assert!(parse_seeds("3..3").is_err());
        assert!(parse_seeds("7").unwrap_err().contains("A..B"));
        assert!(parse_seeds("-1..4").unwrap_err().contains("not a seed"));
        assert!(parse_seeds("0..200000").unwrap_err().contains("at most"));
        assert_eq!(parse_fraction("0.8"), Ok(0.8));
        assert!(parse_fraction("80").is_err());
    }

    #[test]
    fn shards_are_contiguous_slices_that_cover_the_seeds_once() {
        let seeds = Seeds { start: 10, end: 21 };
        let slices: Vec<Seeds> = (1..=4)
            .map(|index| seeds.slice(Shard { index, of: 4 }))
            .collect();
        assert_eq!(
            slices,
            [
                Seeds { start: 10, end: 13 },
                Seeds { start: 13, end: 16 },
                Seeds { start: 16, end: 19 },
                Seeds { start: 19, end: 21 },
            ]
        );
        assert_eq!(parse_shard("2/4"), Ok(Shard { index: 2, of: 4 }));
        assert!(parse_shard("0/4").is_err() && parse_shard("5/4").is_err());
        assert!(parse_shard("2").is_err() && parse_shard("1/0").is_err());
        let few = Seeds { start: 0, end: 2 };
        assert_eq!(few.slice(Shard { index: 3, of: 3 }).count(), 0);
    }
}
