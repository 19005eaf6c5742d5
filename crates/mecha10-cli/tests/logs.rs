//! `mecha10 logs`: one node's log or all of them interleaved, filtered by text, level and
//! time, on log files the tests write and on the logs of a short `mecha10 dev`.

mod support;

use std::io::{BufRead, BufReader, Write};
use std::process::Stdio;
use std::sync::mpsc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use support::{assert_fails_with, assert_success, mecha10, text, TestProject};

/// The supervisor's stamp (`HH:MM:SS.mmm`, UTC) of the time `ago` before now.
fn stamp(ago: Duration) -> String {
    let ms = (SystemTime::now() - ago)
        .duration_since(UNIX_EPOCH)
        .expect("after 1970")
        .as_millis()
        % 86_400_000;
    let s = ms / 1000;
    format!(
        "{:02}:{:02}:{:02}.{:03}",
        s / 3600,
        s / 60 % 60,
        s % 60,
        ms % 1000
    )
}

fn secs(n: u64) -> Duration {
    Duration::from_secs(n)
}

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Two nodes' logs as `mecha10 dev` writes them: the speaker's lines at 50, 30 and 10 s ago,
/// the listener's in between, with a multi-line error and a restart.
struct Logs {
    project: TestProject,
    s: [String; 3],
    l: [String; 3],
}

fn two_logs() -> Logs {
    let project = TestProject::init("robot");
    let s = [stamp(secs(50)), stamp(secs(30)), stamp(secs(10))];
    let l = [stamp(secs(40)), stamp(secs(20)), stamp(secs(5))];
    project.write(
        "logs/speaker.log",
        &format!(
            "{}  INFO saying: Hello from speaker #1\n{} DEBUG tick 7\n{}  INFO saying: Hello from speaker #2\n",
            s[0], s[1], s[2]
        ),
    );
    project.write(
        "logs/listener.log",
        &format!(
            "{}  INFO heard: Hello from speaker #1\n{} mecha10: configs/x.json:3:5: rate: expected a number\n{}   |\n{} 3 |   \"rate\": \"fast\"\n--- restarted (restart 1) ---\n{}  WARN queue full on /chatter\n",
            l[0], l[1], l[1], l[1], l[2]
        ),
    );
    Logs { project, s, l }
}

#[test]
fn logs_without_a_node_interleaves_every_log_by_time_after_the_node() {
    let Logs { project, s, l } = two_logs();
    let out = project.run(&["logs"]);
    assert_success(&out, "mecha10 logs");
    let expected = [
        format!("[speaker] {}  INFO saying: Hello from speaker #1", s[0]),
        format!("[listener] {}  INFO heard: Hello from speaker #1", l[0]),
        format!("[speaker] {} DEBUG tick 7", s[1]),
        format!(
            "[listener] {} mecha10: configs/x.json:3:5: rate: expected a number",
            l[1]
        ),
        format!("[listener] {}   |", l[1]),
        format!("[listener] {} 3 |   \"rate\": \"fast\"", l[1]),
        "[listener] --- restarted (restart 1) ---".to_string(),
        format!("[speaker] {}  INFO saying: Hello from speaker #2", s[2]),
        format!("[listener] {}  WARN queue full on /chatter", l[2]),
    ];
    assert_eq!(stdout(&out), expected.join("\n") + "\n");
    // One node: its file as it is, no prefix; `-n` counts the lines shown.
    let out = project.run(&["logs", "speaker", "-n", "2"]);
    assert_success(&out, "mecha10 logs speaker -n 2");
    assert_eq!(
        stdout(&out),
        format!(
            "{} DEBUG tick 7\n{}  INFO saying: Hello from speaker #2\n",
            s[1], s[2]
        )
    );
}

#[test]
fn grep_matches_a_substring_and_shows_the_whole_entry() {
    let Logs { project, s, l } = two_logs();
    let out = project.run(&["logs", "-g", "fast"]);
    assert_success(&out, "mecha10 logs -g fast");
    assert_eq!(
        stdout(&out).lines().collect::<Vec<_>>(),
        [
            format!(
                "[listener] {} mecha10: configs/x.json:3:5: rate: expected a number",
                l[1]
            ),
            format!("[listener] {}   |", l[1]),
            format!("[listener] {} 3 |   \"rate\": \"fast\"", l[1]),
        ]
    );
    // Smart case: lower case ignores case, a capital letter does not.
    let out = project.run(&["logs", "speaker", "--grep", "hello"]);
    assert_eq!(stdout(&out).lines().count(), 2, "{}", text(&out));
    let out = project.run(&["logs", "speaker", "--grep", "HELLO"]);
    assert_success(&out, "mecha10 logs --grep HELLO");
    assert_eq!(stdout(&out), "");
    let out = project.run(&["logs", "speaker", "-g", "#2"]);
    assert_eq!(
        stdout(&out),
        format!("{}  INFO saying: Hello from speaker #2\n", s[2])
    );
}

#[test]
fn level_shows_that_level_and_more_severe() {
    let Logs { project, l, .. } = two_logs();
    let out = project.run(&["logs", "--level", "warn"]);
    assert_success(&out, "mecha10 logs --level warn");
    assert_eq!(
        stdout(&out).lines().collect::<Vec<_>>(),
        [
            format!(
                "[listener] {} mecha10: configs/x.json:3:5: rate: expected a number",
                l[1]
            ),
            format!("[listener] {}   |", l[1]),
            format!("[listener] {} 3 |   \"rate\": \"fast\"", l[1]),
            "[listener] --- restarted (restart 1) ---".to_string(),
            format!("[listener] {}  WARN queue full on /chatter", l[2]),
        ]
    );
    let out = project.run(&["logs", "--level", "error"]);
    assert_eq!(stdout(&out).lines().count(), 3, "{}", text(&out));
    let out = project.run(&["logs", "speaker", "--level", "info"]);
    assert!(!stdout(&out).contains("DEBUG"), "{}", text(&out));
    assert_eq!(stdout(&out).lines().count(), 2, "{}", text(&out));
    let out = project.run(&["logs", "speaker", "--level", "trace"]);
    assert_eq!(stdout(&out).lines().count(), 3, "{}", text(&out));
}

#[test]
fn since_takes_a_time_ago_or_an_rfc3339_time() {
    let Logs { project, s, l } = two_logs();
    let out = project.run(&["logs", "--since", "25s"]);
    assert_success(&out, "mecha10 logs --since 25s");
    assert_eq!(
        stdout(&out).lines().collect::<Vec<_>>(),
        [
            format!(
                "[listener] {} mecha10: configs/x.json:3:5: rate: expected a number",
                l[1]
            ),
            format!("[listener] {}   |", l[1]),
            format!("[listener] {} 3 |   \"rate\": \"fast\"", l[1]),
            "[listener] --- restarted (restart 1) ---".to_string(),
            format!("[speaker] {}  INFO saying: Hello from speaker #2", s[2]),
            format!("[listener] {}  WARN queue full on /chatter", l[2]),
        ]
    );
    let out = project.run(&["logs", "--since", "1m", "--level", "warn", "-g", "queue"]);
    assert_eq!(
        stdout(&out),
        format!("[listener] {}  WARN queue full on /chatter\n", l[2])
    );
    let all = project.run(&["logs", "--since", "1970-01-01T00:00:00Z"]);
    assert_eq!(stdout(&all).lines().count(), 9, "{}", text(&all));
    let none = project.run(&["logs", "--since", "2999-01-01T00:00:00+01:00"]);
    assert_success(&none, "mecha10 logs --since <future>");
    assert_eq!(stdout(&none), "");
}

#[test]
fn a_bad_level_or_since_is_a_usage_error() {
    let Logs { project, .. } = two_logs();
    let cases: &[(&[&str], &str)] = &[
        (
            &["logs", "--level", "loud"],
            "invalid value 'loud' for '--level <LEVEL>'",
        ),
        (
            &["logs", "--since", "30"],
            "give the number a unit, as in 30s",
        ),
        (&["logs", "--since", "3w"], "unknown unit `w`"),
        (&["logs", "--since", "2026-12-17T17:43:00"], "RFC 3339"),
    ];
    for (args, needle) in cases {
        assert_fails_with(&project.run(args), 2, &[needle]);
    }
    assert_fails_with(
        &project.run(&["logs", "nobody"]),
        1,
        &[
            "no log for node `nobody`",
            "logs exist for: listener, speaker",
        ],
    );
    let fresh = TestProject::init("robot");
    assert_fails_with(
        &fresh.run(&["logs"]),
        1,
        &["no logs in ", "yet; start the nodes with `mecha10 dev`"],
    );
}

#[test]
fn follow_prints_new_lines_of_every_log_that_pass_the_filters() {
    let Logs { project, .. } = two_logs();
    let mut child = mecha10(&project.root)
        .args(["logs", "-f", "--level", "warn", "-g", "new"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start mecha10 logs -f");
    let (tx, rx) = mpsc::channel();
    let out = child.stdout.take().expect("stdout");
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let next = |what: &str| {
        rx.recv_timeout(Duration::from_secs(20))
            .unwrap_or_else(|_| panic!("no line for {what} within 20 s"))
    };
    let append = |file: &str, text: &str| {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(project.path(file))
            .expect("open log");
        f.write_all(text.as_bytes()).expect("append");
    };
    let now = stamp(Duration::ZERO);
    append(
        "logs/speaker.log",
        &format!("{now}  INFO new but only info\n{now}  WARN new and a warning\n"),
    );
    assert_eq!(
        next("the speaker's warning"),
        format!("[speaker] {now}  WARN new and a warning")
    );
    // A log that appears while following is followed too.
    let now = stamp(Duration::ZERO);
    append("logs/motor.log", &format!("{now} ERROR new motor fault\n"));
    assert_eq!(
        next("the new log's error"),
        format!("[motor] {now} ERROR new motor fault")
    );
    child.kill().expect("stop mecha10 logs -f");
    let _ = child.wait();
    assert!(rx.try_recv().is_err(), "nothing else was shown");
}

#[test]
fn a_dev_run_reads_back_interleaved_with_levels() {
    let project = TestProject::init("robot");
    let out = project.run(&["dev", "--for", "3"]);
    assert_success(&out, "mecha10 dev --for 3");
    let out = project.run(&["logs"]);
    assert_success(&out, "mecha10 logs");
    let all = stdout(&out);
    assert!(
        all.contains("[speaker] ") && all.contains("[listener] "),
        "{all}"
    );
    // The stamps after the node rise from line to line.
    let stamps: Vec<&str> = all
        .lines()
        .filter_map(|l| {
            l.split_once("] ")
                .map(|(_, rest)| rest.get(..12).unwrap_or(""))
        })
        .collect();
    assert!(stamps.windows(2).all(|w| w[0] <= w[1]), "{all}");
    let out = project.run(&["logs", "-g", "saying", "--level", "info", "--since", "5m"]);
    let saying = stdout(&out);
    assert!(
        saying.contains("INFO saying: Hello from speaker #1"),
        "{saying}"
    );
    assert!(
        saying.lines().all(|l| l.starts_with("[speaker] ")),
        "{saying}"
    );
    let out = project.run(&["logs", "--level", "warn"]);
    assert!(!stdout(&out).contains(" INFO "), "{}", text(&out));
}

#[test]
fn the_guide_quotes_the_help_of_logs_as_the_binary_prints_it() {
    let project = TestProject::init("robot");
    let out = project.run(&["logs", "--help"]);
    assert_success(&out, "mecha10 logs --help");
    let help = support::quoted_help(&out);
    assert_eq!(
        support::guide_block("## `mecha10 logs`", "Usage:"),
        help,
        "docs/CLI_GUIDE.md's `mecha10 logs --help`"
    );
}
