//! The same-machine transport: messages between processes of one machine go through a
//! publisher's shared-memory ring instead of through zenoh.
//!
//! zenoh stays the control plane and the path to other machines. Each publisher announces its
//! ring with a liveliness token (`m10/@ring/<host>/<bus>/<topic>/<file>`); subscribers on the
//! same host attach to the rings of matching topics and read them when the subscriber asks
//! for its next message. Each subscription also announces itself
//! (`m10/@sub/<host>/<bus>/<ring?>/<pattern>/<id>`), so a publisher knows whether anyone needs
//! the zenoh copy of a message: a subscriber on another machine, one without shared memory, or
//! a zenoh subscriber that is not Mecha10's. When nobody does, a message costs one slot write
//! and, if a reader sleeps, one futex wake.
//!
//! Subscribers that get a publisher's messages from its ring ignore that publisher's zenoh
//! copies (the envelope header names its origin), so nothing arrives twice.

mod segment;

use std::collections::{HashMap, HashSet};
use std::hash::Hasher;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Weak};
use std::time::Duration;

use parking_lot::{Mutex, RwLock};

use crate::envelope::{Encoding, Envelope, Payload};
use crate::error::{Error, Result};
use crate::queue::BoundedQueue;
use crate::topic::{TopicPath, TopicPattern};
use crate::zenoh_link::{hex, random_u64, unhex};
use segment::{Body, EntryHeader, Pool, Read, Ring, CHUNKS_PER_POOL, INLINE_MAX, WRITER};

pub(crate) use segment::remove_orphans;

/// The pin bit of holders inside the publishing process (its own in-process subscribers).
const LOCAL_BIT: usize = 62;
/// Chunks one reader may hold pinned before it copies further large messages out instead,
/// so that a subscriber that sits on its queue cannot starve the publisher's pool.
const MAX_PINS_PER_READER: usize = 4;

/// What "the same machine" means for shared memory: the same kernel (boot id), the same
/// `/dev/shm` (containers with their own have a different device or inode), and the same
/// network namespace, which scopes the abstract sockets readers sleep on.
pub(crate) fn host_id() -> Option<String> {
    use std::os::unix::fs::MetadataExt;
    let boot = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").ok()?;
    let shm = std::fs::metadata(segment::shm_dir()).ok()?;
    let net = std::fs::metadata("/proc/self/ns/net").ok()?;
    let mut h = std::collections::hash_map::DefaultHasher::new();
    h.write(boot.trim().as_bytes());
    h.write_u64(shm.dev());
    h.write_u64(shm.ino());
    h.write_u64(net.dev());
    h.write_u64(net.ino());
    Some(format!("{:016x}", h.finish()))
}

/// This process's rings: the ones its publishers write and the ones its subscribers read.
pub(crate) struct LocalRings {
    host: String,
    bus: u64,
    session: zenoh::Session,
    files: AtomicU64,
    pool_bytes: usize,
    shared: Arc<Shared>,
    _announcements: zenoh::pubsub::Subscriber<()>,
}

#[derive(Default)]
struct Shared {
    bus: u64,
    /// Rings announced on this machine by other buses: file name to topic.
    rings: Mutex<HashMap<String, TopicPath>>,
    readers: Mutex<Vec<Weak<RingReader>>>,
}

impl LocalRings {
    /// Starts watching for rings on this machine; `None` where shared memory cannot be used.
    pub(crate) async fn start(
        session: &zenoh::Session,
        bus: u64,
        pool_bytes: usize,
    ) -> Result<Option<LocalRings>> {
        let Some(host) = host_id() else {
            return Ok(None);
        };
        let removed = remove_orphans();
        if removed > 0 {
            tracing::debug!("removed {removed} shared-memory files of processes that died");
        }
        let shared = Arc::new(Shared {
            bus,
            ..Default::default()
        });
        let watcher = shared.clone();
        let announcements = session
            .liveliness()
            .declare_subscriber(format!("m10/@ring/{host}/**"))
            .history(true)
            .callback(move |sample| watcher.on_announcement(&sample))
            .await
            .map_err(|e| Error::Transport(e.to_string()))?;
        Ok(Some(LocalRings {
            host,
            bus,
            session: session.clone(),
            files: AtomicU64::new(0),
            pool_bytes,
            shared,
            _announcements: announcements,
        }))
    }

    /// This machine's identity.
    pub(crate) fn host(&self) -> &str {
        &self.host
    }

    /// A ring for a publisher named `publisher` on `topic`, announced to the machine.
    pub(crate) async fn publisher(
        &self,
        topic: &TopicPath,
        publisher: &str,
    ) -> Result<Arc<RingPublisher>> {
        let file = format!(
            "mecha10-{}-{:x}-{}",
            std::process::id(),
            self.bus,
            self.files.fetch_add(1, Ordering::Relaxed)
        );
        let origin = random_u64();
        let ring = Ring::create(&file, origin, publisher)?;
        let token = self
            .session
            .liveliness()
            .declare_token(format!(
                "m10/@ring/{}/{:x}/{}/{file}",
                self.host,
                self.bus,
                hex(topic.as_str())
            ))
            .await
            .map_err(|e| Error::Transport(e.to_string()))?;
        Ok(Arc::new(RingPublisher {
            ring,
            origin,
            state: Mutex::new(PublisherState::default()),
            pool_bytes: self.pool_bytes,
            _token: token,
        }))
    }

    /// Feeds `queue` from every ring on this machine whose topic `pattern` matches, now and
    /// as they appear, until the returned reader is dropped; `None` outside a tokio runtime.
    pub(crate) fn reader(
        &self,
        pattern: &TopicPattern,
        queue: Arc<BoundedQueue<Envelope>>,
    ) -> Option<Arc<RingReader>> {
        let reader = Arc::new(RingReader::new(pattern, queue)?);
        {
            let mut readers = self.shared.readers.lock();
            readers.retain(|r| r.strong_count() > 0);
            readers.push(Arc::downgrade(&reader));
        }
        let rings: Vec<(String, TopicPath)> = self
            .shared
            .rings
            .lock()
            .iter()
            .map(|(f, t)| (f.clone(), t.clone()))
            .collect();
        for (file, topic) in rings {
            if reader.pattern.matches(&topic) {
                reader.attach(&file, &topic);
            }
        }
        Some(reader)
    }
}

impl Shared {
    fn on_announcement(&self, sample: &zenoh::sample::Sample) {
        // m10/@ring/<host>/<bus>/<topic hex>/<file>
        let key = sample.key_expr().as_str();
        let parts: Vec<&str> = key.split('/').collect();
        let [_, _, _, bus, topic, file] = parts[..] else {
            return;
        };
        if u64::from_str_radix(bus, 16).ok() == Some(self.bus) {
            return;
        }
        let Some(topic) = unhex(topic).and_then(|t| TopicPath::new(&t).ok()) else {
            return;
        };
        let readers: Vec<Arc<RingReader>> = self
            .readers
            .lock()
            .iter()
            .filter_map(Weak::upgrade)
            .collect();
        match sample.kind() {
            zenoh::sample::SampleKind::Put => {
                self.rings.lock().insert(file.to_string(), topic.clone());
                for reader in readers {
                    if reader.pattern.matches(&topic) {
                        reader.attach(file, &topic);
                    }
                }
            }
            zenoh::sample::SampleKind::Delete => {
                self.rings.lock().remove(file);
                for reader in readers {
                    reader.detach(file);
                }
            }
        }
    }
}

/// What [`RingPublisher::send`] did with a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Carried {
    /// Written to the ring, which readers of this machine read.
    ToReaders,
    /// Nobody on this machine reads the ring, so there was nothing to write.
    NoReaders,
    /// Not carried (a large payload and a full pool): the caller sends it through zenoh for
    /// everyone, ring readers included.
    No,
}

/// A publisher's ring and chunk pools.
pub(crate) struct RingPublisher {
    ring: Ring,
    origin: u64,
    state: Mutex<PublisherState>,
    pool_bytes: usize,
    _token: zenoh::liveliness::LivelinessToken,
}

#[derive(Default)]
struct PublisherState {
    next: u64,
    classes: HashMap<u8, Classes>,
}

#[derive(Default)]
struct Classes {
    pools: Vec<Arc<Pool>>,
    cursor: usize,
}

/// A chunk a publisher is filling.
pub(crate) struct RingBuf {
    pool: Arc<Pool>,
    ring: String,
    pool_index: u8,
    chunk: usize,
    gen: u64,
    len: usize,
    handed: bool,
}

impl RingBuf {
    pub(crate) fn bytes(&self) -> &[u8] {
        // SAFETY: the publisher holds the writer bit until `into_lease`.
        unsafe { self.pool.chunk(self.chunk, self.len) }
    }

    pub(crate) fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: as above; `&mut self` makes the slice unique.
        unsafe { self.pool.chunk_mut(self.chunk, self.len) }
    }

    /// The filled chunk as a payload: pinned for holders in this process, open to readers.
    pub(crate) fn into_lease(mut self) -> Arc<ChunkLease> {
        self.pool
            .pins(self.chunk)
            .fetch_or(1 << LOCAL_BIT, Ordering::SeqCst);
        self.pool.hand_over(self.chunk);
        self.handed = true;
        Arc::new(ChunkLease {
            pool: self.pool.clone(),
            chunk: self.chunk,
            len: self.len,
            bit: LOCAL_BIT,
            reader: None,
            source: Some(ChunkSource {
                ring: std::mem::take(&mut self.ring),
                class: self.pool.class(),
                pool: self.pool_index,
                gen: self.gen,
            }),
        })
    }
}

impl Drop for RingBuf {
    fn drop(&mut self) {
        if !self.handed {
            self.pool
                .pins(self.chunk)
                .fetch_and(!WRITER, Ordering::SeqCst);
        }
    }
}

/// Where a chunk came from, so its own publisher can name it in a ring entry.
struct ChunkSource {
    ring: String,
    class: u8,
    pool: u8,
    gen: u64,
}

/// A held chunk: the payload of a large message received (or sent) through shared memory.
/// The chunk is not reused while this lives.
pub(crate) struct ChunkLease {
    pool: Arc<Pool>,
    chunk: usize,
    len: usize,
    bit: usize,
    reader: Option<Arc<ReaderClaim>>,
    source: Option<ChunkSource>,
}

impl ChunkLease {
    pub(crate) fn bytes(&self) -> &[u8] {
        // SAFETY: the pin this lease holds keeps the publisher off the chunk.
        unsafe { self.pool.chunk(self.chunk, self.len) }
    }
}

impl Drop for ChunkLease {
    fn drop(&mut self) {
        self.pool.unpin(self.chunk, self.bit);
        if let Some(claim) = &self.reader {
            claim.pinned.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

impl RingPublisher {
    /// The origin this publisher's zenoh headers carry.
    pub(crate) fn origin(&self) -> u64 {
        self.origin
    }

    /// Whether a subscriber of another process on this machine reads the ring.
    pub(crate) fn has_readers(&self) -> bool {
        self.ring.has_readers()
    }

    /// A chunk of at least `len` bytes, or `None` when the pool is full.
    pub(crate) fn buffer(&self, len: usize) -> Option<RingBuf> {
        let class = segment::class_for(len);
        let chunk_bytes = 1usize << class;
        let max_pools = (self.pool_bytes / (chunk_bytes * CHUNKS_PER_POOL)).clamp(1, 8);
        let mut state = self.state.lock();
        let classes = state.classes.entry(class).or_default();
        for attempt in 0..2 {
            let total = classes.pools.len() * CHUNKS_PER_POOL;
            for step in 0..total {
                let at = (classes.cursor + step) % total;
                let pool = &classes.pools[at / CHUNKS_PER_POOL];
                if let Some(gen) = pool.take(at % CHUNKS_PER_POOL) {
                    classes.cursor = at + 1;
                    return Some(RingBuf {
                        pool: pool.clone(),
                        ring: self.ring.name().to_string(),
                        pool_index: (at / CHUNKS_PER_POOL) as u8,
                        chunk: at % CHUNKS_PER_POOL,
                        gen,
                        len,
                        handed: false,
                    });
                }
            }
            if classes.pools.len() < max_pools {
                let index = classes.pools.len() as u8;
                match Pool::create(self.ring.name(), class, index) {
                    Ok(pool) => {
                        classes.cursor = classes.pools.len() * CHUNKS_PER_POOL;
                        classes.pools.push(Arc::new(pool));
                        continue;
                    }
                    Err(e) => {
                        tracing::debug!("no new shared-memory pool: {e}");
                        return None;
                    }
                }
            }
            if attempt == 0 {
                // Readers that died holding pins would keep their chunks forever.
                let dead = self.ring.reap_dead_readers();
                if dead == 0 {
                    return None;
                }
                for pool in &classes.pools {
                    pool.clear_bits(dead);
                }
                for i in 0..segment::MAX_READERS {
                    if dead & (1 << i) != 0 {
                        self.ring.release_reader(i);
                    }
                }
            }
        }
        None
    }

    /// Writes `envelope` into the ring for its readers, if it has any.
    pub(crate) fn send(&self, envelope: &Envelope) -> Carried {
        if !self.ring.has_readers() {
            return Carried::NoReaders;
        }
        let len = envelope.payload.len();
        let mut header = EntryHeader {
            seq: envelope.seq,
            timestamp_ns: envelope.timestamp_ns,
            encoding: envelope.encoding.code(),
            len,
            body: Body::Inline,
        };
        let own_chunk = envelope.payload.chunk().and_then(|lease| {
            let source = lease.source.as_ref()?;
            (source.ring == self.ring.name()).then_some((lease, source))
        });
        let mut copied = None;
        if let Some((lease, source)) = own_chunk {
            header.body = Body::Chunk {
                class: source.class,
                pool: source.pool,
                chunk: lease.chunk as u8,
                gen: source.gen,
            };
        } else if len > INLINE_MAX {
            let Some(mut buf) = self.buffer(len) else {
                return Carried::No;
            };
            buf.bytes_mut().copy_from_slice(&envelope.payload.bytes());
            header.body = Body::Chunk {
                class: buf.pool.class(),
                pool: buf.pool_index,
                chunk: buf.chunk as u8,
                gen: buf.gen,
            };
            // Held by this process until the ring entry has been written, then left to
            // readers; the chunk goes back to the pool when they are done with it.
            copied = Some(buf.into_lease());
        }
        let mut state = self.state.lock();
        let index = state.next;
        state.next += 1;
        if header.body == Body::Inline {
            self.ring.write(index, &header, &envelope.payload.bytes());
        } else {
            self.ring.write(index, &header, &[]);
        }
        drop(state);
        drop(copied);
        Carried::ToReaders
    }
}

/// A subscription's reading of every matching ring.
///
/// There is no reader thread or task: the subscription's own `recv`, `try_recv` and `latest`
/// read the rings, so a message costs the subscriber exactly one wake-up, on the thread that
/// consumes it. Until the subscriber asks, messages wait in the publisher's ring, which drops
/// the oldest when lapped, as the subscription's queue would.
pub(crate) struct RingReader {
    pattern: TopicPattern,
    queue: Arc<BoundedQueue<Envelope>>,
    bell: tokio::net::UnixDatagram,
    bell_id: u64,
    attachments: Mutex<HashMap<String, Attached>>,
    origins: RwLock<HashSet<u64>>,
    /// The newest `seq` delivered through zenoh from each publisher whose ring was not read
    /// yet: when the ring is attached, its entries up to there are duplicates.
    zenoh_seen: Mutex<HashMap<u64, u64>>,
}

struct Attached {
    ring: Arc<Ring>,
    /// Entries up to this `seq` already came through zenoh.
    delivered_up_to: Option<u64>,
    claim: Arc<ReaderClaim>,
    next: u64,
    topic: TopicPath,
    publisher: Arc<str>,
    pools: HashMap<(u8, u8), Arc<Pool>>,
}

/// A reader's slot in a ring: its pin bit, given back when the last chunk it pinned is let go.
struct ReaderClaim {
    ring: Arc<Ring>,
    index: usize,
    pinned: AtomicUsize,
}

impl Drop for ReaderClaim {
    fn drop(&mut self) {
        self.ring.release_reader(self.index);
    }
}

impl RingReader {
    fn new(pattern: &TopicPattern, queue: Arc<BoundedQueue<Envelope>>) -> Option<RingReader> {
        // The doorbell is registered with the runtime the subscription is made on.
        tokio::runtime::Handle::try_current().ok()?;
        let bell_id = random_u64();
        let bell = segment::doorbell(bell_id)
            .and_then(|addr| std::os::unix::net::UnixDatagram::bind_addr(&addr))
            .and_then(|s| s.set_nonblocking(true).map(|()| s))
            .and_then(tokio::net::UnixDatagram::from_std);
        match bell {
            Ok(bell) => Some(RingReader {
                pattern: pattern.clone(),
                queue,
                bell,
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

    fn attach(&self, file: &str, topic: &TopicPath) {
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
        if !segment::pid_alive(ring.owner_pid()) {
            return;
        }
        let Some(index) = ring.claim_reader(std::process::id(), self.bell_id) else {
            tracing::warn!(%topic, "a publisher's ring has {} readers already; this subscriber will not see its messages through shared memory", segment::MAX_READERS);
            return;
        };
        let claim = Arc::new(ReaderClaim {
            ring: ring.clone(),
            index,
            pinned: AtomicUsize::new(0),
        });
        self.origins.write().insert(ring.origin());
        let delivered_up_to = self.zenoh_seen.lock().remove(&ring.origin());
        attachments.insert(
            file.to_string(),
            Attached {
                next: ring.head(),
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

    fn detach(&self, file: &str) {
        let removed = self.attachments.lock().remove(file);
        if let Some(a) = removed {
            self.origins.write().remove(&a.ring.origin());
        }
    }

    /// Moves every entry written since the last call into the queue; returns how many.
    pub(crate) fn drain(&self) -> usize {
        let mut moved = 0;
        let mut attachments = self.attachments.lock();
        for attached in attachments.values_mut() {
            moved += attached.drain(&self.queue);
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
            tokio::select! {
                _ = notified => {}
                ready = self.bell.readable() => {
                    if ready.is_ok() {
                        while self.bell.try_recv(&mut bytes).is_ok() {}
                    } else {
                        // The runtime the doorbell belongs to is gone: poll instead.
                        tokio::time::sleep(Duration::from_millis(1)).await;
                    }
                }
            }
        }
    }
}

impl Attached {
    fn drain(&mut self, queue: &BoundedQueue<Envelope>) -> usize {
        let head = self.ring.head();
        let mut moved = 0;
        while self.next < head {
            match self.ring.read(self.next) {
                Read::Lapped(resume) => {
                    queue.count_dropped(resume - self.next);
                    self.next = resume;
                }
                Read::Entry(header, inline) => {
                    self.next += 1;
                    if self
                        .delivered_up_to
                        .is_some_and(|up_to| header.seq <= up_to)
                    {
                        continue;
                    }
                    let payload = self.payload(&header, inline);
                    match (payload, Encoding::from_code(header.encoding)) {
                        (Some(payload), Ok(encoding)) => {
                            queue.push(Envelope {
                                topic: self.topic.clone(),
                                publisher: self.publisher.clone(),
                                timestamp_ns: header.timestamp_ns,
                                seq: header.seq,
                                encoding,
                                payload,
                            });
                            moved += 1;
                        }
                        _ => queue.count_dropped(1),
                    }
                }
            }
        }
        moved
    }

    fn payload(&mut self, header: &EntryHeader, inline: Vec<u8>) -> Option<Payload> {
        let Body::Chunk {
            class,
            pool,
            chunk,
            gen,
        } = header.body
        else {
            return Some(Payload::from(inline));
        };
        let chunk = chunk as usize;
        if chunk >= CHUNKS_PER_POOL {
            return None;
        }
        let pool = match self.pools.get(&(class, pool)) {
            Some(p) => p.clone(),
            None => {
                let opened = Arc::new(Pool::open(self.ring.name(), class, pool).ok()?);
                self.pools.insert((class, pool), opened.clone());
                opened
            }
        };
        if header.len > pool.chunk_bytes() || !pool.pin(chunk, gen, self.claim.index) {
            return None;
        }
        let lease = ChunkLease {
            pool,
            chunk,
            len: header.len,
            bit: self.claim.index,
            reader: Some(self.claim.clone()),
            source: None,
        };
        if self.claim.pinned.fetch_add(1, Ordering::Relaxed) >= MAX_PINS_PER_READER {
            // This subscriber already holds its share of the pool: it pays for a copy.
            return Some(Payload::from(lease.bytes()));
        }
        Some(Payload::from_chunk(Arc::new(lease)))
    }
}
