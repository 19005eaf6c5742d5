//! Time as nodes see it: the wall clock, or a simulated clock that a simulator or a test moves.
//!
//! Behavior and node logic read time from [`Context::now`](crate::Context::now) and wait with
//! [`Context::sleep`](crate::Context::sleep), never from `Instant::now()`, so that a simulation
//! can run faster than real time and a test can step time exactly.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use parking_lot::Mutex;
use tokio::sync::Notify;

/// A source of monotonic time, counted from the clock's start. Clones share the clock.
#[derive(Clone, Debug)]
pub struct Clock {
    inner: Arc<ClockInner>,
}

#[derive(Debug)]
enum ClockInner {
    Wall {
        start: Instant,
    },
    Simulated {
        now_ns: AtomicU64,
        moved: Notify,
        sleepers: Sleepers,
    },
}

/// The deadlines that tasks sleeping on a simulated clock wait for, so that whoever moves the
/// clock can move it to the next one (as the test harness does) instead of guessing a step.
#[derive(Debug, Default)]
struct Sleepers {
    /// Deadline in ns → how many sleeps wait for it.
    deadlines: Mutex<BTreeMap<u64, usize>>,
    /// Sleeps that have started waiting, ever: a change says some task ran and slept again.
    parked: AtomicU64,
}

impl Sleepers {
    fn park(&self, deadline: u64) -> Parked<'_> {
        *self.deadlines.lock().entry(deadline).or_default() += 1;
        self.parked.fetch_add(1, Ordering::AcqRel);
        Parked {
            sleepers: self,
            deadline,
        }
    }
}

/// One waiting sleep; dropping it (the sleep woke, or its future was dropped in a `select!`)
/// takes its deadline off the list.
struct Parked<'a> {
    sleepers: &'a Sleepers,
    deadline: u64,
}

impl Drop for Parked<'_> {
    fn drop(&mut self) {
        let mut deadlines = self.sleepers.deadlines.lock();
        if let Some(count) = deadlines.get_mut(&self.deadline) {
            *count -= 1;
            if *count == 0 {
                deadlines.remove(&self.deadline);
            }
        }
    }
}

impl Clock {
    /// Real time, from now.
    pub fn wall() -> Clock {
        Clock {
            inner: Arc::new(ClockInner::Wall {
                start: Instant::now(),
            }),
        }
    }

    /// Simulated time, at zero until [`advance`](Clock::advance)d.
    pub fn simulated() -> Clock {
        Clock {
            inner: Arc::new(ClockInner::Simulated {
                now_ns: AtomicU64::new(0),
                moved: Notify::new(),
                sleepers: Sleepers::default(),
            }),
        }
    }

    /// Whether time moves only when told.
    pub fn is_simulated(&self) -> bool {
        matches!(*self.inner, ClockInner::Simulated { .. })
    }

    /// Time since the clock started.
    pub fn now(&self) -> Duration {
        match &*self.inner {
            ClockInner::Wall { start } => start.elapsed(),
            ClockInner::Simulated { now_ns, .. } => {
                Duration::from_nanos(now_ns.load(Ordering::Acquire))
            }
        }
    }

    /// Moves a simulated clock forward by `by` and wakes whoever sleeps on it. A wall clock
    /// cannot be moved: returns `false` and does nothing.
    pub fn advance(&self, by: Duration) -> bool {
        match &*self.inner {
            ClockInner::Wall { .. } => false,
            ClockInner::Simulated { now_ns, moved, .. } => {
                now_ns.fetch_add(by.as_nanos() as u64, Ordering::AcqRel);
                moved.notify_waiters();
                true
            }
        }
    }

    /// Sets a simulated clock to `to` if that is later than now (time never runs backwards).
    pub fn advance_to(&self, to: Duration) -> bool {
        match &*self.inner {
            ClockInner::Wall { .. } => false,
            ClockInner::Simulated { now_ns, moved, .. } => {
                now_ns.fetch_max(to.as_nanos() as u64, Ordering::AcqRel);
                moved.notify_waiters();
                true
            }
        }
    }

    /// Waits until the clock reads at least `deadline`.
    pub async fn sleep_until(&self, deadline: Duration) {
        match &*self.inner {
            ClockInner::Wall { start } => {
                tokio::time::sleep_until((*start + deadline).into()).await;
            }
            ClockInner::Simulated {
                moved, sleepers, ..
            } => {
                let mut parked = None;
                loop {
                    let notified = moved.notified();
                    if self.now() >= deadline {
                        return;
                    }
                    if parked.is_none() {
                        parked = Some(sleepers.park(nanos(deadline)));
                    }
                    notified.await;
                }
            }
        }
    }

    /// The earliest deadline after now that a task sleeping on this simulated clock waits
    /// for; `None` on a wall clock or when no one sleeps. For the test harness.
    #[cfg(any(test, feature = "testing"))]
    pub(crate) fn next_wake(&self) -> Option<Duration> {
        match &*self.inner {
            ClockInner::Wall { .. } => None,
            ClockInner::Simulated {
                now_ns, sleepers, ..
            } => {
                let now = now_ns.load(Ordering::Acquire);
                let deadlines = sleepers.deadlines.lock();
                let (next, _) = deadlines.range(now.saturating_add(1)..).next()?;
                Some(Duration::from_nanos(*next))
            }
        }
    }

    /// How many sleeps have started waiting on this simulated clock so far (0 on a wall
    /// clock): a count that moves while tasks run and go back to sleep. For the test harness.
    #[cfg(any(test, feature = "testing"))]
    pub(crate) fn sleeps_started(&self) -> u64 {
        match &*self.inner {
            ClockInner::Wall { .. } => 0,
            ClockInner::Simulated { sleepers, .. } => sleepers.parked.load(Ordering::Acquire),
        }
    }

    /// Waits for `duration` of this clock's time.
    pub async fn sleep(&self, duration: Duration) {
        let deadline = self.now() + duration;
        self.sleep_until(deadline).await;
    }
}

/// `d` in whole nanoseconds, as the simulated clock counts (saturating past 584 years).
fn nanos(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl Default for Clock {
    fn default() -> Self {
        Clock::wall()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_clock_moves_only_when_told_and_never_backwards() {
        let clock = Clock::simulated();
        assert_eq!(clock.now(), Duration::ZERO);
        assert!(clock.advance(Duration::from_millis(250)));
        assert_eq!(clock.now(), Duration::from_millis(250));
        clock.advance_to(Duration::from_millis(100));
        assert_eq!(clock.now(), Duration::from_millis(250));
        assert!(!Clock::wall().advance(Duration::from_secs(1)));
    }

    #[tokio::test]
    async fn sleep_on_simulated_clock_wakes_when_time_passes_its_deadline() {
        let clock = Clock::simulated();
        let sleeper = clock.clone();
        let task = tokio::spawn(async move {
            sleeper.sleep(Duration::from_secs(2)).await;
            sleeper.now()
        });
        tokio::task::yield_now().await;
        clock.advance(Duration::from_secs(1));
        for _ in 0..5 {
            tokio::task::yield_now().await;
        }
        assert!(!task.is_finished(), "woke before its deadline");
        clock.advance(Duration::from_secs(1));
        assert_eq!(task.await.unwrap(), Duration::from_secs(2));
    }

    #[tokio::test]
    async fn a_simulated_clock_knows_the_next_deadline_its_sleepers_wait_for() {
        let clock = Clock::simulated();
        assert_eq!(clock.next_wake(), None);
        let sleeper = clock.clone();
        let task = tokio::spawn(async move {
            sleeper.sleep(Duration::from_secs(3)).await;
            sleeper.sleep(Duration::from_secs(1)).await;
        });
        tokio::task::yield_now().await;
        assert_eq!(clock.next_wake(), Some(Duration::from_secs(3)));
        assert_eq!(clock.sleeps_started(), 1);
        clock.advance_to(Duration::from_secs(3));
        tokio::task::yield_now().await;
        assert_eq!(clock.next_wake(), Some(Duration::from_secs(4)));
        // A sleep dropped before its deadline (a `select!` that took another branch) is gone.
        task.abort();
        let _ = task.await;
        assert_eq!(clock.next_wake(), None);
        assert_eq!(clock.sleeps_started(), 2);
    }
}
