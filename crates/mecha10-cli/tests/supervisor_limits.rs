//! The supervisor under pressure: a node that floods its output, a log disk that fills up, a log
//! file that can no longer be written. Memory stays bounded and nothing is lost without a word.
//! And nothing piles up: a clean stop leaves no shared memory behind.

mod support;

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use support::TestProject;

/// The supervisor's resident memory must stay under this while a node floods it.
const RSS_BOUND_KIB: u64 = 64 * 1024;

/// `VmRSS` of `pid` in KiB, `None` once the process is gone.
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

/// Starts `mecha10 <args>` in the project with piped stdout and stderr; stderr is collected by a
/// thread (joined by [`finish`]) so the child never stalls on it.
fn spawn(project: &TestProject, args: &[&str]) -> (Child, std::thread::JoinHandle<String>) {
    let mut child = support::mecha10(&project.root)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start mecha10");
    let mut stderr = child.stderr.take().expect("stderr");
    let errors = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    (child, errors)
}

/// The child's stdout, line by line, on a channel.
fn stdout_lines(child: &mut Child) -> mpsc::Receiver<String> {
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

/// Receives lines (keeping them in `seen`) until one satisfies `wanted`, for at most `limit`.
fn wait_for_line(
    lines: &mpsc::Receiver<String>,
    seen: &mut Vec<String>,
    limit: Duration,
    wanted: impl Fn(&str) -> bool,
) -> Option<String> {
    let deadline = Instant::now() + limit;
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        let Ok(line) = lines.recv_timeout(left) else {
            return None;
        };
        let hit = wanted(&line);
        seen.push(line.clone());
        if hit {
            return Some(line);
        }
    }
    None
}

/// The number in a line such as `... : 12345 output lines dropped ...` after `prefix`.
fn count_after(line: &str, prefix: &str) -> u64 {
    line.split(prefix)
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count after {prefix:?} in {line:?}"))
}

/// Asks a running `mecha10 dev` to stop and waits for it.
fn interrupt(mut child: Child) -> std::process::ExitStatus {
    // SAFETY: signalling the child this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    child.wait().expect("wait for mecha10")
}

#[test]
fn flooding_node_keeps_supervisor_memory_bounded_and_reports_drops() {
    let project = TestProject::init("robot");
    project.add_custom_node("flooder", "dev");
    // Built first (what `dev` builds), so the run's seconds are all flooding.
    support::assert_success(&project.run(&["build", "--debug"]), "mecha10 build --debug");
    let (mut child, errors) = spawn(&project, &["dev", "--for", "10"]);
    let pid = child.id();
    let log = project.path("logs/flooder.log");
    // The console is not read while the flood runs, as with a terminal that cannot keep up:
    // every line the node prints has to be dropped or kept somewhere.
    let started = Instant::now();
    while std::fs::metadata(&log).map_or(0, |m| m.len()) < 1 << 20 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the flooder never flooded its log"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut peak = 0;
    let flood = Instant::now();
    while flood.elapsed() < Duration::from_secs(4) {
        let Some(rss) = rss_kib(pid) else { break };
        peak = peak.max(rss);
        if peak > 8 * RSS_BOUND_KIB {
            // Far past the bound: stop before the machine runs out of memory.
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let log_bytes = std::fs::metadata(&log).map_or(0, |m| m.len());
    let lines = stdout_lines(&mut child);
    let mut seen = Vec::new();
    let dropped = wait_for_line(&lines, &mut seen, Duration::from_secs(60), |l| {
        l.starts_with("[mecha10] flooder: ")
            && l.contains(" output line")
            && l.ends_with(" dropped (console could not keep up)")
    });
    seen.extend(lines.iter().filter(|l| !l.starts_with("[flooder]")));
    let status = child.wait().expect("wait for mecha10");
    let stderr = errors.join().expect("stderr");
    eprintln!(
        "supervisor peak VmRSS during the flood: {} KiB (bound {} KiB); log grew to {} MiB",
        peak,
        RSS_BOUND_KIB,
        log_bytes >> 20
    );
    assert!(
        peak < RSS_BOUND_KIB,
        "the supervisor grew to {peak} KiB while the node flooded it"
    );
    let dropped = dropped.unwrap_or_else(|| {
        panic!(
            "no drop report on the console:\n{}\n--- stderr\n{stderr}",
            seen.join("\n")
        )
    });
    assert!(
        count_after(&dropped, "[mecha10] flooder: ") > 0,
        "{dropped}"
    );
    assert!(status.success(), "mecha10 dev failed ({status}):\n{stderr}");
}

/// A small tmpfs mounted over a project directory, unmounted when dropped.
struct SmallDisk {
    dir: PathBuf,
}

impl SmallDisk {
    /// Mounts a 64 KiB tmpfs on `dir`; `None` (with the reason printed) where that is not
    /// permitted.
    fn mount(dir: &Path) -> Option<SmallDisk> {
        std::fs::create_dir_all(dir).expect("mkdir");
        let out = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(dir)
            .output();
        match out {
            Ok(o) if o.status.success() => Some(SmallDisk {
                dir: dir.to_path_buf(),
            }),
            Ok(o) => {
                eprintln!(
                    "skipped: cannot mount a tmpfs ({})",
                    String::from_utf8_lossy(&o.stderr).trim()
                );
                None
            }
            Err(e) => {
                eprintln!("skipped: cannot run mount: {e}");
                None
            }
        }
    }

    /// Fills the disk with `filler` until the OS says it is full.
    fn fill(&self, filler: &str) {
        use std::io::Write as _;
        let mut f = std::fs::File::create(self.dir.join(filler)).expect("create filler");
        let block = [b'x'; 1024];
        while f.write_all(&block).is_ok() {}
        let _ = f.sync_all();
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount")
            .arg("-l")
            .arg(&self.dir)
            .status();
    }
}

#[test]
fn full_log_disk_is_reported_with_the_lost_lines_and_its_recovery() {
    let project = TestProject::init("robot");
    let Some(disk) = SmallDisk::mount(&project.path("logs")) else {
        return;
    };
    disk.fill("filler");
    let (mut child, errors) = spawn(&project, &["dev", "--for", "120"]);
    let lines = stdout_lines(&mut child);
    let mut seen = Vec::new();
    let warning = wait_for_line(&lines, &mut seen, Duration::from_secs(60), |l| {
        l.starts_with("[mecha10] speaker: cannot write logs/speaker.log: ")
    });
    let Some(warning) = warning else {
        let _ = child.kill();
        panic!(
            "no warning about the full disk:\n{}\n--- stderr\n{}",
            seen.join("\n"),
            errors.join().unwrap_or_default()
        );
    };
    assert!(warning.contains("No space left on device"), "{warning}");
    assert!(
        warning.ends_with("lost so far") && count_after(&warning, "; ") > 0,
        "{warning}"
    );
    std::fs::remove_file(project.path("logs/filler")).expect("free the disk");
    let recovered = wait_for_line(&lines, &mut seen, Duration::from_secs(30), |l| {
        l.starts_with("[mecha10] speaker: writing logs/speaker.log again")
    });
    let status = interrupt(child);
    let stderr = errors.join().expect("stderr");
    let all = seen.join("\n");
    let recovered = recovered
        .unwrap_or_else(|| panic!("no word of the recovery:\n{all}\n--- stderr\n{stderr}"));
    let lost = count_after(&recovered, "again; ");
    assert!(lost > 0, "{recovered}");
    // Said once per episode, not once per lost line.
    let warnings = all
        .lines()
        .filter(|l| l.starts_with("[mecha10] speaker: cannot write"))
        .count();
    assert_eq!(warnings, 1, "{all}");
    assert!(
        project.log("speaker").contains(&format!("--- {lost} line")),
        "the log does not mark the gap:\n{}",
        project.log("speaker")
    );
    assert!(status.success(), "mecha10 dev failed ({status}):\n{stderr}");
}

#[test]
fn log_file_replaced_by_a_directory_is_reported_and_recreated() {
    let project = TestProject::init("robot");
    let (mut child, errors) = spawn(&project, &["dev", "--for", "120"]);
    let lines = stdout_lines(&mut child);
    let mut seen = Vec::new();
    let log = project.path("logs/speaker.log");
    let said = wait_for_line(&lines, &mut seen, Duration::from_secs(60), |l| {
        l.starts_with("[speaker]") && l.contains("saying:")
    });
    assert!(
        said.is_some(),
        "the speaker said nothing:\n{}",
        seen.join("\n")
    );
    std::fs::remove_file(&log).expect("remove the log");
    std::fs::create_dir(&log).expect("a directory in its place");
    let warning = wait_for_line(&lines, &mut seen, Duration::from_secs(30), |l| {
        l.starts_with("[mecha10] speaker: cannot write logs/speaker.log: ")
    });
    std::fs::remove_dir(&log).expect("remove the directory");
    let recovered = wait_for_line(&lines, &mut seen, Duration::from_secs(30), |l| {
        l.starts_with("[mecha10] speaker: writing logs/speaker.log again")
    });
    let status = interrupt(child);
    let stderr = errors.join().expect("stderr");
    let all = seen.join("\n");
    let warning = warning.unwrap_or_else(|| panic!("no warning:\n{all}\n--- stderr\n{stderr}"));
    assert!(warning.contains("directory"), "{warning}");
    assert!(
        recovered.is_some(),
        "no recovery:\n{all}\n--- stderr\n{stderr}"
    );
    assert!(
        project
            .log("speaker")
            .contains(" lost (cannot write this log: "),
        "the recreated log does not mark the gap:\n{}",
        project.log("speaker")
    );
    assert!(status.success(), "mecha10 dev failed ({status}):\n{stderr}");
}

/// The files of `/dev/shm` that `pid` maps now (not yet deleted).
fn shared_memory_of(pid: u32) -> Vec<PathBuf> {
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).unwrap_or_default();
    maps.lines()
        .filter(|l| !l.ends_with("(deleted)"))
        .filter_map(|l| l.split_whitespace().nth(5))
        .filter(|p| p.starts_with("/dev/shm/"))
        .map(PathBuf::from)
        .collect()
}

/// The processes whose parent is `pid`.
fn children_of(pid: u32) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|child| {
            std::fs::read_to_string(format!("/proc/{child}/stat"))
                .ok()
                .and_then(|stat| {
                    // `pid (comm) state ppid ...`: the comm may hold spaces.
                    let after = stat.rsplit_once(')')?.1;
                    after.split_whitespace().nth(1)?.parse::<u32>().ok()
                })
                == Some(pid)
        })
        .collect()
}

#[test]
fn twenty_clean_start_stops_leave_no_shared_memory_behind() {
    let project = TestProject::init("robot");
    for run in 1..=20 {
        let mut child = support::mecha10(&project.root)
            .args(["dev", "--for", "1"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start mecha10 dev");
        let supervisor = child.id();
        // Everything the session maps from /dev/shm while it runs: zenoh's segments (the
        // router's own and the nodes'), the rings and their pools.
        let mut mapped = std::collections::BTreeSet::new();
        let status = loop {
            for pid in std::iter::once(supervisor).chain(children_of(supervisor)) {
                mapped.extend(shared_memory_of(pid));
            }
            if let Some(status) = child.try_wait().expect("wait") {
                break status;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut stderr = String::new();
        let _ = child
            .stderr
            .take()
            .map(|mut e| e.read_to_string(&mut stderr));
        assert!(status.success(), "run {run}: {status}\n{stderr}");
        assert!(
            mapped
                .iter()
                .any(|p| p.to_string_lossy().ends_with(".zenoh")),
            "run {run}: the session mapped no zenoh segment: {mapped:?}"
        );
        let left: Vec<&PathBuf> = mapped.iter().filter(|p| p.exists()).collect();
        assert!(
            left.is_empty(),
            "run {run}: a clean stop left {left:?} in /dev/shm (of {} the session mapped)",
            mapped.len()
        );
    }
}

#[test]
fn a_log_on_a_disk_that_does_not_answer_does_not_hold_up_the_exit() {
    let project = TestProject::init("robot");
    // A FIFO nobody reads stands for a hung disk: opening it for writing never returns.
    std::fs::create_dir_all(project.path("logs")).expect("logs/");
    let fifo = project.path("logs/speaker.log");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("run mkfifo");
    assert!(made.success());
    let (mut child, errors) = spawn(&project, &["dev", "--for", "1"]);
    let lines = stdout_lines(&mut child);
    // A hang is what this looks for: far more than `--for` and the stop grace.
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("dev did not exit with its log writer stuck on a FIFO");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    // Everything it printed: the reader ends at the pipe's end.
    let printed: Vec<String> = lines.iter().collect();
    let stderr = errors.join().unwrap_or_default();
    assert!(status.success(), "{status}\n{stderr}");
    let all = format!("{}\n{stderr}", printed.join("\n"));
    assert!(
        all.contains("[mecha10] speaker: writing logs/speaker.log has not returned in 3 s"),
        "{all}"
    );
    // The other node's log was written as usual.
    assert!(project.log("listener").contains("heard"), "{all}");
}
