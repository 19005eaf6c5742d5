//! The bounded queue between the bus and one subscriber.
//!
//! A robot would rather act on fresh data than on a backlog, and a slow subscriber must never
//! hold a publisher back, so a full queue drops its *oldest* message and counts the drop. A
//! [`reliable`](crate::Reliability::Reliable) queue instead refuses a message when full, and
//! a reliable publisher waits for the room ([`BoundedQueue::push_within`]).

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use parking_lot::{Condvar, Mutex};
use tokio::sync::Notify;

use crate::qos::Qos;

/// What a subscriber's queue does when a message arrives and the queue is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueueOptions {
    /// How many messages wait at most; at least 1.
    pub capacity: usize,
}

impl Default for QueueOptions {
    fn default() -> Self {
        Self { capacity: 64 }
    }
}

impl QueueOptions {
    /// Keep only the newest message: the right queue for state such as odometry.
    pub fn latest() -> Self {
        Self { capacity: 1 }
    }
}

pub(crate) struct BoundedQueue<T> {
    items: Mutex<VecDeque<T>>,
    capacity: usize,
    /// Shared so that a [`DropCounter`](crate::DropCounter) can read it from anywhere.
    dropped: Arc<AtomicU64>,
    closed: AtomicBool,
    ready: Notify,
    /// Refuses when full instead of dropping: see [`push_within`](Self::push_within).
    reliable: bool,
    /// Signalled when a reliable queue gives up an item, for publishers waiting for room:
    /// async ones on `space`, zenoh's receiving threads on `space_cv`.
    space: Notify,
    space_cv: Condvar,
    /// A wait for room timed out and the subscriber has taken nothing since: further pushes
    /// do not wait (a subscriber that stopped reading costs one `max_block`, not one per
    /// message). Cleared when it takes a message.
    stalled: AtomicBool,
}

impl<T> BoundedQueue<T> {
    /// A best-effort queue of `options.capacity`.
    #[cfg(test)]
    pub(crate) fn new(options: QueueOptions) -> Arc<Self> {
        Self::with_qos(&Qos::from(options))
    }

    /// A queue of `qos.depth` that drops the oldest, or refuses when `qos` is reliable.
    pub(crate) fn with_qos(qos: &Qos) -> Arc<Self> {
        let capacity = qos.depth.max(1);
        Arc::new(Self {
            items: Mutex::new(VecDeque::with_capacity(capacity.min(1024))),
            capacity,
            dropped: Arc::new(AtomicU64::new(0)),
            closed: AtomicBool::new(false),
            ready: Notify::new(),
            reliable: qos.is_reliable(),
            space: Notify::new(),
            space_cv: Condvar::new(),
            stalled: AtomicBool::new(false),
        })
    }

    /// Whether a full queue refuses rather than drops.
    pub(crate) fn is_reliable(&self) -> bool {
        self.reliable
    }

    /// Adds `item` if there is room; gives it back when the queue is full.
    pub(crate) fn try_push(&self, item: T) -> Result<(), T> {
        {
            let mut items = self.items.lock();
            if items.len() >= self.capacity {
                return Err(item);
            }
            items.push_back(item);
        }
        self.ready.notify_one();
        Ok(())
    }

    /// Adds `item`, waiting for room until `deadline`; gives it back if there is none by
    /// then, or if the queue is closed (its subscriber is gone: nothing to wait for). A
    /// stalled queue (an earlier wait timed out and the subscriber took nothing since) gives
    /// it back at once.
    pub(crate) async fn push_within(
        &self,
        item: T,
        deadline: tokio::time::Instant,
    ) -> Result<(), T> {
        let mut item = item;
        if self.stalled.load(Ordering::Acquire) {
            return self.try_push(item);
        }
        loop {
            let room = self.space.notified();
            tokio::pin!(room);
            room.as_mut().enable();
            match self.try_push(item) {
                Ok(()) => return Ok(()),
                Err(back) => item = back,
            }
            if self.is_closed() {
                return Err(item);
            }
            if tokio::time::timeout_at(deadline, room).await.is_err() {
                let pushed = self.try_push(item);
                if pushed.is_err() {
                    self.stalled.store(true, Ordering::Release);
                }
                return pushed;
            }
        }
    }

    /// [`push_within`](Self::push_within) for a thread that may block (zenoh's receiving
    /// thread, which holds the sender back through the transport meanwhile): waits up to
    /// `wait` for room, then drops the oldest as a best-effort queue does; a stalled queue
    /// does not wait. Returns whether it dropped one.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn push_blocking(&self, item: T, wait: std::time::Duration) -> bool {
        let deadline = std::time::Instant::now() + wait;
        {
            let mut items = self.items.lock();
            while items.len() >= self.capacity
                && !self.is_closed()
                && !self.stalled.load(Ordering::Acquire)
            {
                if self.space_cv.wait_until(&mut items, deadline).timed_out() {
                    self.stalled.store(true, Ordering::Release);
                    break;
                }
            }
            if items.len() < self.capacity {
                items.push_back(item);
                drop(items);
                self.ready.notify_one();
                return false;
            }
        }
        self.push(item)
    }

    /// Tells waiting publishers that a reliable queue has room again.
    fn made_room(&self) {
        if self.reliable {
            self.stalled.store(false, Ordering::Release);
            self.space.notify_waiters();
            self.space_cv.notify_all();
        }
    }

    /// Adds `item`, dropping the oldest one if full. Returns whether one was dropped.
    pub(crate) fn push(&self, item: T) -> bool {
        let dropped = {
            let mut items = self.items.lock();
            let dropped = if items.len() >= self.capacity {
                items.pop_front();
                true
            } else {
                false
            };
            items.push_back(item);
            dropped
        };
        if dropped {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        self.ready.notify_one();
        dropped
    }

    pub(crate) fn try_pop(&self) -> Option<T> {
        let item = self.items.lock().pop_front();
        if item.is_some() {
            self.made_room();
        }
        item
    }

    /// The newest item, discarding everything older.
    pub(crate) fn pop_latest(&self) -> Option<T> {
        let latest = {
            let mut items = self.items.lock();
            let latest = items.pop_back();
            items.clear();
            latest
        };
        if latest.is_some() {
            self.made_room();
        }
        latest
    }

    /// Waits for an item; `None` once the queue is closed and empty.
    pub(crate) async fn pop(&self) -> Option<T> {
        loop {
            let notified = self.ready.notified();
            if let Some(item) = self.try_pop() {
                return Some(item);
            }
            if self.closed.load(Ordering::Acquire) {
                return None;
            }
            notified.await;
        }
    }

    /// A future that completes at the next push (or a [`wake`](Self::wake)); created before
    /// checking the queue, it cannot miss one.
    #[cfg_attr(not(m10_shm), allow(dead_code))]
    pub(crate) fn notified(&self) -> tokio::sync::futures::Notified<'_> {
        self.ready.notified()
    }

    /// Wakes a waiting receiver without pushing anything.
    #[cfg_attr(not(m10_shm), allow(dead_code))]
    pub(crate) fn wake(&self) {
        self.ready.notify_one();
    }

    pub(crate) fn is_closed(&self) -> bool {
        self.closed.load(Ordering::Acquire)
    }

    pub(crate) fn close(&self) {
        self.closed.store(true, Ordering::Release);
        self.ready.notify_waiters();
        self.ready.notify_one();
        self.space.notify_waiters();
        // Under the lock, so that a blocked pusher between its check and its wait sees it.
        let _items = self.items.lock();
        self.space_cv.notify_all();
    }

    /// Counts `n` messages lost before they reached the queue (a lapped shared-memory reader).
    #[cfg_attr(not(m10_shm), allow(dead_code))]
    pub(crate) fn count_dropped(&self, n: u64) {
        self.dropped.fetch_add(n, Ordering::Relaxed);
    }

    pub(crate) fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    pub(crate) fn drop_count(&self) -> Arc<AtomicU64> {
        self.dropped.clone()
    }

    pub(crate) fn capacity(&self) -> usize {
        self.capacity
    }

    pub(crate) fn len(&self) -> usize {
        self.items.lock().len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_queue_drops_the_oldest_and_counts_it() {
        let q = BoundedQueue::new(QueueOptions { capacity: 2 });
        assert!(!q.push(1));
        assert!(!q.push(2));
        assert!(q.push(3));
        assert_eq!(q.dropped(), 1);
        assert_eq!(q.try_pop(), Some(2));
        assert_eq!(q.try_pop(), Some(3));
        assert_eq!(q.try_pop(), None);
    }

    #[test]
    fn pop_latest_discards_older_items() {
        let q = BoundedQueue::new(QueueOptions { capacity: 8 });
        for i in 0..5 {
            q.push(i);
        }
        assert_eq!(q.pop_latest(), Some(4));
        assert_eq!(q.len(), 0);
    }

    #[tokio::test]
    async fn a_reliable_queue_that_stopped_being_read_costs_one_wait_not_one_per_message() {
        let q = BoundedQueue::with_qos(&Qos::reliable().depth(1));
        q.try_push(1).unwrap();
        let wait = std::time::Duration::from_millis(30);
        let started = std::time::Instant::now();
        let deadline = tokio::time::Instant::now() + wait;
        assert_eq!(q.push_within(2, deadline).await, Err(2));
        assert!(started.elapsed() >= wait);
        // Stalled: no more waiting, for async publishers or zenoh's thread.
        let started = std::time::Instant::now();
        let far = tokio::time::Instant::now() + std::time::Duration::from_secs(60);
        assert_eq!(q.push_within(3, far).await, Err(3));
        assert!(q.push_blocking(4, std::time::Duration::from_secs(60)));
        assert!(started.elapsed() < std::time::Duration::from_secs(30));
        // Read again, it holds publishers back again.
        assert_eq!(q.try_pop(), Some(4));
        assert_eq!(q.try_push(5), Ok(()));
        let q2 = q.clone();
        let waiting = tokio::spawn(async move { q2.push_within(6, far).await });
        tokio::task::yield_now().await;
        assert_eq!(q.try_pop(), Some(5));
        assert_eq!(waiting.await.unwrap(), Ok(()));
        assert_eq!(q.try_pop(), Some(6));
    }

    #[tokio::test]
    async fn pop_waits_for_a_push_and_ends_on_close() {
        let q = BoundedQueue::new(QueueOptions::default());
        let q2 = q.clone();
        let task = tokio::spawn(async move { (q2.pop().await, q2.pop().await) });
        tokio::task::yield_now().await;
        q.push(7);
        tokio::task::yield_now().await;
        q.close();
        assert_eq!(task.await.unwrap(), (Some(7), None));
    }
}
