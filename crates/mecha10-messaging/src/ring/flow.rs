//! Flow control for a reliable writer: it does not overwrite an entry a reliable reader has
//! yet to read, but waits for the reader, bounded by its `max_block`.
//!
//! A reliable reader posts its cursor after reading and rings the writer's doorbell if the
//! writer waits ([`Ring::set_cursor`]; the handshake is in [`protocol`](super::protocol),
//! model-checked there with `loom` in the shape of [`Flow::room`]'s loop). The writer checks the
//! cursors only when one could be behind: after a look, no reader can be `SLOTS` behind
//! before the head reaches the slowest cursor seen plus `SLOTS` (cursors only grow), unless
//! a reader attaches, which moves the ring's readers' generation. Until then a check is two
//! loads.
//!
//! A reader that reads nothing for a whole `max_block` has stalled: the writer warns once
//! and stops waiting for it, and overwrites its oldest unread entries (counted as dropped
//! where it reads) until it reads again. A subscriber in another process that died is not
//! waited for either. This is what a reliable subscriber in another process gets through
//! zenoh as well (it drops its oldest after its own `max_block`).

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use parking_lot::Mutex;

use super::segment::{self, Ring, SLOTS};
use crate::topic::TopicPath;

/// A reliable writer's view of its reliable readers.
pub(super) struct Flow {
    /// Where the writer sleeps; `None` outside a tokio runtime, when it looks again every
    /// millisecond instead.
    bell: Option<tokio::net::UnixDatagram>,
    /// The head below which no reliable reader can be lapped, from the last look.
    check_at: AtomicU64,
    /// The readers' generation at the last look.
    seen: AtomicU64,
    /// Stalled readers: their slot, and their cursor when they stalled.
    stalled: Mutex<HashMap<usize, u64>>,
    topic: TopicPath,
    name: Arc<str>,
}

impl Flow {
    /// The flow of a writer whose doorbell is `bell_id`.
    pub(super) fn new(bell_id: u64, topic: &TopicPath, name: &str) -> Flow {
        let bell = tokio::runtime::Handle::try_current().ok().and_then(|_| {
            match segment::bind_doorbell(bell_id).and_then(tokio::net::UnixDatagram::from_std) {
                Ok(bell) => Some(bell),
                Err(e) => {
                    tracing::debug!(%topic, "no doorbell for a reliable writer, it polls: {e}");
                    None
                }
            }
        });
        Flow {
            bell,
            check_at: AtomicU64::new(0),
            seen: AtomicU64::new(u64::MAX),
            stalled: Mutex::new(HashMap::new()),
            topic: topic.clone(),
            name: Arc::from(name),
        }
    }

    /// A reliable reader that writing the next entry (the ring's head) would lap: its slot
    /// and cursor. Readers that stalled (until their cursor moves) and readers whose process
    /// died do not count.
    pub(super) fn lagging(&self, ring: &Ring) -> Option<(usize, u64)> {
        let generation = ring.readers_generation();
        let head = ring.head();
        if head < self.check_at.load(Ordering::Relaxed)
            && generation == self.seen.load(Ordering::Relaxed)
        {
            return None;
        }
        let mut stalled = self.stalled.lock();
        let mut slowest = head;
        let mut lagging = None;
        for (slot, pid) in ring.reliable_readers() {
            let cursor = ring.cursor(slot);
            match stalled.get(&slot) {
                Some(&at) if at == cursor => continue,
                Some(_) => {
                    stalled.remove(&slot);
                }
                None => {}
            }
            if ring.laps(slot, head) {
                if !crate::process_exists(pid) {
                    continue;
                }
                lagging.get_or_insert((slot, cursor));
            }
            slowest = slowest.min(cursor);
        }
        if lagging.is_none() {
            self.check_at.store(slowest + SLOTS, Ordering::Relaxed);
            self.seen.store(generation, Ordering::Relaxed);
        }
        lagging
    }

    /// Waits, at most `max_block`, until no reliable reader would be lapped by the next entry;
    /// a reader still behind then has stalled.
    pub(super) async fn room(&self, ring: &Ring, max_block: Duration) {
        let deadline = tokio::time::Instant::now() + max_block;
        while self.lagging(ring).is_some() {
            ring.set_writer_waiting(true);
            // Looked at again after the flag: a reader that posted its cursor before seeing
            // the flag is seen here.
            if self.lagging(ring).is_none() {
                ring.set_writer_waiting(false);
                return;
            }
            let rung = tokio::time::timeout_at(deadline, self.rung()).await;
            ring.set_writer_waiting(false);
            if rung.is_err() {
                if let Some((slot, cursor)) = self.lagging(ring) {
                    self.stall(slot, cursor, max_block);
                }
            }
        }
    }

    /// Waits for the doorbell, or a millisecond without one.
    async fn rung(&self) {
        if let Some(bell) = &self.bell {
            if bell.readable().await.is_ok() {
                let mut bytes = [0u8; 16];
                while bell.try_recv(&mut bytes).is_ok() {}
                return;
            }
        }
        // No doorbell, or its runtime is gone: look again shortly.
        tokio::time::sleep(Duration::from_millis(1)).await;
    }

    fn stall(&self, slot: usize, cursor: u64, waited: Duration) {
        self.stalled.lock().insert(slot, cursor);
        tracing::warn!(
            "publisher `{}` of {} waited {waited:?} for a reliable subscriber in another process that read nothing meanwhile: it overwrites that subscriber's oldest unread messages (counted as dropped there) until it reads again",
            self.name,
            self.topic
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ring::segment::{Body, EntryHeader};

    fn fill(ring: &Ring, entries: u64) {
        let header = EntryHeader {
            seq: 0,
            timestamp_ns: 0,
            encoding: 2,
            len: 1,
            body: Body::Inline,
        };
        for index in ring.head()..ring.head() + entries {
            ring.write(index, &header, &[0]);
        }
    }

    fn ring(tag: &str) -> Ring {
        let name = format!("mecha10-{}-tflow{tag}", std::process::id());
        Ring::create(&name, 1, "p", 0).unwrap()
    }

    #[test]
    fn a_reliable_reader_a_whole_ring_behind_is_lagging_a_best_effort_or_dead_one_is_not() {
        let topic = TopicPath::new("/flow").unwrap();
        let ring = ring("lag");
        let flow = Flow::new(1, &topic, "p");
        let (best_effort, _) = ring.claim_reader(std::process::id(), 2, false).unwrap();
        // A pid far above any pid_max stands for a reader that was killed.
        let (dead, _) = ring.claim_reader(2_147_483_000, 3, true).unwrap();
        fill(&ring, SLOTS);
        assert_eq!(flow.lagging(&ring), None);
        let (live, start) = ring.claim_reader(std::process::id(), 4, true).unwrap();
        assert_eq!(
            flow.lagging(&ring),
            None,
            "it just came: nothing to lap yet"
        );
        fill(&ring, SLOTS - 1);
        assert_eq!(flow.lagging(&ring), None, "one slot is still free");
        fill(&ring, 1);
        assert_eq!(flow.lagging(&ring), Some((live, start)));
        ring.set_cursor(live, start + 1);
        assert_eq!(flow.lagging(&ring), None, "it read one");
        for slot in [best_effort, dead, live] {
            ring.release_reader(slot);
        }
    }

    #[test]
    fn a_reader_that_attaches_after_a_look_is_seen_at_the_next() {
        let topic = TopicPath::new("/flow").unwrap();
        let ring = ring("attach");
        let flow = Flow::new(1, &topic, "p");
        fill(&ring, 10);
        // A look with no readers: none can lag before head 10 + SLOTS...
        assert_eq!(flow.lagging(&ring), None);
        // ...unless one attaches meanwhile with an older start, as a reader that read the
        // head before the look but claimed after it does.
        let (slot, _) = ring.claim_reader(std::process::id(), 2, true).unwrap();
        ring.set_cursor(slot, 5);
        fill(&ring, SLOTS - 5);
        assert_eq!(flow.lagging(&ring), Some((slot, 5)));
        ring.release_reader(slot);
    }
}
