//! The blocked-node watchdog. A node's code runs on one thread (the node process's
//! current-thread runtime), so a node that holds it (a long computation, a blocking read, a
//! `std::thread::sleep` in async code) stops its own messages, timers and stop without a
//! word. A heartbeat task on the node's runtime marks the time every [`BEAT`]; a thread of
//! the watchdog's own looks at the mark. When it is [`BLOCKED_AFTER`] old, the node's thread
//! has not yielded for that long: the watchdog warns, naming the node, and when the beat comes
//! back it says for how long in all and counts it in the node's [`Traffic`] (its status in
//! `mecha10 nodes list` and the dashboard).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mecha10_core::Traffic;

/// How often the heartbeat marks the time.
pub(crate) const BEAT: Duration = Duration::from_millis(20);
/// How long without a beat counts as blocked.
pub(crate) const BLOCKED_AFTER: Duration = Duration::from_millis(100);
/// A block still going on is told again this often.
const STILL_BLOCKED_EVERY: Duration = Duration::from_secs(5);

/// What a node's code should do instead of blocking, as the warning says it.
pub(crate) const ADVICE: &str = "its code runs on one thread: move blocking or long work to \
                          `tokio::task::spawn_blocking` (see CLI_GUIDE, \"A node that blocks\")";

/// A running watchdog; it stops when dropped.
pub(crate) struct Watchdog {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// What the heartbeat and the watchdog share: the last beat, in µs since `epoch`.
struct Shared {
    epoch: Instant,
    beat_us: AtomicU64,
}

impl Shared {
    fn now_us(&self) -> u64 {
        self.epoch.elapsed().as_micros() as u64
    }
}

impl Watchdog {
    /// Watches the thread of `runtime` (a current-thread runtime, whose thread runs the node
    /// `node`) from a thread of its own; blocks are warned of and counted in `traffic`.
    pub(crate) fn start(
        node: &str,
        runtime: &tokio::runtime::Handle,
        traffic: Traffic,
    ) -> Watchdog {
        let shared = Arc::new(Shared {
            epoch: Instant::now(),
            beat_us: AtomicU64::new(0),
        });
        let stop = Arc::new(AtomicBool::new(false));
        let beating = shared.clone();
        runtime.spawn(async move {
            let mut ticks = tokio::time::interval(BEAT);
            ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                ticks.tick().await;
                beating.beat_us.store(beating.now_us(), Ordering::Relaxed);
            }
        });
        let name = node.to_owned();
        let stopping = stop.clone();
        let thread = std::thread::Builder::new()
            .name("mecha10-watchdog".into())
            .spawn(move || watch(&name, &shared, &stopping, &traffic))
            .ok();
        Watchdog { stop, thread }
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            thread.thread().unpark();
            let _ = thread.join();
        }
    }
}

/// What the watchdog saw, one look at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Seen {
    /// No beat for `silent_ms`: a block has begun.
    Began { silent_ms: u64 },
    /// The same block, still going, `silent_ms` in.
    Still { silent_ms: u64 },
    /// The beat came back after a block of `ms`.
    Ended { ms: u64 },
}

/// The watchdog's reasoning, apart from the clock so that it can be tested on given times:
/// fed the time now and the last beat, in µs, it says what changed.
#[derive(Debug, Default)]
struct Detector {
    /// The beat the current block began after, and when it was last told.
    block: Option<(u64, u64)>,
}

impl Detector {
    fn look(&mut self, now_us: u64, beat_us: u64) -> Option<Seen> {
        let silent = now_us.saturating_sub(beat_us);
        match self.block {
            None if silent >= BLOCKED_AFTER.as_micros() as u64 => {
                self.block = Some((beat_us, now_us));
                Some(Seen::Began {
                    silent_ms: silent / 1000,
                })
            }
            None => None,
            Some((since, told)) if beat_us == since => {
                if now_us.saturating_sub(told) >= STILL_BLOCKED_EVERY.as_micros() as u64 {
                    self.block = Some((since, now_us));
                    Some(Seen::Still {
                        silent_ms: silent / 1000,
                    })
                } else {
                    None
                }
            }
            Some((since, _)) => {
                self.block = None;
                // From the beat before the block to the first after it, less the beat's
                // own period.
                let us = beat_us
                    .saturating_sub(since)
                    .saturating_sub(BEAT.as_micros() as u64);
                Some(Seen::Ended { ms: us / 1000 })
            }
        }
    }
}

fn watch(node: &str, shared: &Shared, stop: &AtomicBool, traffic: &Traffic) {
    let mut detector = Detector::default();
    while !stop.load(Ordering::Relaxed) {
        std::thread::park_timeout(BEAT);
        let beat = shared.beat_us.load(Ordering::Relaxed);
        // Not started yet: the node's runtime has not run the heartbeat once.
        if beat == 0 {
            continue;
        }
        let seen = detector.look(shared.now_us(), beat);
        // Starting (decoding the config, `init`) is work the node is expected to do on its
        // thread before it serves anyone: said at debug level, not counted.
        if !traffic.is_running() {
            if let Some(Seen::Ended { ms }) = seen {
                tracing::debug!("`{node}` held its thread for {ms} ms while starting");
            }
            continue;
        }
        match seen {
            Some(Seen::Began { silent_ms }) => {
                tracing::warn!("`{node}` has not yielded its thread for {silent_ms} ms: {ADVICE}")
            }
            Some(Seen::Still { silent_ms }) => tracing::warn!(
                "`{node}` is still blocked, for {:.1} s now",
                silent_ms as f64 / 1000.0
            ),
            Some(Seen::Ended { ms }) => {
                traffic.count_blocked(ms);
                tracing::warn!("`{node}` blocked its thread for {ms} ms: {ADVICE}");
            }
            None => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1000;

    #[test]
    fn the_detector_tells_a_block_once_when_it_begins_and_its_length_when_it_ends() {
        let mut d = Detector::default();
        // Beats every 20 ms: nothing to say.
        for t in (20..=200).step_by(20) {
            assert_eq!(d.look(t * MS + 5 * MS, t * MS), None);
        }
        // The last beat at 200 ms; at 300 ms it is 100 ms old.
        assert_eq!(d.look(299 * MS, 200 * MS), None);
        assert_eq!(
            d.look(300 * MS, 200 * MS),
            Some(Seen::Began { silent_ms: 100 })
        );
        assert_eq!(d.look(400 * MS, 200 * MS), None, "told once");
        // Still blocked 5 s later: told again.
        assert_eq!(
            d.look(5_300 * MS, 200 * MS),
            Some(Seen::Still { silent_ms: 5_100 })
        );
        // The beat is back at 5.52 s: blocked from 200 ms to 5.5 s.
        assert_eq!(
            d.look(5_530 * MS, 5_520 * MS),
            Some(Seen::Ended { ms: 5_300 })
        );
        assert_eq!(d.look(5_550 * MS, 5_540 * MS), None);
    }

    #[test]
    fn a_node_that_sleeps_its_thread_is_counted_with_how_long() {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let traffic = Traffic::default();
        let _ctx = runtime.block_on(
            mecha10_core::Context::builder("sleepy")
                .traffic(traffic.clone())
                .build(),
        );
        traffic.mark_running();
        let watchdog = Watchdog::start("sleepy", runtime.handle(), traffic.clone());
        runtime.block_on(async {
            // The heartbeat runs first, then the thread is held for 300 ms.
            tokio::time::sleep(Duration::from_millis(50)).await;
            std::thread::sleep(Duration::from_millis(300));
            tokio::time::sleep(Duration::from_millis(100)).await;
        });
        let seen = traffic.snapshot().unwrap();
        // At least this block; a loaded machine may add one of its own, never remove it.
        assert!(seen.blocked >= 1, "{seen:?}");
        assert!(seen.blocked_longest_ms >= 250, "{seen:?}");
        drop(watchdog);
    }
}
