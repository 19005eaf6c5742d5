//! `mecha10 logs [NODE] [-f] [-n N] [-g PATTERN] [--level LEVEL] [--since WHEN]`: a node's
//! log, or every node's interleaved by time with `[node]` before each line, filtered.
//!
//! Filters work on entries ([`entry`]): a line with a level and the lines that continue it,
//! so a multi-line error is shown or left out whole.

mod entry;
mod since;

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use clap::Args;
use mecha10_runtime::{log_name, Project};

use crate::project::load_project;

use entry::{epoch_ms, Entry, Level};
use since::{parse_since, Since};

/// `mecha10 logs`.
#[derive(Debug, Args)]
pub(crate) struct LogsArgs {
    /// The node, e.g. `speaker` or `@mecha10/speaker`. Without one: every node's log,
    /// interleaved by time, each line after `[node]`.
    node: Option<String>,
    /// Keep printing lines as they are written, filtered the same way.
    #[arg(long, short)]
    follow: bool,
    /// Show only the last N lines (of those the filters let through).
    #[arg(long, short = 'n', value_name = "N")]
    lines: Option<usize>,
    /// Only entries with a line that contains PATTERN, a plain substring (case is ignored
    /// unless PATTERN has a capital letter).
    #[arg(long, short = 'g', value_name = "PATTERN")]
    grep: Option<String>,
    /// Only entries at LEVEL or more severe: error, warn, info, debug or trace. Plain output
    /// counts as info, the supervisor's notes (`--- restarted ---`) as warn.
    #[arg(long, value_name = "LEVEL", value_enum, hide_possible_values = true)]
    level: Option<Level>,
    /// Only entries written since WHEN: a time ago (30s, 5m, 1h, 1h30m, 2d) or an RFC 3339
    /// time (2026-12-17T17:43:00Z).
    #[arg(long, value_name = "WHEN", value_parser = parse_since)]
    since: Option<Since>,
    /// The project directory.
    #[arg(long, value_name = "DIR")]
    project: Option<PathBuf>,
}

/// How often `--follow` looks for new lines.
const FOLLOW_POLL: Duration = Duration::from_millis(200);

pub(crate) fn run(args: LogsArgs) -> anyhow::Result<()> {
    let project = load_project(args.project.clone())?;
    let filter = Filter::new(&args);
    let single = match &args.node {
        Some(node) => Some(existing_log(&project, node)?),
        None => None,
    };
    let mut logs = match &single {
        Some(log) => vec![log.clone()],
        None => all_logs(&project),
    };
    if logs.is_empty() && !args.follow {
        anyhow::bail!(
            "no logs in {} yet; start the nodes with `mecha10 dev`",
            project.logs_dir().display()
        );
    }
    let prefixed = single.is_none();
    let mut lines = filter.lines(read_new(&mut logs)?, prefixed, &mut logs);
    if let Some(n) = args.lines {
        lines.drain(..lines.len().saturating_sub(n));
    }
    if !print(&lines)? || !args.follow {
        return Ok(());
    }
    loop {
        std::thread::sleep(FOLLOW_POLL);
        if single.is_none() {
            for found in all_logs(&project) {
                if !logs.iter().any(|l| l.path == found.path) {
                    logs.push(found);
                }
            }
        }
        let entries = read_new(&mut logs)?;
        if !print(&filter.lines(entries, prefixed, &mut logs))? {
            return Ok(());
        }
    }
}

/// What was added to each of `logs` since the last read, each entry with its log's index.
fn read_new(logs: &mut [Log]) -> anyhow::Result<Vec<(usize, Entry)>> {
    let mut entries = Vec::new();
    for (i, log) in logs.iter_mut().enumerate() {
        entries.extend(log.read_new()?.into_iter().map(|e| (i, e)));
    }
    Ok(entries)
}

/// Writes `lines` to stdout; `false` once nobody reads them (`| head`).
fn print(lines: &[String]) -> anyhow::Result<bool> {
    let mut out = std::io::stdout().lock();
    let written = lines
        .iter()
        .try_for_each(|line| writeln!(out, "{line}"))
        .and_then(|()| out.flush());
    match written {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
        Err(e) => Err(e.into()),
    }
}

/// The log of `node`, or an error naming the logs there are.
fn existing_log(project: &Project, node: &str) -> anyhow::Result<Log> {
    let name = log_name(node);
    let path = project.log_file(name);
    if path.is_file() {
        return Ok(Log::new(name.to_owned(), path));
    }
    let known: Vec<String> = all_logs(project).into_iter().map(|l| l.node).collect();
    let hint = if known.is_empty() {
        "no node has run yet; start them with `mecha10 dev`".to_string()
    } else {
        format!("logs exist for: {}", known.join(", "))
    };
    anyhow::bail!("no log for node `{name}` ({}); {hint}", path.display());
}

/// Every `<node>.log` of the project's logs directory, by node name.
fn all_logs(project: &Project) -> Vec<Log> {
    let mut logs: Vec<Log> = std::fs::read_dir(project.logs_dir())
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter_map(|e| {
            let node = e.file_name().to_str()?.strip_suffix(".log")?.to_owned();
            Some(Log::new(node, e.path()))
        })
        .collect();
    logs.sort_by(|a, b| a.node.cmp(&b.node));
    logs
}

/// A log file and how far it has been read.
#[derive(Debug, Clone)]
struct Log {
    node: String,
    path: PathBuf,
    /// Bytes read: whole lines only.
    offset: u64,
    /// Whether the entry that ended the last read was shown, for lines that continue it.
    last_shown: bool,
}

impl Log {
    fn new(node: String, path: PathBuf) -> Self {
        Log {
            node,
            path,
            offset: 0,
            last_shown: false,
        }
    }

    /// The entries of the whole lines added since the last read; from the start again if the
    /// file was emptied (a new `dev` run). A file that went away gives none.
    fn read_new(&mut self) -> anyhow::Result<Vec<Entry>> {
        let Ok(mut file) = std::fs::File::open(&self.path) else {
            return Ok(Vec::new());
        };
        let meta = file.metadata()?;
        if meta.len() < self.offset {
            self.offset = 0;
            self.last_shown = false;
        }
        if meta.len() == self.offset {
            return Ok(Vec::new());
        }
        file.seek(SeekFrom::Start(self.offset))?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes)?;
        let Some(end) = bytes.iter().rposition(|b| *b == b'\n') else {
            return Ok(Vec::new());
        };
        bytes.truncate(end + 1);
        let continued = self.offset > 0;
        self.offset += bytes.len() as u64;
        let anchor = epoch_ms(meta.modified().unwrap_or_else(|_| SystemTime::now()));
        let text = String::from_utf8_lossy(&bytes);
        Ok(entry::parse(&text, anchor, continued))
    }
}

/// `-g`, `--level` and `--since`.
#[derive(Debug)]
struct Filter {
    grep: Option<Grep>,
    level: Option<Level>,
    since_ms: Option<i64>,
}

/// A plain substring; it ignores case unless it has a capital letter (smart case).
#[derive(Debug)]
struct Grep {
    pattern: String,
    ignore_case: bool,
}

impl Grep {
    fn new(pattern: &str) -> Self {
        let ignore_case = !pattern.chars().any(char::is_uppercase);
        Grep {
            pattern: if ignore_case {
                pattern.to_lowercase()
            } else {
                pattern.to_owned()
            },
            ignore_case,
        }
    }

    fn matches(&self, line: &str) -> bool {
        match self.ignore_case {
            true => line.to_lowercase().contains(&self.pattern),
            false => line.contains(&self.pattern),
        }
    }
}

impl Filter {
    fn new(args: &LogsArgs) -> Self {
        Filter {
            grep: args.grep.as_deref().map(Grep::new),
            level: args.level,
            since_ms: args.since.map(|s| s.start_ms(epoch_ms(SystemTime::now()))),
        }
    }

    fn passes(&self, entry: &Entry) -> bool {
        self.level.is_none_or(|level| entry.level <= level)
            && self.since_ms.is_none_or(|since| entry.at_ms >= since)
            && self
                .grep
                .as_ref()
                .is_none_or(|g| entry.lines.iter().any(|l| g.matches(l)))
    }

    /// The lines to print of `entries` (each with the index of its log in `logs`, in the
    /// order of each file), merged by time; with `prefixed`, each line says its node. Lines
    /// that continue an entry of an earlier read follow that entry's fate, unless they match
    /// on their own.
    fn lines(&self, entries: Vec<(usize, Entry)>, prefixed: bool, logs: &mut [Log]) -> Vec<String> {
        let mut shown: Vec<(usize, Entry)> = Vec::new();
        for (i, entry) in entries {
            let show = (entry.continued && logs[i].last_shown) || self.passes(&entry);
            logs[i].last_shown = show;
            if show {
                shown.push((i, entry));
            }
        }
        // Stable: entries of one time keep their order in the file, and files their order.
        shown.sort_by_key(|(i, e)| (e.at_ms, *i));
        let mut lines = Vec::new();
        for (i, entry) in shown {
            for line in entry.lines {
                lines.push(match prefixed {
                    true => format!("[{}] {line}", logs[i].node),
                    false => line,
                });
            }
        }
        lines
    }
}
