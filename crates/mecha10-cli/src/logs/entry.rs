//! A node's log file read back: its lines grouped into entries, each with a time and a level.
//!
//! The supervisor writes every line a node prints as `HH:MM:SS.mmm <line>`, stamped with the
//! UTC time of day (`mecha10-runtime`'s `supervisor/output.rs`), and its own notes
//! (`--- restarted (restart 1) ---`) unstamped. Nodes log through `tracing` as `LEVEL message`,
//! and report a fatal error as `mecha10: ...`. So:
//!
//! - a stamped line whose first word is a level starts an entry of that level; a stamped
//!   `mecha10: ` line starts an `error` entry; a supervisor note starts a `warn` entry;
//! - any other line continues the entry above it (the rest of a multi-line message, such as
//!   a config error's snippet), or, before the first entry, is plain output counted as `info`.
//!
//! A stamp has no date. A log holds one run of the supervisor, so the date is found from the
//! file's modification time (the time of its last line, or just after), counting back a day
//! wherever a stamp is later than the one after it by more than an hour.

use std::time::{SystemTime, UNIX_EPOCH};

const HOUR_MS: i64 = 3_600_000;
const DAY_MS: i64 = 24 * HOUR_MS;

/// A log level; the order is from most to least severe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub(crate) enum Level {
    /// Errors only.
    Error,
    /// Warnings and errors.
    Warn,
    /// Information, warnings and errors (plain output counts as information).
    Info,
    /// Everything but trace.
    Debug,
    /// Everything.
    Trace,
}

impl Level {
    fn from_word(word: &str) -> Option<Level> {
        Some(match word {
            "ERROR" => Level::Error,
            "WARN" => Level::Warn,
            "INFO" => Level::Info,
            "DEBUG" => Level::Debug,
            "TRACE" => Level::Trace,
            _ => return None,
        })
    }
}

/// One entry of a log: a line that starts one and the lines that continue it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Entry {
    /// Milliseconds since the UNIX epoch (UTC) of its first line.
    pub(crate) at_ms: i64,
    pub(crate) level: Level,
    /// Lines that continue an entry read earlier (the head of a chunk read while following).
    pub(crate) continued: bool,
    /// The lines as the file has them.
    pub(crate) lines: Vec<String>,
}

/// The stamp of `line` in milliseconds of the day, and the rest of the line.
fn split_stamp(line: &str) -> Option<(i64, &str)> {
    let b = line.as_bytes();
    if b.len() < 12 || b.get(12).is_some_and(|c| *c != b' ') {
        return None;
    }
    let digit = |i: usize| b[i].is_ascii_digit().then(|| i64::from(b[i] - b'0'));
    let two = |i: usize| Some(digit(i)? * 10 + digit(i + 1)?);
    if (b[2], b[5], b[8]) != (b':', b':', b'.') {
        return None;
    }
    let (h, m, s) = (two(0)?, two(3)?, two(6)?);
    let ms = two(9)? * 10 + digit(11)?;
    if h > 23 || m > 59 || s > 60 {
        return None;
    }
    let rest = line.get(13..).unwrap_or("");
    Some((((h * 60 + m) * 60 + s) * 1000 + ms, rest))
}

/// The stamp of `line` (ms of the day), and the level of the entry it starts, if it starts one.
fn classify(line: &str) -> (Option<i64>, Option<Level>) {
    match split_stamp(line) {
        Some((tod, rest)) => {
            let word = rest.trim_start().split(' ').next().unwrap_or("");
            let level = Level::from_word(word)
                .or_else(|| rest.starts_with("mecha10: ").then_some(Level::Error));
            (Some(tod), level)
        }
        None if line.starts_with("--- ") && line.ends_with(" ---") => (None, Some(Level::Warn)),
        None => (None, None),
    }
}

/// The absolute times of time-of-day stamps in file order, the last being at or before
/// `anchor_ms` (the file's modification time).
fn absolute(stamps: &[Option<i64>], anchor_ms: i64) -> Vec<Option<i64>> {
    let mut day = anchor_ms.div_euclid(DAY_MS);
    let mut later = anchor_ms.rem_euclid(DAY_MS);
    let mut out = vec![None; stamps.len()];
    for (i, stamp) in stamps.iter().enumerate().rev() {
        if let Some(tod) = *stamp {
            if tod > later + HOUR_MS {
                day -= 1;
            }
            later = tod;
            out[i] = Some(day * DAY_MS + tod);
        }
    }
    out
}

/// The entries of `text` (whole lines of a log), dated from `anchor_ms`, the file's
/// modification time. With `continued`, lines before the first entry continue one read
/// before (following a file); otherwise they are plain output.
pub(crate) fn parse(text: &str, anchor_ms: i64, continued: bool) -> Vec<Entry> {
    let lines: Vec<&str> = text.lines().collect();
    let classes: Vec<_> = lines.iter().map(|l| classify(l)).collect();
    let stamps: Vec<_> = classes.iter().map(|c| c.0).collect();
    let times = absolute(&stamps, anchor_ms);
    // An unstamped line takes the time of the line before it (or, first, of the one after).
    let first = times.iter().flatten().next().copied().unwrap_or(anchor_ms);
    let mut last = first;
    let mut entries: Vec<Entry> = Vec::new();
    for ((line, (_, head)), at) in lines.iter().zip(&classes).zip(&times) {
        let at = at.unwrap_or(last);
        last = at;
        match (head, entries.last_mut()) {
            (None, Some(entry)) => entry.lines.push((*line).to_owned()),
            (head, _) => entries.push(Entry {
                at_ms: at,
                level: head.unwrap_or(Level::Info),
                continued: head.is_none() && continued,
                lines: vec![(*line).to_owned()],
            }),
        }
    }
    entries
}

/// Milliseconds since the UNIX epoch of `time`.
pub(crate) fn epoch_ms(time: SystemTime) -> i64 {
    match time.duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_millis() as i64,
        Err(before) => -(before.duration().as_millis() as i64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2026-12-17T18:00:00Z.
    const EVENING: i64 = 1_797_530_400_000;

    #[test]
    fn entries_start_at_levels_errors_and_notes_and_take_the_lines_after_them() {
        let text = "\
plain before anything
17:00:00.000  INFO listening on /chatter
17:00:01.250  WARN slow: a\n17:00:01.250 config.json:3:4\n17:00:01.250   ^^^
--- restarted (restart 1) ---
17:00:02.000 mecha10: node speaker (dev): boom
17:00:03.000 DEBUG tick
";
        let entries = parse(text, EVENING, false);
        let summary: Vec<_> = entries
            .iter()
            .map(|e| (e.level, e.lines.len(), e.at_ms - (EVENING - HOUR_MS)))
            .collect();
        assert_eq!(
            summary,
            [
                (Level::Info, 1, 0),
                (Level::Info, 1, 0),
                (Level::Warn, 3, 1250),
                (Level::Warn, 1, 1250),
                (Level::Error, 1, 2000),
                (Level::Debug, 1, 3000),
            ]
        );
        assert!(entries.iter().all(|e| !e.continued));
        assert!(parse("17:00:00.000 more of it\n", EVENING, true)[0].continued);
    }

    #[test]
    fn a_log_that_runs_past_midnight_is_dated_by_its_modification_time() {
        // Written until 00:30 on the 18th: lines from 23:59 are the 17th's.
        let anchor = EVENING + 6 * HOUR_MS + 30 * 60_000;
        let text = "23:59:59.500  INFO a\n00:00:00.100  INFO b\n";
        let times: Vec<_> = parse(text, anchor, false).iter().map(|e| e.at_ms).collect();
        let midnight = EVENING + 6 * HOUR_MS;
        assert_eq!(times, [midnight - 500, midnight + 100]);
    }

    #[test]
    fn what_is_not_a_stamp_is_not_read_as_one() {
        for line in [
            "1:00:00.000 INFO x",
            "17:00:00.000INFO",
            "25:00:00.000 x",
            "ab:cd:ef.ghi x",
        ] {
            assert_eq!(split_stamp(line), None, "{line}");
        }
        assert_eq!(split_stamp("00:00:01.002"), Some((1002, "")));
    }
}
