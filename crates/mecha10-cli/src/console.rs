//! The console printer: the supervisor's events as lines on stdout, for `mecha10 run` and for
//! `mecha10 dev` where no dashboard is drawn (pipes, CI, `--headless`).

use std::io::Write as _;

use mecha10_runtime::{EventReceiver, SupervisorEvent};

/// Prints the supervisor's events as lines and keeps the session file; gives the recorder
/// back at the end, to remove the file.
pub(crate) fn print_events(
    runtime: &tokio::runtime::Handle,
    mut events: EventReceiver,
    mut recorder: crate::session::Recorder,
) -> crate::session::Recorder {
    let mut out = std::io::stdout().lock();
    while let Some(event) = runtime.block_on(events.recv()) {
        recorder.observe(&event);
        let line = match event {
            SupervisorEvent::RouterUp { endpoint } => format!("[mecha10] bus router on {endpoint}"),
            SupervisorEvent::Started {
                node,
                pid,
                restarts: 0,
            } => {
                format!("[mecha10] started {node} (pid {pid})")
            }
            SupervisorEvent::Started {
                node,
                pid,
                restarts,
            } => {
                format!("[mecha10] started {node} (pid {pid}, restart {restarts})")
            }
            SupervisorEvent::Output { node, line } => format!("[{node}] {}", line.trim_start()),
            SupervisorEvent::OutputDropped { node, lines } => format!(
                "[mecha10] {node}: {} dropped (console could not keep up)",
                count(lines, "output line")
            ),
            SupervisorEvent::LogFailing {
                node,
                path,
                error,
                lost,
            } => format!(
                "[mecha10] {node}: cannot write {path}: {error}; {} lost so far",
                count(lost, "line")
            ),
            SupervisorEvent::LogRecovered { node, path, lost } => format!(
                "[mecha10] {node}: writing {path} again; {} lost in all",
                count(lost, "line")
            ),
            SupervisorEvent::LogLost {
                node,
                path,
                error,
                lost,
            } => format!(
                "[mecha10] {node}: {} lost in all; still cannot write {path}: {error}",
                count(lost, "line")
            ),
            SupervisorEvent::LogStuck { node, path, waited } => format!(
                "[mecha10] {node}: writing {path} has not returned in {:.0} s (a disk that does \
                 not answer?); not waiting for it: the lines it still holds are lost",
                waited.as_secs_f64()
            ),
            SupervisorEvent::Exited { node, status, .. } => format!("[mecha10] {node} {status}"),
            SupervisorEvent::Restarting {
                node,
                restart,
                delay,
            } => format!(
                "[mecha10] restarting {node} in {:.1}s (restart {restart})",
                delay.as_secs_f64()
            ),
            SupervisorEvent::ConfigFailed { node, .. } => format!(
                "[mecha10] {node} failed on its config (exit code {}); not restarting it",
                mecha10_runtime::EXIT_CONFIG
            ),
            SupervisorEvent::GaveUp { node, reason } => {
                format!("[mecha10] not restarting {node}: {reason}")
            }
            SupervisorEvent::ModeActive { mode, .. } => format!("[mecha10] mode `{mode}` running"),
            SupervisorEvent::Stopping { reason } => format!("[mecha10] stopping: {reason}"),
            _ => continue,
        };
        // Stdout is line-buffered: each line leaves at once.
        let _ = writeln!(out, "{line}");
    }
    let _ = out.flush();
    recorder
}

/// `1 line`, `2 lines`.
fn count(n: u64, what: &str) -> String {
    if n == 1 {
        format!("1 {what}")
    } else {
        format!("{n} {what}s")
    }
}
