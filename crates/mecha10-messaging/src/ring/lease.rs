//! Who holds a chunk inside this process: the publisher's one lease per filled chunk, and a
//! reader's views, counted so that its pin bit is set once per chunk.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use parking_lot::Mutex;

use super::segment::{self, Pool, Ring};

/// The pin bit of holders inside the publishing process (its own in-process subscribers).
pub(super) const LOCAL_BIT: usize = 62;
const _: () = assert!(
    segment::MAX_READERS <= LOCAL_BIT,
    "a reader's bit is not the local one"
);

/// Where a chunk came from, so its own publisher can name it in a ring entry.
pub(super) struct ChunkSource {
    pub(super) ring: String,
    pub(super) class: u8,
    pub(super) pool: u8,
    pub(super) gen: u64,
}

/// A held chunk: the payload of a large message received (or sent) through shared memory.
/// The chunk is not reused while this lives.
pub(crate) struct ChunkLease {
    pub(super) pool: Arc<Pool>,
    pub(super) chunk: usize,
    pub(super) len: usize,
    /// The pin bit of the publishing process (whose one lease per chunk is shared through an
    /// `Arc`) or of the reader whose view this is.
    pub(super) bit: usize,
    pub(super) reader: Option<ReaderView>,
    pub(super) source: Option<ChunkSource>,
}

/// A reader's lease: one of its views of a chunk, counted in its claim.
pub(super) struct ReaderView {
    pub(super) claim: Arc<ReaderClaim>,
    pub(super) key: ChunkKey,
}

impl crate::envelope::SharedBytes for ChunkLease {
    fn bytes(&self) -> &[u8] {
        // SAFETY: the pin this lease holds keeps the publisher off the chunk, and the fill
        // happened before the pin (see `protocol`).
        unsafe { self.pool.chunk(self.chunk, self.len) }
    }
}

impl Drop for ChunkLease {
    fn drop(&mut self) {
        let words = self.pool.words(self.chunk);
        match &self.reader {
            None => words.unpin(self.bit),
            Some(view) => view.claim.let_go(view.key, || words.unpin(self.bit)),
        }
    }
}

/// A chunk of a ring: size class, pool, chunk.
pub(super) type ChunkKey = (u8, u8, usize);

/// A reader's slot in a ring: its pin bit, given back when the last chunk it pinned is let go.
pub(super) struct ReaderClaim {
    pub(super) ring: Arc<Ring>,
    pub(super) index: usize,
    /// Leases alive.
    pub(super) pinned: AtomicUsize,
    /// Leases alive per chunk. The reader's bit in a chunk's pins is one flag however many
    /// entries name the chunk (a publisher may send one buffer twice), so it is set with the
    /// first lease and cleared with the last.
    pub(super) views: Mutex<HashMap<ChunkKey, usize>>,
}

impl ReaderClaim {
    /// A new view of chunk `key` of `pool` at generation `gen`, when it still holds the
    /// entry's bytes.
    pub(super) fn view(&self, pool: &Pool, key: ChunkKey, gen: u64) -> bool {
        let words = pool.words(key.2);
        let mut views = self.views.lock();
        match views.get_mut(&key) {
            // Pinned already: the publisher cannot take it back, so only the generation may
            // be another (an entry of an earlier fill).
            Some(n) if words.is_at(gen) => *n += 1,
            Some(_) => return false,
            None if words.pin(gen, self.index) => {
                views.insert(key, 1);
            }
            None => return false,
        }
        self.pinned.fetch_add(1, Ordering::Relaxed);
        true
    }

    /// Ends a view of chunk `key`, calling `unpin` with the last one.
    fn let_go(&self, key: ChunkKey, unpin: impl FnOnce()) {
        let mut views = self.views.lock();
        if let Some(n) = views.get_mut(&key) {
            *n -= 1;
            if *n == 0 {
                views.remove(&key);
                // Under the lock, so that a new view of the chunk pins it afresh.
                unpin();
            }
        }
        drop(views);
        self.pinned.fetch_sub(1, Ordering::Relaxed);
    }
}

impl Drop for ReaderClaim {
    fn drop(&mut self) {
        self.ring.release_reader(self.index);
    }
}
