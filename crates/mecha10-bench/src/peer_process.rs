//! The pubsub suite's other processes: this binary started as a hidden subcommand
//! (`__pubsub-peer <args>`, `__shm-peer <args>`, `__load <threads>`), which prints `READY`
//! once subscribed (or started) and one JSON line with its measurements at the end.
//!
//! A [`PeerProcess`] kills its child when dropped, so a parent that fails half-way (a `?`
//! between spawning and reading the result) leaves no subscriber behind. A child whose parent
//! died without dropping it (SIGKILL, abort) sees its stdin close and exits too.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdout, Command, Stdio};

use anyhow::{bail, Context as _, Result};
use serde_json::Value;

/// A running peer process, killed and reaped on drop unless it has already finished.
pub(crate) struct PeerProcess {
    child: Child,
    out: BufReader<ChildStdout>,
}

impl PeerProcess {
    /// Starts `__pubsub-peer <args>` and waits for it to say it is subscribed.
    pub(crate) fn spawn(args: &[String]) -> Result<Self> {
        Self::spawn_as("__pubsub-peer", args)
    }

    /// Starts this binary as `<subcommand> <args>` and waits for it to say `READY`.
    pub(crate) fn spawn_as(subcommand: &str, args: &[String]) -> Result<Self> {
        let mut command = Command::new(std::env::current_exe()?);
        command.arg(subcommand).args(args);
        let mut peer =
            Self::start(command).with_context(|| format!("starting `{subcommand}` process"))?;
        let line = peer.read_line()?;
        if line != "READY" {
            bail!("`{subcommand}` process said {line:?} instead of READY");
        }
        Ok(peer)
    }

    /// The child's next line of output, without its line end; an error once it has closed
    /// its output.
    pub(crate) fn read_line(&mut self) -> Result<String> {
        let mut line = String::new();
        if self.out.read_line(&mut line)? == 0 {
            bail!("the child process closed its output");
        }
        Ok(line.trim_end().to_string())
    }

    /// The child's process id.
    pub(crate) fn id(&self) -> u32 {
        self.child.id()
    }

    /// Kills the child with SIGKILL (`Child::kill` on Unix), as `kill -9` would, and reaps it.
    pub(crate) fn kill_9(&mut self) -> Result<()> {
        self.child.kill().context("killing the child process")?;
        self.child
            .wait()
            .context("reaping the killed child process")?;
        Ok(())
    }

    /// Asks a child that reads its stdin for `stop` to finish cleanly, then reads its result.
    pub(crate) fn stop(mut self) -> Result<Value> {
        let stdin = self
            .child
            .stdin
            .as_mut()
            .context("the child process has no stdin")?;
        writeln!(stdin, "stop")?;
        stdin.flush()?;
        self.result()
    }

    /// Starts `command` with its stdout read here and its stdin held open by this guard.
    fn start(mut command: Command) -> Result<Self> {
        let mut child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()?;
        let out = match child.stdout.take() {
            Some(out) => BufReader::new(out),
            None => {
                let _ = child.kill();
                let _ = child.wait();
                bail!("the child process has no stdout");
            }
        };
        Ok(Self { child, out })
    }

    /// Reads the peer's one JSON line of results and waits for it to exit.
    pub(crate) fn result(mut self) -> Result<Value> {
        let mut line = String::new();
        self.out.read_line(&mut line)?;
        // `Child::wait` would close stdin first, and the peer takes a closed stdin for a dead
        // parent and exits at once, perhaps before it has released its shared memory.
        let _stdin = self.child.stdin.take();
        let _ = self.child.wait();
        serde_json::from_str(&line).with_context(|| format!("subscriber's result {line:?}"))
    }
}

impl Drop for PeerProcess {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// In the peer: tells the parent it is subscribed.
pub(crate) fn ready() {
    println!("READY");
    let _ = std::io::stdout().flush();
}

/// In a child that [`PeerProcess::stop`] stops: blocks until the parent asks it to stop, or
/// its end of stdin closes (the parent is gone).
pub(crate) fn wait_for_stop() {
    let mut line = String::new();
    while let Ok(n) = std::io::stdin().read_line(&mut line) {
        if n == 0 || line.trim() == "stop" {
            return;
        }
        line.clear();
    }
}

/// In the peer: exits as soon as the parent's end of stdin closes, i.e. when the parent is gone
/// without having waited for this process.
pub(crate) fn exit_with_parent() {
    std::thread::spawn(|| {
        let mut byte = [0u8; 1];
        // Ok(0) is end of file; an error means stdin is unusable, which only a dead parent causes.
        while let Ok(1) = std::io::stdin().read(&mut byte) {}
        std::process::exit(3);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peer_child_is_killed_when_the_parent_errors_before_reading_its_result() {
        let mut sleeper = Command::new("sleep");
        sleeper.arg("600");
        let peer = PeerProcess::start(sleeper).expect("spawn sleep");
        let pid = peer.id();
        assert!(std::path::Path::new(&format!("/proc/{pid}")).exists());
        drop(peer);
        // Drop reaps the child, so its /proc entry is gone once drop returns.
        assert!(!std::path::Path::new(&format!("/proc/{pid}")).exists());
    }

    #[test]
    fn a_finished_peer_gives_its_json_line() {
        let mut echo = Command::new("sh");
        echo.args(["-c", "echo '{\"count\": 3}'"]);
        let peer = PeerProcess::start(echo).expect("spawn sh");
        let value = peer.result().expect("result");
        assert_eq!(value["count"], 3);
    }
}
