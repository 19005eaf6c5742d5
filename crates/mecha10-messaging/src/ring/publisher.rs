//! A publisher's end of its ring: writing entries, and filling chunks from its pools.

use std::any::Any;
use std::collections::HashMap;
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use parking_lot::Mutex;

use super::flow::Flow;
use super::lease::{ChunkLease, ChunkSource, LOCAL_BIT};
use super::protocol::WRITER;
use super::segment::{self, Body, EntryHeader, Pool, Ring, CHUNKS_PER_POOL, INLINE_MAX};

use crate::envelope::{Envelope, PayloadBuf, SharedBuf, SharedBytes};
use crate::error::Result;
use crate::transport::{Outlet, Plan};

/// What [`RingPublisher::write`] did with a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Carried {
    /// Written to the ring, which readers of this machine read.
    ToReaders,
    /// Not carried (a large payload and a full pool, or a reliable reader not yet past the
    /// slot): the caller sends it through zenoh for everyone, ring readers included.
    No,
}

/// A publisher's ring and chunk pools.
pub(crate) struct RingPublisher {
    ring: Ring,
    origin: u64,
    state: Mutex<PublisherState>,
    pool_bytes: usize,
    /// A reliable publisher's view of its reliable readers, whom it waits for.
    flow: Option<Flow>,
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
    /// Per chunk (`pool * CHUNKS_PER_POOL + chunk`), the last ring entry that named it.
    named: Vec<Option<u64>>,
}

impl Classes {
    /// Whether an attached reader has yet to read the last entry that named chunk `at`.
    fn unread(&self, at: usize, oldest_unread: Option<u64>) -> bool {
        match (self.named.get(at).copied().flatten(), oldest_unread) {
            (Some(entry), Some(oldest)) => entry >= oldest,
            _ => false,
        }
    }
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

impl SharedBuf for RingBuf {
    fn bytes(&self) -> &[u8] {
        // SAFETY: the publisher holds the writer bit until `into_lease`.
        unsafe { self.pool.chunk(self.chunk, self.len) }
    }

    fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: as above; `&mut self` makes the slice unique.
        unsafe { self.pool.chunk_mut(self.chunk, self.len) }
    }

    fn into_shared(self: Box<Self>) -> Arc<dyn SharedBytes> {
        self.into_lease()
    }
}

impl RingBuf {
    /// The filled chunk as a payload: pinned for holders in this process, open to readers.
    pub(crate) fn into_lease(mut self) -> Arc<ChunkLease> {
        self.pool.words(self.chunk).hand_over(1 << LOCAL_BIT);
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
            self.pool.words(self.chunk).clear(WRITER);
        }
    }
}

impl RingPublisher {
    pub(super) fn new(
        ring: Ring,
        origin: u64,
        pool_bytes: usize,
        token: zenoh::liveliness::LivelinessToken,
        flow: Option<Flow>,
    ) -> RingPublisher {
        RingPublisher {
            ring,
            origin,
            state: Mutex::new(PublisherState::default()),
            pool_bytes,
            flow,
            _token: token,
        }
    }

    /// Whether a subscriber of another process on this machine reads the ring.
    #[cfg(test)]
    pub(crate) fn has_readers(&self) -> bool {
        self.ring.has_readers()
    }

    /// A chunk of at least `len` bytes, or `None` when the pool is full.
    pub(crate) fn buffer(&self, len: usize) -> Option<RingBuf> {
        let class = segment::class_for(len);
        let chunk_bytes = 1usize << class;
        let max_pools = (self.pool_bytes / (chunk_bytes * CHUNKS_PER_POOL)).clamp(1, 8);
        let oldest_unread = self.ring.oldest_unread();
        let mut state = self.state.lock();
        for attempt in 0..2 {
            let classes = state.classes.entry(class).or_default();
            let total = classes.pools.len() * CHUNKS_PER_POOL;
            let can_grow = classes.pools.len() < max_pools;
            for step in 0..total {
                let at = (classes.cursor + step) % total;
                // Unpinned, but a reader that is behind has yet to read it: reusing it would
                // lose that message, so a new pool comes first.
                if can_grow && classes.unread(at, oldest_unread) {
                    continue;
                }
                let pool = &classes.pools[at / CHUNKS_PER_POOL];
                if let Some(gen) = pool.words(at % CHUNKS_PER_POOL).take() {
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
                        classes
                            .named
                            .resize(classes.pools.len() * CHUNKS_PER_POOL, None);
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
                // Of every size class: the reader slots are given back below, and a bit left
                // in another class's pool would hold its chunk for good.
                for pool in state.classes.values().flat_map(|c| &c.pools) {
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

    /// Writes `envelope` into the ring for its readers. Whether it has any is the caller's
    /// question, asked once per message (the fan-out's plan).
    pub(crate) fn write(&self, envelope: &Envelope) -> Carried {
        let len = envelope.payload.len();
        let mut header = EntryHeader {
            seq: envelope.seq,
            timestamp_ns: envelope.timestamp_ns,
            encoding: envelope.encoding.code(),
            len,
            body: Body::Inline,
        };
        let own_chunk = envelope.payload.shared().and_then(|shared| {
            let lease = (shared as &dyn Any).downcast_ref::<ChunkLease>()?;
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
        // Two sends at once on one publisher may both have waited for one free slot: the
        // second does not take it from a reliable reader, zenoh carries it instead.
        if let Some(flow) = &self.flow {
            if flow.lagging(&self.ring).is_some() {
                return Carried::No;
            }
        }
        let index = state.next;
        state.next += 1;
        if let Body::Chunk {
            class, pool, chunk, ..
        } = header.body
        {
            let at = usize::from(pool) * CHUNKS_PER_POOL + usize::from(chunk);
            if let Some(named) = state
                .classes
                .get_mut(&class)
                .and_then(|c| c.named.get_mut(at))
            {
                *named = Some(index);
            }
        }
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

/// The ring as a publisher's outlet: to the subscribers of other processes on this machine.
impl Outlet for RingPublisher {
    fn reach(&self, plan: &mut Plan) {
        plan.same_machine = self.ring.has_readers();
        plan.origin = self.origin;
    }

    fn send(&self, envelope: &Envelope, plan: &mut Plan) -> Result<()> {
        if plan.same_machine {
            // Not carried (a large payload and a full pool): zenoh carries it for everyone.
            plan.in_ring = self.write(envelope) == Carried::ToReaders;
        }
        Ok(())
    }

    fn buffer(&self, len: usize) -> Option<PayloadBuf> {
        RingPublisher::buffer(self, len).map(|buf| PayloadBuf::shared(Box::new(buf)))
    }

    fn room(&self, max_block: Duration) -> Option<Pin<Box<dyn Future<Output = ()> + Send + '_>>> {
        let flow = self.flow.as_ref()?;
        flow.lagging(&self.ring)?;
        Some(Box::pin(flow.room(&self.ring, max_block)))
    }
}
