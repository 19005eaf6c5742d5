//! A child process for the tests that run a session beside a client (the web view's browser
//! test, Foxglove's): its output read as it comes, stopped with SIGINT.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A child whose stdout and stderr are read into buffers as they come (a full pipe would
/// stall it), stopped with SIGINT when dropped.
pub struct Running {
    what: String,
    child: Option<Child>,
    stdout: Arc<Mutex<String>>,
    stderr: Arc<Mutex<String>>,
}

impl Running {
    pub fn spawn(what: &str, command: &mut Command) -> Running {
        Running::spawn_with(what, command, |_| {})
    }

    /// As [`Running::spawn`], with `on_line` called with each stdout line as it arrives.
    pub fn spawn_with(
        what: &str,
        command: &mut Command,
        mut on_line: impl FnMut(&str) + Send + 'static,
    ) -> Running {
        let mut child = command
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
        let stdout = Arc::new(Mutex::new(String::new()));
        let stderr = Arc::new(Mutex::new(String::new()));
        let out_pipe = child.stdout.take().expect("stdout");
        let err_pipe = child.stderr.take().expect("stderr");
        {
            let stdout = stdout.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(out_pipe).lines().map_while(Result::ok) {
                    on_line(&line);
                    let mut all = stdout.lock().expect("stdout lock");
                    all.push_str(&line);
                    all.push('\n');
                }
            });
        }
        {
            let stderr = stderr.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(err_pipe).lines().map_while(Result::ok) {
                    let mut all = stderr.lock().expect("stderr lock");
                    all.push_str(&line);
                    all.push('\n');
                }
            });
        }
        Running {
            what: what.to_owned(),
            child: Some(child),
            stdout,
            stderr,
        }
    }

    pub fn stderr(&self) -> String {
        self.stderr.lock().expect("stderr lock").clone()
    }

    /// Its output so far, for failure messages.
    pub fn output(&self) -> String {
        format!(
            "--- {} stdout\n{}\n--- {} stderr\n{}",
            self.what,
            self.stdout.lock().expect("stdout lock"),
            self.what,
            self.stderr()
        )
    }

    pub fn exited(&mut self) -> Option<ExitStatus> {
        self.child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
    }

    pub fn signal(&self, signal: libc::c_int) {
        if let Some(child) = &self.child {
            // SAFETY: kill(2) on our own child's pid, not yet reaped.
            unsafe {
                libc::kill(child.id() as libc::pid_t, signal);
            }
        }
    }

    /// SIGINT, then its exit status once it has exited; after `within` it is killed and
    /// `None` returned.
    pub fn interrupt(&mut self, within: Duration) -> Option<ExitStatus> {
        self.signal(libc::SIGINT);
        let start = Instant::now();
        loop {
            if let Some(status) = self.exited() {
                self.child = None;
                return Some(status);
            }
            if start.elapsed() > within {
                self.signal(libc::SIGKILL);
                if let Some(mut child) = self.child.take() {
                    let _ = child.wait();
                }
                return None;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// SIGINT; fails the test unless it exits with success within 30 s.
    pub fn stop(mut self) {
        let status = self.interrupt(Duration::from_secs(30));
        // What the reader threads had not yet taken.
        std::thread::sleep(Duration::from_millis(100));
        match status {
            Some(status) => assert!(
                status.success(),
                "{} did not exit cleanly on SIGINT ({status}):\n{}",
                self.what,
                self.output()
            ),
            None => panic!(
                "{} did not stop within 30 s of SIGINT:\n{}",
                self.what,
                self.output()
            ),
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if self.child.is_some() {
            self.interrupt(Duration::from_secs(20));
        }
    }
}
