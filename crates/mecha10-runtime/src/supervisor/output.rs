//! A node's output: its pipes read into lines, each line sent to the console and to the node's
//! log file, without ever making the node wait.
//!
//! Memory is bounded at every step: a line is at most [`MAX_LINE`] bytes (longer ones are cut
//! into pieces, nothing lost), the console has [`super::events::OUTPUT_BUDGET`] bytes per node,
//! and the log writer [`LOG_BUDGET`]. What finds no room is dropped and counted; the log gets a
//! marker line with the count where the gap is. A log that cannot be written (disk full, the
//! file replaced) is said on the console once per episode, with the lines lost, and again
//! when writing works again.

use std::collections::VecDeque;
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::io::{AsyncBufReadExt, AsyncRead, BufReader};
use tokio::sync::mpsc;

use super::events::{EventSender, OutputSender, WeakEventSender};
use super::SupervisorEvent;

/// The longest line kept whole; a longer one arrives as several.
pub(crate) const MAX_LINE: usize = 64 * 1024;

/// Bytes of lines one node's log writer may have waiting.
pub(crate) const LOG_BUDGET: usize = 1024 * 1024;

/// How often the log writer looks whether its file is still the one at the log's path.
const REOPEN_CHECK_EVERY: Duration = Duration::from_secs(1);

/// The most a batch of lines written in one go grows to.
const BATCH_BYTES: usize = 256 * 1024;

/// How many of a node's last stderr lines are kept for a failure's message.
const TAIL_LINES: usize = 24;

/// What goes into a log file, in order.
#[derive(Debug)]
enum LogItem {
    /// A line the node printed, after `dropped_before` lines that found no room.
    Line { text: String, dropped_before: u64 },
    /// A line of the supervisor's own (`--- restarted ---`).
    Marker(String),
}

/// The sending side of a node's log writer.
#[derive(Debug, Clone)]
pub(crate) struct LogQueue {
    tx: mpsc::UnboundedSender<LogItem>,
    queued_bytes: Arc<AtomicUsize>,
}

impl LogQueue {
    /// Queues `text` if there is room, else gives it back.
    fn try_line(&self, text: String, dropped_before: u64) -> Result<(), String> {
        // Only the text counts: the few bytes around it are covered by the budget's margin.
        let cost = text.len();
        let queued = self.queued_bytes.fetch_add(cost, Ordering::AcqRel);
        if queued + cost > LOG_BUDGET && queued > 0 {
            self.queued_bytes.fetch_sub(cost, Ordering::AcqRel);
            return Err(text);
        }
        match self.tx.send(LogItem::Line {
            text,
            dropped_before,
        }) {
            Ok(()) => Ok(()),
            Err(mpsc::error::SendError(item)) => {
                self.queued_bytes.fetch_sub(cost, Ordering::AcqRel);
                match item {
                    LogItem::Line { text, .. } => Err(text),
                    LogItem::Marker(text) => Err(text),
                }
            }
        }
    }

    /// Queues a line of the supervisor's own; these are few and always kept.
    pub(crate) fn marker(&self, text: String) {
        let _ = self.tx.send(LogItem::Marker(text));
    }
}

/// Starts the writer of `node`'s log at `path` (emptied first: one log per run of the
/// supervisor). It ends once every [`LogQueue`] clone is dropped; the receiver hears when.
pub(crate) fn start_log_writer(
    node: &str,
    path: PathBuf,
    shown_as: String,
    events: EventSender,
) -> (LogQueue, tokio::sync::oneshot::Receiver<()>) {
    let (tx, rx) = mpsc::unbounded_channel();
    let queued_bytes = Arc::new(AtomicUsize::new(0));
    let writer = LogWriter {
        node: node.to_string(),
        path,
        shown_as,
        events: events.downgrade(),
        file: None,
        last_open_attempt: None,
        last_check: Instant::now(),
        trouble: None,
        partial_line: false,
    };
    let queued = queued_bytes.clone();
    let (done_tx, done) = tokio::sync::oneshot::channel();
    // A thread of its own: file writes block, and a slow disk must hold up only this node's
    // log, never the supervisor's tasks. Not one of tokio's blocking pool either, whose
    // threads the runtime waits for when it shuts down: a write to a disk that never answers
    // (a hung network mount) would keep `dev` from exiting at all.
    let spawned = std::thread::Builder::new()
        .name(format!("log {node}"))
        .spawn(move || {
            writer.run(rx, queued);
            let _ = done_tx.send(());
        });
    if let Err(e) = spawned {
        tracing::warn!("cannot start the log writer of {node}: {e}");
    }
    (LogQueue { tx, queued_bytes }, done)
}

/// An episode of not being able to write the log.
#[derive(Debug)]
struct Trouble {
    error: String,
    lost: u64,
}

struct LogWriter {
    node: String,
    path: PathBuf,
    /// The path as the console shows it (relative to the project).
    shown_as: String,
    events: WeakEventSender,
    file: Option<File>,
    last_open_attempt: Option<Instant>,
    last_check: Instant,
    trouble: Option<Trouble>,
    /// The file ends in the middle of a line (a write that failed half-way).
    partial_line: bool,
}

/// Lines gathered to be written with one call.
#[derive(Default)]
struct Batch {
    bytes: Vec<u8>,
    lines: u64,
}

impl LogWriter {
    fn run(mut self, mut rx: mpsc::UnboundedReceiver<LogItem>, queued: Arc<AtomicUsize>) {
        match self.open(true) {
            Ok(f) => self.file = Some(f),
            Err(e) => self.start_trouble(e.to_string(), 0),
        }
        while let Some(first) = rx.blocking_recv() {
            let mut batch = Batch::default();
            let stamp = time_of_day();
            let mut item = Some(first);
            while let Some(next) = item.take() {
                if let LogItem::Line { text, .. } = &next {
                    queued.fetch_sub(text.len(), Ordering::AcqRel);
                }
                batch.push(&stamp, next);
                if batch.bytes.len() < BATCH_BYTES {
                    item = rx.try_recv().ok();
                }
            }
            self.write(&batch);
        }
        if let Some(trouble) = self.trouble.take() {
            self.events.send(SupervisorEvent::LogLost {
                node: self.node.clone(),
                path: self.shown_as.clone(),
                error: trouble.error,
                lost: trouble.lost,
            });
        }
    }

    fn open(&mut self, truncate: bool) -> std::io::Result<File> {
        self.last_open_attempt = Some(Instant::now());
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)?;
        if truncate {
            file.set_len(0)?;
        }
        Ok(file)
    }

    /// Whether the open file is no longer the one at the log's path (removed, rotated,
    /// replaced by something else): writing on would write where nobody can read it.
    fn file_was_replaced(&self) -> bool {
        use std::os::unix::fs::MetadataExt;
        let Some(file) = &self.file else {
            return false;
        };
        match (file.metadata(), std::fs::metadata(&self.path)) {
            (Ok(open), Ok(at_path)) => open.ino() != at_path.ino() || open.dev() != at_path.dev(),
            _ => true,
        }
    }

    fn write(&mut self, batch: &Batch) {
        if self.last_check.elapsed() >= REOPEN_CHECK_EVERY {
            self.last_check = Instant::now();
            if self.file_was_replaced() {
                self.file = None;
                self.last_open_attempt = None;
                self.partial_line = false;
            }
        }
        if self.file.is_none() {
            // While the log cannot even be opened, try again now and then, not for every batch.
            let due = self
                .last_open_attempt
                .is_none_or(|t| t.elapsed() >= Duration::from_millis(200));
            if !due {
                self.lose(batch.lines, None);
                return;
            }
            match self.open(false) {
                Ok(f) => self.file = Some(f),
                Err(e) => {
                    self.lose(batch.lines, Some(e.to_string()));
                    return;
                }
            }
        }
        if let Some((lost, error)) = self.trouble.as_ref().map(|t| (t.lost, t.error.clone())) {
            let lead = if self.partial_line { "\n" } else { "" };
            let marker = format!(
                "{lead}--- {} lost (cannot write this log: {error}) ---\n",
                lines(lost)
            );
            match self.write_all(marker.as_bytes()) {
                Ok(()) => {
                    self.trouble = None;
                    self.events.send(SupervisorEvent::LogRecovered {
                        node: self.node.clone(),
                        path: self.shown_as.clone(),
                        lost,
                    });
                }
                Err((_, e)) => {
                    self.lose(batch.lines, Some(e.to_string()));
                    return;
                }
            }
        }
        if let Err((written, e)) = self.write_all(&batch.bytes) {
            let complete = batch.bytes[..written]
                .iter()
                .filter(|b| **b == b'\n')
                .count() as u64;
            self.lose(batch.lines.saturating_sub(complete), Some(e.to_string()));
        }
    }

    /// Writes all of `bytes`, or says how many made it before the error.
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), (usize, std::io::Error)> {
        let Some(file) = self.file.as_mut() else {
            return Err((0, std::io::Error::other("the log is not open")));
        };
        let mut written = 0;
        while written < bytes.len() {
            match file.write(&bytes[written..]) {
                Ok(0) => {
                    return Err((written, std::io::ErrorKind::WriteZero.into()));
                }
                Ok(n) => {
                    written += n;
                    self.partial_line = bytes[written - 1] != b'\n';
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err((written, e)),
            }
        }
        Ok(())
    }

    /// Counts `n` lines as lost; the first loss of an episode is said on the console.
    fn lose(&mut self, n: u64, error: Option<String>) {
        if n == 0 {
            return;
        }
        match &mut self.trouble {
            Some(trouble) => trouble.lost += n,
            None => {
                let error = error.unwrap_or_else(|| "cannot open it".to_string());
                self.start_trouble(error, n);
            }
        }
    }

    fn start_trouble(&mut self, error: String, lost: u64) {
        self.events.send(SupervisorEvent::LogFailing {
            node: self.node.clone(),
            path: self.shown_as.clone(),
            error: error.clone(),
            lost,
        });
        self.trouble = Some(Trouble { error, lost });
    }
}

impl Batch {
    fn push(&mut self, stamp: &str, item: LogItem) {
        match item {
            LogItem::Line {
                text,
                dropped_before,
            } => {
                if dropped_before > 0 {
                    self.push_marker(&dropped_marker(dropped_before));
                }
                self.bytes.extend_from_slice(stamp.as_bytes());
                self.bytes.push(b' ');
                self.bytes.extend_from_slice(text.as_bytes());
                self.bytes.push(b'\n');
                self.lines += 1;
            }
            LogItem::Marker(text) => self.push_marker(&text),
        }
    }

    fn push_marker(&mut self, text: &str) {
        self.bytes.extend_from_slice(text.as_bytes());
        self.bytes.push(b'\n');
    }
}

fn dropped_marker(n: u64) -> String {
    format!("--- {} dropped (the log could not keep up) ---", lines(n))
}

/// `1 line`, `2 lines`.
pub(crate) fn lines(n: u64) -> String {
    if n == 1 {
        "1 line".to_string()
    } else {
        format!("{n} lines")
    }
}

/// `HH:MM:SS.mmm` UTC, the stamp of each line in a node's log file.
fn time_of_day() -> String {
    let ms = mecha10_messaging::wall_clock_ns() / 1_000_000;
    let (s, ms) = (ms / 1000, ms % 1000);
    format!(
        "{:02}:{:02}:{:02}.{ms:03}",
        (s / 3600) % 24,
        (s / 60) % 60,
        s % 60
    )
}

/// A node's last stderr lines, for the message of a failure.
#[derive(Debug, Clone, Default)]
pub(crate) struct Tail(Arc<Mutex<VecDeque<String>>>);

impl Tail {
    fn push(&self, line: &str) {
        let mut lines = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if lines.len() == TAIL_LINES {
            lines.pop_front();
        }
        lines.push_back(line.chars().take(512).collect());
    }

    /// The node's last message: from its last line that starts with `mecha10: ` (how node
    /// processes report their errors), else its last few lines.
    pub(crate) fn message(&self) -> String {
        let lines = self.0.lock().unwrap_or_else(|p| p.into_inner());
        let from = lines
            .iter()
            .rposition(|l| l.trim_start().starts_with("mecha10: "))
            .unwrap_or(lines.len().saturating_sub(6));
        lines
            .iter()
            .skip(from)
            .map(String::as_str)
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// Reads one of the node's pipes to its end: every line to the console and the log, never
/// waiting for either; stderr lines also to `tail`.
pub(crate) async fn pump(
    stream: impl AsyncRead + Unpin,
    console: OutputSender,
    log: LogQueue,
    tail: Option<Tail>,
) {
    let mut reader = BufReader::with_capacity(64 * 1024, stream);
    let mut line = Vec::new();
    let mut dropped = 0u64;
    let mut emit = |line: &mut Vec<u8>| {
        if line.last() == Some(&b'\r') {
            line.pop();
        }
        let text = String::from_utf8_lossy(line).into_owned();
        line.clear();
        if let Some(tail) = &tail {
            tail.push(&text);
        }
        console.send(text.clone());
        match log.try_line(text, dropped) {
            Ok(()) => dropped = 0,
            Err(_) => dropped += 1,
        }
    };
    // A read error ends the pipe like its end does.
    while let Ok(buf) = reader.fill_buf().await {
        if buf.is_empty() {
            if !line.is_empty() {
                emit(&mut line);
            }
            break;
        }
        let newline = buf.iter().position(|b| *b == b'\n');
        let end = newline.unwrap_or(buf.len());
        let take = end.min(MAX_LINE - line.len());
        line.extend_from_slice(&buf[..take]);
        let complete = newline == Some(take);
        reader.consume(if complete { take + 1 } else { take });
        if complete || line.len() == MAX_LINE {
            emit(&mut line);
        }
    }
    if dropped > 0 {
        log.marker(dropped_marker(dropped));
    }
}

/// The project-relative form of `path` for the console.
pub(crate) fn shown(root: &Path, path: &Path) -> String {
    path.strip_prefix(root)
        .unwrap_or(path)
        .display()
        .to_string()
}
