//! `--load <threads>`: a controlled load on the machine for a whole benchmark run, standing in
//! for another process compiling beside it. The load is a child process (this binary as
//! `__load <threads>`) with that many threads spinning on integer arithmetic, at normal
//! priority, as a compiler's would be; it exits with the benchmark (its guard kills it when
//! dropped, and it exits on its own when its stdin closes, i.e. the benchmark died).
//!
//! The report's `load` says whether it was on, and how much CPU time it actually took.

use std::time::Instant;

use anyhow::{bail, Context as _, Result};
use serde_json::{json, Value};

use crate::peer_process::{exit_with_parent, ready, PeerProcess};

/// What the load stands in for, as the report says.
const STANDS_IN_FOR: &str = "another process compiling on the same machine: a child process of this many threads spinning on integer arithmetic at normal priority for the whole run";

/// The kernel's clock ticks per second for `/proc/<pid>/stat` times (`USER_HZ`, 100 on Linux).
const USER_HZ: f64 = 100.0;

/// A running load, stopped when dropped.
pub struct Load {
    child: PeerProcess,
    threads: usize,
    started: Instant,
}

impl Load {
    /// Starts `threads` busy threads in a child process, once they spin.
    pub fn start(threads: usize) -> Result<Self> {
        let child = PeerProcess::spawn_as("__load", &[threads.to_string()])
            .context("starting the load process")?;
        Ok(Self {
            child,
            threads,
            started: Instant::now(),
        })
    }

    /// The report's `load`: its threads, what it stands for, and the CPU time it took so far.
    pub fn report(&self) -> Value {
        let wall = self.started.elapsed().as_secs_f64();
        let cpu = std::fs::read_to_string(format!("/proc/{}/stat", self.child.id()))
            .ok()
            .and_then(|stat| cpu_seconds(&stat));
        json!({
            "busy_threads": self.threads,
            "stands_in_for": STANDS_IN_FOR,
            "wall_seconds": wall,
            "cpu_seconds": cpu,
            "cores_used": cpu.map(|c| c / wall),
        })
    }
}

/// The report's `load` of a run without one.
pub fn no_load_report() -> Value {
    json!({"busy_threads": 0})
}

/// User plus system time, in seconds, from the text of `/proc/<pid>/stat`.
fn cpu_seconds(stat: &str) -> Option<f64> {
    // The command name, field 2, is in parentheses and may hold spaces; fields 14 and 15
    // (utime, stime) are the 12th and 13th after it.
    let after_name = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / USER_HZ)
}

/// The load process: `__load <threads>`; runs until its parent is gone.
pub(crate) fn child_main(args: &[String]) -> Result<()> {
    let [threads] = args else {
        bail!("usage: __load <threads>");
    };
    let threads: usize = threads.parse().context("__load <threads>")?;
    exit_with_parent();
    for _ in 0..threads {
        std::thread::spawn(spin);
    }
    ready();
    loop {
        std::thread::park();
    }
}

/// Integer work that never ends and is never optimized away.
fn spin() {
    let mut x: u64 = 1;
    loop {
        for _ in 0..1_000_000 {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
        }
        std::hint::black_box(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_is_read_after_a_command_name_with_spaces() {
        let stat = "4242 (mecha10 bench) R 1 4242 4242 0 -1 4194304 100 0 0 0 250 50 0 0 20 0 3 0";
        assert_eq!(cpu_seconds(stat), Some(3.0));
        assert_eq!(cpu_seconds("4242 (x) R 1"), None);
    }
}
