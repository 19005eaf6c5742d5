//! Node processes are forked from one thread that lives as long as the supervisor.
//!
//! A node asks the kernel to stop it when its parent dies (`PR_SET_PDEATHSIG`), so a
//! supervisor killed with `kill -9` leaves no nodes behind. Linux takes "parent" to mean the
//! *thread* that forked the child, not the process. Tokio's worker threads come and go: zenoh
//! calls `block_in_place`, which hands a worker's core to a fresh thread, and a spare thread
//! exits after ten idle seconds. A node forked on such a thread was sent SIGTERM when it
//! exited, and stopped cleanly as if asked to. Forking on one thread of our own, which ends
//! only after every node has been stopped, makes "parent died" mean the supervisor died.

use std::sync::mpsc as std_mpsc;

use tokio::process::{Child, Command};
use tokio::sync::oneshot;

type Request = (Command, oneshot::Sender<std::io::Result<Child>>);

/// Forks node processes on its own long-lived thread. Clones share that thread, which ends
/// when the last clone is dropped.
#[derive(Clone)]
pub(super) struct Spawner {
    requests: std_mpsc::Sender<Request>,
}

impl Spawner {
    /// Starts the thread. It must be called inside a tokio runtime, whose reactor then owns
    /// the children's pipes and exit status.
    pub(super) fn start() -> std::io::Result<Self> {
        let runtime = tokio::runtime::Handle::current();
        let (requests, incoming) = std_mpsc::channel::<Request>();
        std::thread::Builder::new()
            .name("mecha10-spawner".into())
            .spawn(move || {
                let _entered = runtime.enter();
                for (mut command, reply) in incoming {
                    // Nobody waits for the child any more when the receiver is gone; the
                    // child is then dropped, and `kill_on_drop` stops it.
                    let _ = reply.send(command.spawn());
                }
            })?;
        Ok(Self { requests })
    }

    /// Forks `command` on the spawner's thread.
    pub(super) async fn spawn(&self, command: Command) -> std::io::Result<Child> {
        let (reply, answer) = oneshot::channel();
        let gone = || std::io::Error::other("the supervisor's spawner thread has stopped");
        self.requests.send((command, reply)).map_err(|_| gone())?;
        answer.await.map_err(|_| gone())?
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    fn sleeper_stopped_with_its_parent() -> Command {
        let mut command = Command::new("sleep");
        command.arg("30").kill_on_drop(true);
        // SAFETY: only prctl, which is async-signal-safe, runs between fork and exec.
        unsafe {
            command.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        command
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_child_outlives_the_thread_that_asked_for_it() {
        let spawner = Spawner::start().unwrap();
        let runtime = tokio::runtime::Handle::current();
        let asking = spawner.clone();
        // A short-lived thread asks, as a tokio thread made by block_in_place does, then exits.
        let mut child = std::thread::spawn(move || {
            runtime.block_on(asking.spawn(sleeper_stopped_with_its_parent()))
        })
        .join()
        .unwrap()
        .unwrap();
        // Forked on the exited thread, the child would get SIGTERM at once; half a second is
        // ample for that to show, and it must not.
        let waited = tokio::time::timeout(Duration::from_millis(500), child.wait()).await;
        assert!(waited.is_err(), "the child stopped: {waited:?}");
        child.kill().await.unwrap();
    }

    #[tokio::test]
    async fn spawning_after_the_thread_is_gone_is_an_error_not_a_hang() {
        let spawner = Spawner::start().unwrap();
        // The thread ends once every sender is gone; a request sent to a stopped thread fails.
        let (requests, incoming) = std_mpsc::channel::<Request>();
        drop(incoming);
        let stopped = Spawner { requests };
        let err = stopped.spawn(Command::new("true")).await.unwrap_err();
        assert!(
            err.to_string().contains("spawner thread has stopped"),
            "{err}"
        );
        // The live one still works.
        let status = spawner
            .spawn(Command::new("true"))
            .await
            .unwrap()
            .wait()
            .await;
        assert!(status.unwrap().success());
    }
}
