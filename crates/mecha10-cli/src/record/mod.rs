//! `mecha10 record` and `mecha10 replay`: a running session's messages into an MCAP file and
//! back onto the bus (docs/VISUALIZE.md).
//!
//! - `format`: the file's layout (profile, channels, schemas, message headers);
//! - `shape`: what each bus message becomes in the file (Foxglove's shapes where it has
//!   one), and the payload a recorded message gives back;
//! - `schema`, `foxglove`: the channels' JSON Schemas, ours and Foxglove's; `validate`
//!   checks a message against ours;
//! - `writer`: the recorder's side of it, with the counts it reports;
//! - `reader`: reading any prefix of a file, naming the offset of the damage;
//! - `replay`: publishing a file's messages at their recorded times.

mod format;
mod foxglove;
mod reader;
mod replay;
mod schema;
mod shape;
mod validate;
mod writer;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;
use clap::{Args, Subcommand, ValueEnum};
use mecha10_core::bounded::Interval;
use mecha10_messaging::{QueueOptions, TopicPath, TopicPattern};
use serde_json::{json, Value};

use crate::introspect::{self, BusArgs};
use format::ChannelKey;
use writer::{RecordingWriter, TopicCounts};

pub(crate) use replay::{run_replay, ReplayArgs};

/// How often the recorder writes its chunk out, at least: what a `kill -9` can lose.
const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// `mecha10 record`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub(crate) struct RecordArgs {
    #[command(subcommand)]
    command: Option<RecordCommand>,
    /// Topics to record, or patterns such as `/sensors/*`.
    #[arg(value_name = "TOPIC")]
    topics: Vec<String>,
    /// Record every topic.
    #[arg(long, conflicts_with = "topics")]
    all: bool,
    /// Also record the topics this regular expression matches.
    #[arg(short = 'e', long = "regex", value_name = "REGEX")]
    regex: Option<String>,
    /// Leave out the topics this regular expression matches.
    #[arg(short = 'x', long = "exclude", value_name = "REGEX")]
    exclude: Option<String>,
    /// The MCAP file to write (replaced if it exists).
    #[arg(short = 'o', long = "output", value_name = "FILE", required = true)]
    output: Option<PathBuf>,
    /// Stop after this many seconds, 0.001 to 604800 (default: until Ctrl-C).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<Interval>,
    /// How chunks are compressed: `none` writes larger files with the least CPU.
    #[arg(long, value_enum, default_value_t = Compression::Zstd)]
    compression: Compression,
    #[command(flatten)]
    bus: BusArgs,
}

#[derive(Debug, Subcommand)]
enum RecordCommand {
    /// What a recording holds: topics, schemas, message counts, duration, size. Reads a
    /// damaged or unfinished file as far as it can, and says where the damage is.
    Info {
        /// The MCAP file.
        file: PathBuf,
        /// One JSON document instead of a table.
        #[arg(long)]
        json: bool,
    },
}

/// Chunk compression. (lz4, which the issue names too, is not built in: the `mcap` crate's
/// lz4 binds the C library.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Compression {
    Zstd,
    None,
}

pub(crate) fn run_record(args: RecordArgs) -> anyhow::Result<()> {
    if let Some(RecordCommand::Info { file, json }) = args.command {
        return info(&file, json);
    }
    let filter = TopicFilter::new(&args)?;
    let output = args.output.clone().context("-o FILE is required")?;
    let compression = match args.compression {
        Compression::Zstd => Some(mcap::Compression::Zstd),
        Compression::None => None,
    };
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(record(
        &args.bus,
        filter,
        &output,
        compression,
        args.duration.map(Interval::duration),
    ))
}

/// Which topics to record.
struct TopicFilter {
    all: bool,
    patterns: Vec<TopicPattern>,
    include: Option<regex::Regex>,
    exclude: Option<regex::Regex>,
}

impl TopicFilter {
    fn new(args: &RecordArgs) -> anyhow::Result<Self> {
        let regex = |flag: &str, text: &Option<String>| -> anyhow::Result<Option<regex::Regex>> {
            text.as_deref()
                .map(|t| {
                    regex::Regex::new(t).map_err(|e| {
                        anyhow::anyhow!("{flag} {t:?} is not a regular expression: {e}")
                    })
                })
                .transpose()
        };
        let patterns = args
            .topics
            .iter()
            .map(|t| TopicPattern::new(t).map_err(|e| anyhow::anyhow!("{e}")))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let include = regex("-e", &args.regex)?;
        if !args.all && patterns.is_empty() && include.is_none() {
            anyhow::bail!(
                "say what to record: topics, `--all`, or `-e REGEX`\n  = hint: mecha10 record --all -o run.mcap"
            );
        }
        Ok(Self {
            all: args.all,
            patterns,
            include,
            exclude: regex("-x", &args.exclude)?,
        })
    }

    fn wants(&self, topic: &TopicPath) -> bool {
        let name = topic.as_str();
        let chosen = self.all
            || self.patterns.iter().any(|p| p.matches(topic))
            || self.include.as_ref().is_some_and(|r| r.is_match(name));
        chosen && !self.exclude.as_ref().is_some_and(|r| r.is_match(name))
    }
}

async fn record(
    bus_args: &BusArgs,
    filter: TopicFilter,
    output: &Path,
    compression: Option<mcap::Compression>,
    duration: Option<Duration>,
) -> anyhow::Result<()> {
    let (bus, how) = introspect::join(bus_args).await?;
    // Best effort, with a deep queue: a slow disk costs the recording messages (counted),
    // never the publishers time.
    let sub = bus
        .subscribe_as(
            TopicPattern::new("/**").map_err(|e| anyhow::anyhow!("{e}"))?,
            QueueOptions { capacity: 1 << 14 },
            introspect::TOOL,
        )
        .await?;
    let mut file = RecordingWriter::create(output, compression)?;
    eprintln!(
        "mecha10: recording from {how} into {} (Ctrl-C to stop)",
        output.display()
    );
    let end = duration.map(|d| tokio::time::Instant::now() + d);
    let mut flush = tokio::time::interval(FLUSH_EVERY);
    // Listened for from here on: a `ctrl_c()` made afresh on each turn of the loop would miss
    // a signal that comes while a message is being written.
    let listen = |kind| tokio::signal::unix::signal(kind).context("cannot listen for signals");
    let mut interrupt = listen(tokio::signal::unix::SignalKind::interrupt())?;
    let mut terminate = listen(tokio::signal::unix::SignalKind::terminate())?;
    loop {
        let stop = crate::introspect::until(end);
        tokio::select! {
            envelope = sub.recv() => {
                let Some(envelope) = envelope else { break };
                if !filter.wants(&envelope.topic) {
                    continue;
                }
                let key = ChannelKey {
                    topic: envelope.topic.as_str().to_owned(),
                    publisher: envelope.publisher.to_string(),
                    encoding: envelope.encoding,
                };
                let payload = envelope.payload.bytes();
                if let Some(warning) = file.write(&key, envelope.seq, envelope.timestamp_ns, &payload)? {
                    eprintln!("mecha10: warning: {warning}");
                }
            }
            _ = flush.tick() => file.flush()?,
            _ = stop => break,
            _ = interrupt.recv() => break,
            _ = terminate.recv() => break,
        }
    }
    let queue_drops = sub.dropped();
    drop(sub);
    bus.close().await;
    let counts = file.finish()?;
    print_summary(output, &counts, queue_drops);
    Ok(())
}

fn print_summary(output: &Path, counts: &BTreeMap<String, TopicCounts>, queue_drops: u64) {
    let total = counts
        .values()
        .fold(TopicCounts::default(), |a, c| TopicCounts {
            messages: a.messages + c.messages,
            bytes: a.bytes + c.bytes,
            drops: a.drops + c.drops,
        });
    println!(
        "recorded {} message(s), {} byte(s), {} topic(s) into {}",
        total.messages,
        total.bytes,
        counts.len(),
        output.display()
    );
    let width = counts.keys().map(String::len).max().unwrap_or(5).max(5);
    println!(
        "{:<width$}  {:>9}  {:>11}  {:>6}",
        "TOPIC", "MESSAGES", "BYTES", "DROPS"
    );
    for (topic, c) in counts {
        println!(
            "{topic:<width$}  {:>9}  {:>11}  {:>6}",
            c.messages, c.bytes, c.drops
        );
    }
    if total.drops > 0 || queue_drops > 0 {
        println!(
            "dropped: {} message(s) missing from publishers' sequences, {queue_drops} dropped by the recorder's queue",
            total.drops
        );
    }
}

/// A topic of a file, as `record info` shows it: its channels' schemas and message
/// encodings, and its messages as the file holds them.
#[derive(Default)]
struct InfoRow<'a> {
    schemas: BTreeSet<&'a str>,
    encodings: BTreeSet<&'a str>,
    messages: u64,
    bytes: u64,
}

/// `mecha10 record info`.
fn info(file: &Path, json: bool) -> anyhow::Result<()> {
    let bytes = std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
    let scan = reader::scan(&bytes);
    let mut topics: BTreeMap<&str, InfoRow> = BTreeMap::new();
    for channel in scan.channels.values() {
        let row = topics.entry(&channel.topic).or_default();
        row.schemas
            .extend(channel.schema.as_ref().map(|s| s.name.as_str()));
        row.encodings.insert(&channel.message_encoding);
    }
    for m in &scan.messages {
        if let Some(channel) = scan.channels.get(&m.channel_id) {
            if let Some(row) = topics.get_mut(channel.topic.as_str()) {
                row.messages += 1;
                row.bytes += m.data.len() as u64;
            }
        }
    }
    let joined = |names: &BTreeSet<&str>| {
        (!names.is_empty()).then(|| names.iter().copied().collect::<Vec<_>>().join(", "))
    };
    let first = scan.messages.iter().map(|m| m.log_time).min();
    let last = scan.messages.iter().map(|m| m.log_time).max();
    let duration_s = match (first, last) {
        (Some(a), Some(b)) => (b - a) as f64 / 1e9,
        _ => 0.0,
    };
    if json {
        let doc = json!({
            "file": file.display().to_string(),
            "size_bytes": bytes.len(),
            "profile": scan.profile,
            "messages": scan.messages.len(),
            "duration_s": duration_s,
            "start_ns": first,
            "end_ns": last,
            "topics": topics.iter().map(|(topic, row)| json!({
                "topic": topic, "schema": joined(&row.schemas),
                "message_encoding": joined(&row.encodings),
                "messages": row.messages, "bytes": row.bytes,
            })).collect::<Vec<Value>>(),
            "damage": scan.damage.as_ref().map(|d| json!({"offset": d.offset, "error": d.why})),
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("file:      {}", file.display());
        println!("size:      {} bytes", bytes.len());
        println!("messages:  {}", scan.messages.len());
        println!("duration:  {duration_s:.3} s");
        let width = topics.keys().map(|t| t.len()).max().unwrap_or(5).max(5);
        println!(
            "{:<width$}  {:>9}  {:>11}  SCHEMA (ENCODING)",
            "TOPIC", "MESSAGES", "BYTES"
        );
        for (topic, row) in &topics {
            println!(
                "{topic:<width$}  {:>9}  {:>11}  {} ({})",
                row.messages,
                row.bytes,
                joined(&row.schemas).as_deref().unwrap_or("-"),
                joined(&row.encodings).unwrap_or_default(),
            );
        }
    }
    match scan.damage {
        Some(d) => Err(damage_error(file, &d, scan.messages.len())),
        None => Ok(()),
    }
}

/// The one-line error for a damaged file, after what could be read of it.
fn damage_error(file: &Path, damage: &reader::Damage, read: usize) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: damaged at offset {}: {}\n  = note: the {read} message(s) before it were read",
        file.display(),
        damage.offset,
        damage.why
    )
}
