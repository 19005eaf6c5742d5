//! `mecha10 sim run --record` and `--inputs`: a simulation's bus into an MCAP file, and a
//! recording's commands back into the simulator.
//!
//! A batch's recording is stamped with the simulated clock (from the batch's wall-clock
//! start), so its messages are spaced as the simulation spaced them, however fast it ran;
//! `--inputs` reads those times back as simulated times from the recording's first message.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mecha10_messaging::{Envelope, TopicPath};
use mecha10_nodes::sim_batch::{self, Input, Tap};

use super::replay::{load, Loaded};
use super::writer::{RecordingWriter, Split};
use super::{print_summary, Report, FLUSH_EVERY};

/// A simulation being recorded.
pub(crate) struct SimRecording {
    output: PathBuf,
    file: RecordingWriter,
    /// When the last chunk was written out, on the wall clock: a batch at full speed covers
    /// many simulated seconds in one, and what a `kill -9` loses is wall-clock time.
    flushed: Instant,
    warnings: Vec<String>,
}

impl SimRecording {
    /// Creates `output` (zstd chunks, one file), so that a path that cannot be written stops
    /// the run before it starts.
    pub(crate) fn create(output: &Path) -> anyhow::Result<SimRecording> {
        Ok(SimRecording {
            output: output.to_owned(),
            file: RecordingWriter::create(output, Some(mcap::Compression::Zstd), Split::default())?,
            flushed: Instant::now(),
            warnings: Vec::new(),
        })
    }

    /// Removes the file of a run that did not start.
    pub(crate) fn discard(self) {
        let _ = self.file.finish();
        let _ = std::fs::remove_file(&self.output);
    }

    /// Finishes the file and prints the summary to stderr (stdout may carry the report).
    pub(crate) fn finish(self) -> anyhow::Result<()> {
        for warning in &self.warnings {
            eprintln!("mecha10: warning: {warning}");
        }
        let report = Report {
            finished: self.file.finish()?,
            // The tap's queue is drained every physics step, or as messages come live.
            queue_drops: 0,
        };
        print_summary(&mut std::io::stderr(), &self.output, &report);
        Ok(())
    }
}

impl Tap for SimRecording {
    fn message(&mut self, envelope: &Envelope, time_ns: u64) -> anyhow::Result<()> {
        if let Some(warning) = self.file.write_envelope(envelope, time_ns)? {
            self.warnings.push(warning);
        }
        if self.flushed.elapsed() >= FLUSH_EVERY {
            self.file.flush()?;
            self.flushed = Instant::now();
        }
        Ok(())
    }
}

/// A recording's commands, as a re-simulation feeds them.
pub(crate) struct Inputs {
    /// On the simulation bridge's input topics, in time order, timed from the recording's
    /// first message (of any topic).
    pub(crate) messages: Vec<Input>,
    /// From the recording's first message to its last, of any topic.
    pub(crate) span: Duration,
}

/// Reads the commands of `file`: every message on [`sim_batch::command_topics`], with its
/// payload as published and its time from the first message of the file. A file with none
/// is an error that names the topics looked for.
pub(crate) fn load_inputs(file: &Path) -> anyhow::Result<Inputs> {
    let Loaded { keys, messages, .. } = load(file, &[], &Default::default())?;
    let first = messages.first().map_or(0, |m| m.log_time);
    let last = messages.last().map_or(0, |m| m.log_time);
    let commands = sim_batch::command_topics();
    let mut inputs = Vec::new();
    for m in &messages {
        let key = &keys[&m.channel_id];
        let Some(topic) = commands.iter().find(|t| t.as_str() == key.topic) else {
            continue;
        };
        inputs.push(Input {
            at_ns: m.log_time - first,
            topic: topic.clone(),
            encoding: key.encoding,
            payload: m.data.clone(),
        });
    }
    if inputs.is_empty() {
        let names: Vec<&str> = commands.iter().map(TopicPath::as_str).collect();
        anyhow::bail!(
            "{}: no commands to feed: it has no message on {}",
            file.display(),
            names.join(" or ")
        );
    }
    Ok(Inputs {
        messages: inputs,
        span: Duration::from_nanos(last - first),
    })
}
