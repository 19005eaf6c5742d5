//! Time as nodes see it: the wall clock, or a simulated clock that a simulator or a test moves.
//!
//! Behavior and node logic read time from [`Context::now`](crate::Context::now) and wait with
//! [`Context::sleep`](crate::Context::sleep), never from `Instant::now()`, so that a simulation
//! can run faster than real time and a test can step time exactly.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::Notify;

/// A source of monotonic time, counted from the clock's start. Clones share the clock.
#[derive(Clone, Debug)]
pub struct Clock {
    inner: Arc<ClockInner>,
}

#[derive(Debug)]
enum ClockInner {
    Wall { start: Instant },
    Simulated { now_ns: AtomicU64, moved: Notify },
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
            ClockInner::Simulated { now_ns, moved } => {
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
            ClockInner::Simulated { now_ns, moved } => {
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
            ClockInner::Simulated { moved, .. } => loop {
                let notified = moved.notified();
                if self.now() >= deadline {
                    return;
                }
                notified.await;
            },
        }
    }

    /// Waits for `duration` of this clock's time.
    pub async fn sleep(&self, duration: Duration) {
        let deadline = self.now() + duration;
        self.sleep_until(deadline).await;
    }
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
}
