//! A subscription's end: reading every matching ring when the subscriber asks for a message.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use parking_lot::{Mutex, RwLock};

use super::lease::{ChunkLease, ReaderClaim, ReaderView};
use super::protocol::SlotRead;
use super::segment::{self, Body, EntryHeader, Pool, Ring, CHUNKS_PER_POOL};
use crate::announce::random_u64;
use crate::envelope::{Encoding, Envelope, Payload, SharedBytes};
use crate::queue::BoundedQueue;
use crate::topic::{TopicPath, TopicPattern};

/// Chunks one reader may hold pinned before it copies further large messages out instead,
/// so that a subscriber that sits on its queue cannot starve the publisher's pool.
pub(super) const MAX_PINS_PER_READER: usize = 4;

/// A subscription's reading of every matching ring.
///
/// There is no reader thread or task: the subscription's own `recv`, `try_recv` and `latest`
/// read the rings, so a message costs the subscriber exactly one wake-up, on the thread that
/// consumes it. Until the subscriber asks, messages wait in the publisher's ring, which drops
/// the oldest when lapped, as the subscription's queue would; for a reliable subscriber, a
/// reliable publisher's ring waits instead (see `flow`), and the reader moves no more into
/// the queue than it has room for.
pub(crate) struct RingReader {
    pub(super) pattern: TopicPattern,
    queue: Arc<BoundedQueue<Envelope>>,
    reliable: bool,
    /// The socket writers ring when this reader sleeps, registered with the runtime of the
    /// first `recv` that waits (not the one the subscription was made on: node code may
    /// wait on a runtime of its own, woken by its own thread's event loop).
    bell: std::os::unix::net::UnixDatagram,
    registered: OnceLock<Option<tokio::net::UnixDatagram>>,
    bell_id: u64,
    attachments: Mutex<HashMap<String, Attached>>,
    origins: RwLock<HashSet<u64>>,
    /// The newest `seq` delivered through zenoh from each publisher whose ring was not read
    /// yet: when the ring is attached, its entries up to there are duplicates.
    zenoh_seen: Mutex<HashMap<u64, u64>>,
}

struct Attached {
    ring: Arc<Ring>,
    /// The ring's origin, read once: a truncated ring reads as zeros.
    origin: u64,
    /// Entries up to this `seq` already came through zenoh.
    delivered_up_to: Option<u64>,
    claim: Arc<ReaderClaim>,
    next: u64,
    topic: TopicPath,
    publisher: Arc<str>,
    pools: HashMap<(u8, u8), Arc<Pool>>,
}

impl RingReader {
    pub(super) fn new(
        pattern: &TopicPattern,
        queue: Arc<BoundedQueue<Envelope>>,
        reliable: bool,
    ) -> Option<RingReader> {
        let bell_id = random_u64();
        match segment::bind_doorbell(bell_id) {
            Ok(bell) => Some(RingReader {
                pattern: pattern.clone(),
                queue,
                reliable,
                bell,
                registered: OnceLock::new(),
                bell_id,
                attachments: Mutex::new(HashMap::new()),
                origins: RwLock::new(HashSet::new()),
                zenoh_seen: Mutex::new(HashMap::new()),
            }),
            Err(e) => {
                tracing::warn!(%pattern, "no shared-memory doorbell, receiving through zenoh: {e}");
                None
            }
        }
    }

    /// Whether messages of `origin` reach this subscription through a ring (its zenoh copies
    /// are then duplicates).
    pub(crate) fn reads_origin(&self, origin: u64) -> bool {
        self.origins.read().contains(&origin)
    }

    /// Notes that a message of `origin` that also went into its ring was delivered through
    /// zenoh, before this subscription read that ring.
    pub(crate) fn note_zenoh_copy(&self, origin: u64, seq: u64) {
        let mut seen = self.zenoh_seen.lock();
        let newest = seen.entry(origin).or_insert(seq);
        *newest = (*newest).max(seq);
    }

    pub(super) fn attach(&self, file: &str, topic: &TopicPath) {
        let mut attachments = self.attachments.lock();
        if attachments.contains_key(file) {
            return;
        }
        let ring = match Ring::open(file) {
            Ok(r) => Arc::new(r),
            Err(e) => {
                tracing::warn!(%topic, "cannot read a publisher's shared memory ({e}); its messages will come through zenoh only if it sends them there");
                return;
            }
        };
        if !crate::process_exists(ring.owner_pid()) {
            return;
        }
        let claimed = ring.claim_reader(std::process::id(), self.bell_id, self.reliable);
        let Some((index, start)) = claimed else {
            tracing::warn!(%topic, "a publisher's ring has {} readers already; this subscriber will not see its messages through shared memory", segment::MAX_READERS);
            return;
        };
        let claim = Arc::new(ReaderClaim {
            ring: ring.clone(),
            index,
            pinned: AtomicUsize::new(0),
            views: Mutex::new(HashMap::new()),
        });
        self.origins.write().insert(ring.origin());
        let delivered_up_to = self.zenoh_seen.lock().remove(&ring.origin());
        attachments.insert(
            file.to_string(),
            Attached {
                origin: ring.origin(),
                next: start,
                delivered_up_to,
                publisher: Arc::from(ring.publisher()),
                ring,
                claim,
                topic: topic.clone(),
                pools: HashMap::new(),
            },
        );
        drop(attachments);
        // Wake a receiver already waiting, so that it arms this ring's doorbell too.
        self.queue.wake();
    }

    /// The rings attached now: file and origin.
    #[cfg(test)]
    pub(super) fn attached(&self) -> Vec<(String, u64)> {
        let attachments = self.attachments.lock();
        attachments
            .iter()
            .map(|(file, a)| (file.clone(), a.origin))
            .collect()
    }

    pub(super) fn detach(&self, file: &str) {
        let removed = self.attachments.lock().remove(file);
        if let Some(a) = removed {
            self.origins.write().remove(&a.origin);
        }
    }

    /// Moves every entry written since the last call into the queue; returns how many.
    pub(crate) fn drain(&self) -> usize {
        let mut moved = 0;
        let mut attachments = self.attachments.lock();
        let mut truncated = Vec::new();
        for (file, attached) in attachments.iter_mut() {
            moved += attached.drain(&self.queue, self.reliable);
            if attached.truncated() {
                truncated.push(file.clone());
            }
        }
        for file in truncated {
            if let Some(a) = attachments.remove(&file) {
                self.origins.write().remove(&a.origin);
                tracing::warn!(
                    topic = %a.topic,
                    "another process truncated the shared memory of `{}`'s ring ({file}); this \
                     subscriber stops reading it (messages read as it happened are dropped)",
                    a.publisher
                );
            }
        }
        moved
    }

    /// Asks every ring's writer to ring the doorbell, unless something is already waiting.
    fn arm(&self) -> bool {
        let attachments = self.attachments.lock();
        for a in attachments.values() {
            a.ring.set_waiting(a.claim.index, true);
        }
        let pending = attachments.values().any(|a| a.ring.head() > a.next);
        if pending {
            for a in attachments.values() {
                a.ring.set_waiting(a.claim.index, false);
            }
        }
        !pending
    }

    fn disarm(&self) {
        for a in self.attachments.lock().values() {
            a.ring.set_waiting(a.claim.index, false);
        }
    }

    /// Waits for the next message from a ring, zenoh or this process.
    pub(crate) async fn recv(&self) -> Option<Envelope> {
        struct Disarm<'a>(&'a RingReader);
        impl Drop for Disarm<'_> {
            fn drop(&mut self) {
                self.0.disarm();
            }
        }
        loop {
            let notified = self.queue.notified();
            if let Some(e) = self.queue.try_pop() {
                return Some(e);
            }
            if self.drain() > 0 {
                continue;
            }
            if self.queue.is_closed() {
                return None;
            }
            if !self.arm() {
                continue;
            }
            let _disarm = Disarm(self);
            let mut bytes = [0u8; 16];
            let bell = self.registered.get_or_init(|| {
                let registered = self
                    .bell
                    .try_clone()
                    .and_then(tokio::net::UnixDatagram::from_std);
                registered
                    .inspect_err(|e| tracing::warn!(pattern = %self.pattern, "the shared-memory doorbell cannot be awaited, polling instead: {e}"))
                    .ok()
            });
            tokio::select! {
                _ = notified => {}
                ready = rung(bell) => match (ready, bell) {
                    // Emptied through the registered socket, which then clears its readiness.
                    (Ok(()), Some(bell)) => while bell.try_recv(&mut bytes).is_ok() {},
                    _ => {
                        // No doorbell, or the runtime it belongs to is gone: poll instead.
                        tokio::time::sleep(Duration::from_millis(1)).await;
                    }
                },
            }
        }
    }
}

/// Resolves when `bell` (a reader's registered doorbell) has a datagram; at once with an
/// error when there is none to wait on.
async fn rung(bell: &Option<tokio::net::UnixDatagram>) -> std::io::Result<()> {
    match bell {
        Some(bell) => bell.readable().await,
        None => Err(std::io::ErrorKind::Unsupported.into()),
    }
}

impl Attached {
    /// Whether another process truncated the ring's file or one of its pools' (their pages
    /// read as zeros now: see `truncation`).
    fn truncated(&self) -> bool {
        self.ring.truncated() || self.pools.values().any(|p| p.truncated())
    }

    /// Moves the entries written since the last call into `queue`; a `reliable` reader stops
    /// where the queue is full, and goes on from there next time. Stops at a truncation: what
    /// it read meanwhile may be zeros, and is dropped.
    fn drain(&mut self, queue: &BoundedQueue<Envelope>, reliable: bool) -> usize {
        let head = self.ring.head();
        let mut moved = 0;
        while self.next < head && !self.truncated() {
            match self.ring.read(self.next) {
                SlotRead::Pending => break,
                SlotRead::Lapped(resume) => {
                    queue.count_dropped(resume - self.next);
                    self.next = resume;
                }
                SlotRead::Entry((header, inline)) => {
                    if self
                        .delivered_up_to
                        .is_some_and(|up_to| header.seq <= up_to)
                    {
                        self.next += 1;
                        continue;
                    }
                    let payload = self.payload(&header, inline);
                    if self.truncated() {
                        queue.count_dropped(1);
                        break;
                    }
                    match (payload, Encoding::from_code(header.encoding)) {
                        (Some(payload), Ok(encoding)) => {
                            let envelope = Envelope {
                                topic: self.topic.clone(),
                                publisher: self.publisher.clone(),
                                timestamp_ns: header.timestamp_ns,
                                seq: header.seq,
                                encoding,
                                payload,
                            };
                            if !reliable {
                                queue.push(envelope);
                            } else if queue.try_push(envelope).is_err() {
                                // Read again once there is room; the writer waits meanwhile.
                                break;
                            }
                            moved += 1;
                        }
                        _ => queue.count_dropped(1),
                    }
                    self.next += 1;
                }
            }
        }
        // Posted after the reads; a writer waiting for it is rung.
        self.ring.set_cursor(self.claim.index, self.next);
        moved
    }

    fn payload(&mut self, header: &EntryHeader, inline: Vec<u8>) -> Option<Payload> {
        let Body::Chunk {
            class,
            pool: index,
            chunk,
            gen,
        } = header.body
        else {
            return Some(Payload::from(inline));
        };
        let chunk = chunk as usize;
        // Another process wrote the entry: a class no pool can have is not used as a shift.
        if chunk >= CHUNKS_PER_POOL || u32::from(class) >= usize::BITS - 8 {
            return None;
        }
        let pool = match self.pools.get(&(class, index)) {
            Some(p) => p.clone(),
            None => {
                let opened = Arc::new(Pool::open(self.ring.name(), class, index).ok()?);
                self.pools.insert((class, index), opened.clone());
                opened
            }
        };
        let key = (class, index, chunk);
        if header.len > pool.chunk_bytes() || !self.claim.view(&pool, key, gen) {
            return None;
        }
        let lease = ChunkLease {
            pool,
            chunk,
            len: header.len,
            bit: self.claim.index,
            reader: Some(ReaderView {
                claim: self.claim.clone(),
                key,
            }),
            source: None,
        };
        if self.claim.pinned.load(Ordering::Relaxed) > MAX_PINS_PER_READER {
            // This subscriber already holds its share of the pool: it pays for a copy.
            return Some(Payload::from(lease.bytes()));
        }
        Some(Payload::from_shared(Arc::new(lease)))
    }
}
