//! `mecha10 record` and `mecha10 replay`: a running session's messages into an MCAP file and
//! back onto the bus (docs/VISUALIZE.md).
//!
//! - `format`: the file's layout (profile, channels, schemas, message headers);
//! - `shape`: what each bus message becomes in the file (Foxglove's shapes where it has
//!   one), and the payload a recorded message gives back;
//! - `schema`, `foxglove`: the channels' JSON Schemas, ours and Foxglove's; `validate`
//!   checks a message against ours;
//! - `writer`: the recorder's side of it, one file or a row of them (`--split-*`), with the
//!   counts it reports;
//! - `reader`: reading any prefix of a file, naming the offset of the damage; `recover`
//!   writing that prefix out as a sound file;
//! - `replay`: publishing a file's messages at their recorded times.

pub(crate) mod format;
mod foxglove;
mod reader;
mod recover;
mod replay;
mod schema;
pub(crate) mod shape;
mod sim;
mod validate;
mod writer;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;
use clap::{Args, Subcommand, ValueEnum};
use mecha10_core::bounded::Interval;
use mecha10_messaging::{
    Bus, NetworkConfig, Qos, QueueOptions, Reliability, TopicPath, TopicPattern,
};
use serde_json::{json, Value};

use crate::introspect::{self, BusArgs};
use format::ChannelKey;
use writer::{Finished, RecordingWriter, TopicCounts};

pub(crate) use writer::Split;

pub(crate) use replay::{run_replay, ReplayArgs};
pub(crate) use sim::{load_inputs, SimRecording};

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
    #[command(flatten)]
    split: SplitArgs,
    /// How chunks are compressed: `lz4` is faster and larger than `zstd`, `none` writes the
    /// largest files with the least CPU.
    #[arg(long, value_enum, default_value_t = Compression::Zstd)]
    compression: Compression,
    /// Subscribe reliably: a reliable publisher then waits for the recorder (up to its
    /// max_block) rather than lose a message to it. Best-effort publishers stay best effort,
    /// and each says so once in its node's log.
    #[arg(long)]
    reliable: bool,
    #[command(flatten)]
    bus: BusArgs,
}

/// `--split-size` and `--split-duration`, of `mecha10 record`.
#[derive(Debug, Args)]
struct SplitArgs {
    /// Start a new file once the current one holds this many megabytes (10^6 bytes, as
    /// written: compressed; e.g. 100 or 0.5). The files are FILE's name with `_000`, `_001`,
    /// ... before `.mcap`, each a complete recording.
    #[arg(long, value_name = "MB", value_parser = parse_megabytes)]
    split_size: Option<u64>,
    /// Start a new file once the current one's messages span this many seconds, 0.001 to
    /// 604800 (by their publish times). Named as with --split-size.
    #[arg(long, value_name = "SECONDS")]
    split_duration: Option<Interval>,
}

impl SplitArgs {
    fn split(&self) -> Split {
        Split {
            size: self.split_size,
            duration: self.split_duration.map(Interval::duration),
        }
    }
}

/// `--split-size MB`: bytes, at least one.
pub(crate) fn parse_megabytes(text: &str) -> Result<u64, String> {
    match text.parse::<f64>() {
        Ok(mb) if mb.is_finite() && mb * 1e6 >= 1.0 && mb <= 1e9 => Ok((mb * 1e6) as u64),
        _ => Err(format!(
            "`{text}` is not a size in megabytes from 0.000001 to 1000000000"
        )),
    }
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
    /// Make a damaged or unfinished recording (a recorder killed with `kill -9`, a full
    /// disk) a sound MCAP file again, with every message before the damage.
    Recover {
        /// The damaged MCAP file (left as it is).
        file: PathBuf,
        /// The file to write (replaced if it exists; default: FILE with `.recovered.mcap`
        /// for its `.mcap`).
        #[arg(short = 'o', long = "output", value_name = "OUT")]
        output: Option<PathBuf>,
    },
}

/// Chunk compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Compression {
    Zstd,
    Lz4,
    None,
}

pub(crate) fn run_record(args: RecordArgs) -> anyhow::Result<()> {
    match args.command {
        Some(RecordCommand::Info { file, json }) => return info(&file, json),
        Some(RecordCommand::Recover { file, output }) => {
            return recover::run(&file, output.as_deref())
        }
        None => {}
    }
    let filter = TopicFilter::new(&args)?;
    let output = args.output.clone().context("-o FILE is required")?;
    let compression = match args.compression {
        Compression::Zstd => Some(mcap::Compression::Zstd),
        Compression::Lz4 => Some(mcap::Compression::Lz4),
        Compression::None => None,
    };
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(record(
        &args.bus,
        filter,
        &output,
        compression,
        args.split.split(),
        args.duration.map(Interval::duration),
        args.reliable,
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

    /// Every topic, as `--all` says.
    fn all() -> Self {
        Self {
            all: true,
            patterns: Vec::new(),
            include: None,
            exclude: None,
        }
    }

    /// What to subscribe to: the one pattern asked for when that is all, so that the session
    /// sends the recorder nothing else (and publishers that encode only for an audience,
    /// such as the session's `/log`, have none in it); every topic otherwise, which
    /// [`TopicFilter::wants`] then sorts.
    fn subscription(&self) -> anyhow::Result<TopicPattern> {
        match self.patterns.as_slice() {
            [only] if !self.all && self.include.is_none() => Ok(only.clone()),
            _ => TopicPattern::new("/**").map_err(|e| anyhow::anyhow!("{e}")),
        }
    }

    fn wants(&self, topic: &TopicPath) -> bool {
        let name = topic.as_str();
        let chosen = self.all
            || self.patterns.iter().any(|p| p.matches(topic))
            || self.include.as_ref().is_some_and(|r| r.is_match(name));
        chosen && !self.exclude.as_ref().is_some_and(|r| r.is_match(name))
    }
}

/// What a recorder did: its files and counts, and what its queue dropped.
struct Report {
    finished: Finished,
    queue_drops: u64,
}

/// The recorder, for `mecha10 record` and `mecha10 dev --record`: records what `bus`
/// carries and `filter` wants into `file`, writing a chunk out every [`FLUSH_EVERY`], until
/// `stop` (or the bus) ends; then finishes the file, also after an error, so that what was
/// written stays readable. Each warning goes to `warn`.
async fn record_bus(
    bus: &Bus,
    filter: &TopicFilter,
    mut file: RecordingWriter,
    stop: impl std::future::Future<Output = ()>,
    warn: &mut impl FnMut(String),
    reliable: bool,
) -> anyhow::Result<Report> {
    // Best effort unless asked, with a deep queue: a slow disk costs the recording messages
    // (counted), never the publishers time.
    let mut qos = Qos::from(QueueOptions { capacity: 1 << 14 });
    if reliable {
        qos.reliability = Reliability::Reliable;
    }
    let sub = match bus
        .subscribe_as(filter.subscription()?, qos, introspect::TOOL)
        .await
    {
        Ok(sub) => sub,
        Err(e) => {
            file.finish()?;
            return Err(e.into());
        }
    };
    let mut flush = tokio::time::interval(FLUSH_EVERY);
    tokio::pin!(stop);
    let written: anyhow::Result<()> = async {
        loop {
            tokio::select! {
                envelope = sub.recv() => {
                    let Some(envelope) = envelope else { break };
                    if !filter.wants(&envelope.topic) {
                        continue;
                    }
                    if let Some(warning) = file.write_envelope(&envelope, envelope.timestamp_ns)? {
                        warn(warning);
                    }
                }
                _ = flush.tick() => file.flush()?,
                () = &mut stop => break,
            }
        }
        Ok(())
    }
    .await;
    let queue_drops = sub.dropped();
    drop(sub);
    let finished = file.finish();
    written?;
    Ok(Report {
        finished: finished?,
        queue_drops,
    })
}

async fn record(
    bus_args: &BusArgs,
    filter: TopicFilter,
    output: &Path,
    compression: Option<mcap::Compression>,
    split: Split,
    duration: Option<Duration>,
    reliable: bool,
) -> anyhow::Result<()> {
    let (bus, how) = introspect::join(bus_args).await?;
    let file = RecordingWriter::create(output, compression, split)?;
    // Listened for from here on: a `ctrl_c()` made afresh on each turn of the loop would miss
    // a signal that comes while a message is being written; and before the line below, which
    // a script may answer with a signal at once.
    let listen = |kind| tokio::signal::unix::signal(kind).context("cannot listen for signals");
    let mut interrupt = listen(tokio::signal::unix::SignalKind::interrupt())?;
    let mut terminate = listen(tokio::signal::unix::SignalKind::terminate())?;
    eprintln!(
        "mecha10: recording from {how} into {} (Ctrl-C to stop)",
        file.current_file().display()
    );
    let end = duration.map(|d| tokio::time::Instant::now() + d);
    let stop = async move {
        tokio::select! {
            _ = introspect::until(end) => {}
            _ = interrupt.recv() => {}
            _ = terminate.recv() => {}
        }
    };
    let report = record_bus(
        &bus,
        &filter,
        file,
        stop,
        &mut |warning| eprintln!("mecha10: warning: {warning}"),
        reliable,
    )
    .await;
    bus.close().await;
    let report = report?;
    print_summary(&mut std::io::stdout(), output, &report);
    Ok(())
}

/// `mecha10 dev --record` and `mecha10 run --record`, before the session starts: the file is
/// made then, so that a path that cannot be written stops the session before its nodes start.
pub(crate) struct SessionRecording {
    output: PathBuf,
    file: RecordingWriter,
}

impl SessionRecording {
    /// Creates `file`, or `recordings/<UTC time>.mcap` in the project at `root` (and its
    /// directory); with `split`, its first file.
    pub(crate) fn create(
        root: &Path,
        file: Option<&Path>,
        split: Split,
    ) -> anyhow::Result<SessionRecording> {
        let output = match file {
            Some(file) => file.to_owned(),
            None => {
                let dir = root.join(RECORDINGS_DIR);
                std::fs::create_dir_all(&dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
                dir.join(format!("{}.mcap", utc_stamp(std::time::SystemTime::now())))
            }
        };
        let file = RecordingWriter::create(&output, Some(mcap::Compression::Zstd), split)?;
        Ok(SessionRecording { output, file })
    }

    /// The (first) file being written.
    pub(crate) fn file(&self) -> &Path {
        self.file.current_file()
    }

    /// Records every topic on the session's runtime from when `router` (the session's router
    /// endpoint) has a value until [`RunningRecording::finish`]. With `quiet` (a dashboard
    /// has the screen) its warnings wait for the end.
    pub(crate) fn start(
        self,
        network: NetworkConfig,
        mut router: tokio::sync::watch::Receiver<Option<String>>,
        quiet: bool,
    ) -> RunningRecording {
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let output = self.output.clone();
        let task = tokio::spawn(async move {
            let mut warnings = Vec::new();
            let mut warn = |warning: String| {
                if quiet {
                    warnings.push(warning);
                } else {
                    eprintln!("mecha10: warning: {warning}");
                }
            };
            let stop = async move {
                let _ = stop_rx.await;
            };
            tokio::pin!(stop);
            let endpoint = tokio::select! {
                endpoint = router.wait_for(Option::is_some) => endpoint.ok().and_then(|e| e.clone()),
                () = &mut stop => None,
            };
            let Some(endpoint) = endpoint else {
                // The session ended before its router was up: an empty recording.
                let report = self.file.finish().map(|finished| Report {
                    finished,
                    queue_drops: 0,
                });
                return (report, warnings);
            };
            let bus = match crate::session::join_as_tool(&network, vec![endpoint.clone()]).await {
                Ok(bus) => bus,
                Err(e) => {
                    let _ = self.file.finish();
                    let e = anyhow::Error::from(e)
                        .context(format!("cannot join the session's bus at {endpoint}"));
                    return (Err(e), warnings);
                }
            };
            let report =
                record_bus(&bus, &TopicFilter::all(), self.file, stop, &mut warn, false).await;
            bus.close().await;
            (report, warnings)
        });
        RunningRecording {
            output,
            stop: stop_tx,
            task,
        }
    }
}

/// Where `mecha10 dev --record` puts its recordings, in the project.
const RECORDINGS_DIR: &str = "recordings";

/// A session's recorder at work.
pub(crate) struct RunningRecording {
    output: PathBuf,
    stop: tokio::sync::oneshot::Sender<()>,
    task: tokio::task::JoinHandle<(anyhow::Result<Report>, Vec<String>)>,
}

impl RunningRecording {
    /// Stops the recorder, finishes its file and prints its summary (as `mecha10 record`
    /// does), or a warning that says why there is none.
    pub(crate) async fn finish(self) {
        let _ = self.stop.send(());
        match self.task.await {
            Ok((report, warnings)) => {
                for warning in warnings {
                    eprintln!("mecha10: warning: {warning}");
                }
                match report {
                    Ok(report) => print_summary(&mut std::io::stdout(), &self.output, &report),
                    Err(e) => eprintln!(
                        "mecha10: warning: the recording {} stopped: {e:#}",
                        self.output.display()
                    ),
                }
            }
            Err(e) => eprintln!(
                "mecha10: warning: the recorder of {} failed: {e}",
                self.output.display()
            ),
        }
    }
}

/// `at` as a file name's UTC time, ISO 8601's basic format: `20261224T025614Z` (no `:`,
/// which some file systems and `scp` do not take).
fn utc_stamp(at: std::time::SystemTime) -> String {
    let secs = at
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's `civil_from_days`.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

/// Writes the summary of a recording to `out` (a summary that cannot be written is not worth
/// failing a finished recording for).
fn print_summary(out: &mut impl std::io::Write, output: &Path, report: &Report) {
    let counts = &report.finished.topics;
    let files = &report.finished.files;
    let total = counts
        .values()
        .fold(TopicCounts::default(), |a, c| TopicCounts {
            messages: a.messages + c.messages,
            bytes: a.bytes + c.bytes,
            drops: a.drops + c.drops,
        });
    let into = match files.as_slice() {
        [one] if one.path == output => one.path.display().to_string(),
        _ => format!("{} file(s)", files.len()),
    };
    let _ = writeln!(
        out,
        "recorded {} message(s), {} byte(s), {} topic(s) into {into}",
        total.messages,
        total.bytes,
        counts.len(),
    );
    let width = counts.keys().map(String::len).max().unwrap_or(5).max(5);
    let _ = writeln!(
        out,
        "{:<width$}  {:>9}  {:>11}  {:>6}",
        "TOPIC", "MESSAGES", "BYTES", "DROPS"
    );
    for (topic, c) in counts {
        let _ = writeln!(
            out,
            "{topic:<width$}  {:>9}  {:>11}  {:>6}",
            c.messages, c.bytes, c.drops
        );
    }
    if !matches!(files.as_slice(), [one] if one.path == output) {
        let names: Vec<String> = files.iter().map(|f| f.path.display().to_string()).collect();
        let width = names.iter().map(String::len).max().unwrap_or(4).max(4);
        let _ = writeln!(out, "{:<width$}  {:>9}  {:>11}", "FILE", "MESSAGES", "SIZE");
        for (name, f) in names.iter().zip(files) {
            let _ = writeln!(out, "{name:<width$}  {:>9}  {:>11}", f.messages, f.bytes);
        }
    }
    let queue_drops = report.queue_drops;
    if total.drops > 0 || queue_drops > 0 {
        let _ = writeln!(
        out,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_session_recordings_name_is_its_utc_time() {
        let at = |secs| std::time::UNIX_EPOCH + Duration::from_secs(secs);
        assert_eq!(utc_stamp(at(0)), "19700101T000000Z");
        assert_eq!(utc_stamp(at(951_782_400 + 3_723)), "20000229T010203Z");
        assert_eq!(utc_stamp(at(1_798_080_974)), "20261224T025614Z");
    }

    #[test]
    fn split_size_is_in_megabytes() {
        assert_eq!(parse_megabytes("100"), Ok(100_000_000));
        assert_eq!(parse_megabytes("0.5"), Ok(500_000));
        assert!(parse_megabytes("0").is_err());
        assert!(parse_megabytes("-1").is_err());
        assert!(parse_megabytes("big").is_err());
    }
}

/// What `mecha10-bench record` measures of the recorder, through the same code as
/// `mecha10 record` (not a stable interface).
#[doc(hidden)]
pub mod bench {
    use std::path::Path;
    use std::time::{Duration, Instant};

    use mecha10_messaging::{Encoding, NetworkConfig};

    use super::{record_bus, ChannelKey, RecordingWriter, Split, TopicFilter};

    /// Writes `count` messages of `payload` on `topic` into a new recording at `path`, as the
    /// recorder writes each message it receives (zstd chunks of the `mcap` crate's default
    /// size; the recorder's twice-a-second flush aside), then finishes the file; the time it
    /// took.
    pub fn write_messages(
        path: &Path,
        topic: &str,
        encoding: Encoding,
        payload: &[u8],
        count: u64,
    ) -> anyhow::Result<Duration> {
        let started = Instant::now();
        let mut file =
            RecordingWriter::create(path, Some(mcap::Compression::Zstd), Split::default())?;
        let key = ChannelKey {
            topic: topic.to_owned(),
            publisher: "bench".to_owned(),
            encoding,
        };
        for seq in 0..count {
            file.write(&key, seq, 1_000_000_000 + seq * 1000, payload)?;
        }
        file.finish()?;
        Ok(started.elapsed())
    }

    /// Records every topic of the bus at `endpoint` into `path` for `duration`, as `mecha10
    /// record --all --connect ENDPOINT` does; returns the messages recorded and missed.
    pub async fn record_endpoint(
        endpoint: &str,
        path: &Path,
        duration: Duration,
    ) -> anyhow::Result<(u64, u64)> {
        // `join_as_tool` makes it a client of `endpoint` alone.
        let bus =
            crate::session::join_as_tool(&NetworkConfig::default(), vec![endpoint.to_owned()])
                .await?;
        let file = RecordingWriter::create(path, Some(mcap::Compression::Zstd), Split::default())?;
        let report = record_bus(
            &bus,
            &TopicFilter::all(),
            file,
            tokio::time::sleep(duration),
            &mut |_| {},
            false,
        )
        .await;
        bus.close().await;
        let report = report?;
        let messages = report.finished.topics.values().map(|t| t.messages).sum();
        let drops = report
            .finished
            .topics
            .values()
            .map(|t| t.drops)
            .sum::<u64>()
            + report.queue_drops;
        Ok((messages, drops))
    }
}
