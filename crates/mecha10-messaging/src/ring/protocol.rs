//! The ring's two concurrency protocols, written once over a tiny trait for the atomic words
//! they use, so that the real ring (on `std` atomics in shared memory) and the `loom` model
//! checks below (on `loom`'s atomics) run the very same code.
//!
//! **Slots: a seqlock.** Entry `i` lives in slot `i % n`. A slot is a stamp word and then the
//! entry's words. The one writer stores stamp 0, a release fence, the entry's words (relaxed),
//! then stamp `i + 1` (release), then the ring's `head`. A reader loads the stamp (acquire),
//! the entry's words (relaxed), an acquire fence, and the stamp again: when both loads give
//! `i + 1`, no store of a later lap was seen, so the words are entry `i` whole. Every access
//! to a slot is atomic, so a reader racing the writer reads stale or torn *values*, which it
//! then throws away, and never has a data race under Rust's memory model. (If one of the words
//! read came from a later lap, the writer's release fence synchronizes with the reader's
//! acquire fence, so the second stamp load sees 0 or a later stamp.)
//!
//! **Chunks: ownership by pins.** A large payload lives in a chunk whose bytes are plain,
//! non-atomic memory. They are never read while being written, because a chunk has one owner
//! side at a time, decided by its `pins` word (one bit per holder, plus [`WRITER`]):
//! - the writer fills a chunk only after [`ChunkWords::take`] swapped `pins` from 0 to
//!   `WRITER`, so nobody held it; a reader's unpin (a release RMW) is in the release sequence
//!   the writer's successful compare-exchange (acquire) reads from, so every read of the
//!   chunk's previous contents happens before the refill;
//! - a reader reads a chunk only after [`ChunkWords::pin`] set its bit, found `WRITER` clear
//!   and the generation the entry names. Its RMW reads from the release sequence of the
//!   writer's [`hand_over`](ChunkWords::hand_over), so the fill happens before the read; and
//!   while any bit is set, `take` fails, so the bytes do not change under the reader. A pin of
//!   an older generation fails: `take` bumps the generation before the hand-over the pin
//!   synchronizes with.
//!
//! A `pins` bit is a flag, not a count: one holder must not set it twice, or its first unpin
//! would release the chunk under its second view. The ring's readers count their own views of
//! a chunk (`ReaderClaim` in `mod.rs`) and pin it once.

use std::sync::atomic::Ordering::{self, Acquire, Relaxed, Release, SeqCst};

/// The `pins` bit the writer holds while it fills a chunk.
pub(crate) const WRITER: u64 = 1 << 63;

/// The atomic 64-bit word the protocols are written over.
pub(crate) trait Word {
    fn load(&self, order: Ordering) -> u64;
    fn store(&self, value: u64, order: Ordering);
    fn fetch_or(&self, value: u64, order: Ordering) -> u64;
    fn fetch_and(&self, value: u64, order: Ordering) -> u64;
    fn fetch_add(&self, value: u64, order: Ordering) -> u64;
    /// A sequentially consistent compare-exchange.
    fn compare_exchange(&self, current: u64, new: u64) -> Result<u64, u64>;
    /// A fence of the same world as these words.
    fn fence(order: Ordering);
}

macro_rules! impl_word {
    ($atomic:ty, $fence:path) => {
        impl Word for $atomic {
            fn load(&self, order: Ordering) -> u64 {
                <$atomic>::load(self, order)
            }
            fn store(&self, value: u64, order: Ordering) {
                <$atomic>::store(self, value, order)
            }
            fn fetch_or(&self, value: u64, order: Ordering) -> u64 {
                <$atomic>::fetch_or(self, value, order)
            }
            fn fetch_and(&self, value: u64, order: Ordering) -> u64 {
                <$atomic>::fetch_and(self, value, order)
            }
            fn fetch_add(&self, value: u64, order: Ordering) -> u64 {
                <$atomic>::fetch_add(self, value, order)
            }
            fn compare_exchange(&self, current: u64, new: u64) -> Result<u64, u64> {
                <$atomic>::compare_exchange(self, current, new, SeqCst, SeqCst)
            }
            fn fence(order: Ordering) {
                $fence(order)
            }
        }
    };
}

impl_word!(std::sync::atomic::AtomicU64, std::sync::atomic::fence);
#[cfg(test)]
impl_word!(loom::sync::atomic::AtomicU64, loom::sync::atomic::fence);

/// Stores `bytes` into `words`, little-endian, the last word padded with zeros.
pub(crate) fn store_bytes<W: Word>(words: &[W], bytes: &[u8]) {
    assert!(bytes.len() <= words.len() * 8);
    for (word, part) in words.iter().zip(bytes.chunks(8)) {
        let mut b = [0u8; 8];
        b[..part.len()].copy_from_slice(part);
        word.store(u64::from_le_bytes(b), Relaxed);
    }
}

/// Loads `out.len()` bytes from `words`, as [`store_bytes`] stored them.
pub(crate) fn load_bytes<W: Word>(words: &[W], out: &mut [u8]) {
    assert!(out.len() <= words.len() * 8);
    for (word, part) in words.iter().zip(out.chunks_mut(8)) {
        let b = word.load(Relaxed).to_le_bytes();
        part.copy_from_slice(&b[..part.len()]);
    }
}

/// A ring of seqlocked slots: `head` counts the entries written; `words` holds the slots,
/// `stride` words each (a stamp word, then the entry's).
pub(crate) struct Slots<'a, W> {
    pub(crate) head: &'a W,
    pub(crate) words: &'a [W],
    pub(crate) stride: usize,
}

/// What reading one entry gave.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum SlotRead<T> {
    /// The entry, whole.
    Entry(T),
    /// The writer lapped the reader: resume at the given index; entries before it are lost.
    Lapped(u64),
    /// Not written yet.
    Pending,
}

impl<W: Word> Slots<'_, W> {
    fn slots(&self) -> u64 {
        (self.words.len() / self.stride) as u64
    }

    fn slot(&self, index: u64) -> (&W, &[W]) {
        let at = (index % self.slots()) as usize * self.stride;
        let slot = &self.words[at..at + self.stride];
        (&slot[0], &slot[1..])
    }

    /// Entries written so far.
    pub(crate) fn head(&self) -> u64 {
        self.head.load(SeqCst)
    }

    /// Writes entry `index`, which must be the head, with `fill` storing the entry's words
    /// (relaxed). There must be one writer.
    pub(crate) fn write(&self, index: u64, fill: impl FnOnce(&[W])) {
        let (stamp, body) = self.slot(index);
        stamp.store(0, Relaxed);
        W::fence(Release);
        fill(body);
        stamp.store(index + 1, Release);
        self.head.store(index + 1, SeqCst);
    }

    /// Reads entry `index` with `read` loading the entry's words (relaxed). What `read`
    /// returns is only kept when the entry was whole: it may see torn values, so it must not
    /// trust them further than bounds it checks itself.
    pub(crate) fn read<T>(&self, index: u64, read: impl FnOnce(&[W]) -> T) -> SlotRead<T> {
        let slots = self.slots();
        let head = self.head();
        if head <= index {
            return SlotRead::Pending;
        }
        if head > index + slots {
            return SlotRead::Lapped(head - slots + 1);
        }
        let (stamp, body) = self.slot(index);
        let lapped = || SlotRead::Lapped(self.head().saturating_sub(slots - 1).max(index + 1));
        if stamp.load(Acquire) != index + 1 {
            return lapped();
        }
        let value = read(body);
        W::fence(Acquire);
        if stamp.load(Relaxed) != index + 1 {
            return lapped();
        }
        SlotRead::Entry(value)
    }
}

/// The two words that govern one chunk: its `pins` and its generation.
pub(crate) struct ChunkWords<'a, W> {
    pub(crate) pins: &'a W,
    pub(crate) gen: &'a W,
}

impl<W: Word> ChunkWords<'_, W> {
    /// Takes the chunk for the writer to fill, when nobody holds it; returns its new
    /// generation.
    pub(crate) fn take(&self) -> Option<u64> {
        self.pins.compare_exchange(0, WRITER).ok()?;
        Some(self.gen.fetch_add(1, SeqCst) + 1)
    }

    /// Ends the writer's fill: readers may pin the chunk now, and `holders` (bits of the
    /// writer's own process) hold it already.
    pub(crate) fn hand_over(&self, holders: u64) {
        debug_assert_eq!(holders & WRITER, 0);
        if holders != 0 {
            self.pins.fetch_or(holders, SeqCst);
        }
        self.pins.fetch_and(!WRITER, SeqCst);
    }

    /// A holder's pin with `bit` on the chunk at generation `gen`: false, and no pin, while
    /// the writer fills it or when it has been taken back since `gen`.
    pub(crate) fn pin(&self, gen: u64, bit: usize) -> bool {
        let mask = 1u64 << bit;
        let before = self.pins.fetch_or(mask, SeqCst);
        if before & WRITER != 0 || self.gen.load(SeqCst) != gen {
            if before & mask == 0 {
                self.pins.fetch_and(!mask, SeqCst);
            }
            return false;
        }
        true
    }

    /// Whether the chunk is still at generation `gen`, for a holder that has it pinned
    /// already (the writer cannot take it back meanwhile, so the answer stays true).
    pub(crate) fn is_at(&self, gen: u64) -> bool {
        self.gen.load(SeqCst) == gen
    }

    /// Lets go of a pin.
    pub(crate) fn unpin(&self, bit: usize) {
        self.clear(1 << bit);
    }

    /// Clears `bits`: the pins of holders that died, or of the writer ([`WRITER`]) giving up
    /// a chunk it took without handing it over.
    pub(crate) fn clear(&self, bits: u64) {
        self.pins.fetch_and(!bits, SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use loom::cell::UnsafeCell;
    use loom::sync::atomic::AtomicU64;
    use loom::sync::Arc;

    /// Every interleaving of `f`'s threads, or those with at most `preemptions` preemptions.
    /// Each model below finishes in under two seconds in a debug build.
    fn model(preemptions: Option<usize>, f: impl Fn() + Sync + Send + 'static) {
        let mut builder = loom::model::Builder::new();
        builder.preemption_bound = preemptions;
        builder.check(f);
    }

    /// A ring of `slots` slots of a stamp and two words.
    struct TestRing {
        head: AtomicU64,
        words: Vec<AtomicU64>,
    }

    impl TestRing {
        fn new(slots: usize) -> Arc<TestRing> {
            Arc::new(TestRing {
                head: AtomicU64::new(0),
                words: (0..slots * 3).map(|_| AtomicU64::new(0)).collect(),
            })
        }

        fn slots(&self) -> Slots<'_, AtomicU64> {
            Slots {
                head: &self.head,
                words: &self.words,
                stride: 3,
            }
        }
    }

    /// Entry `i`'s words are both `100 + i`: a torn read mixes two entries' values.
    fn write_entry(ring: &TestRing, i: u64) {
        ring.slots().write(i, |body| {
            for w in body {
                w.store(100 + i, Relaxed);
            }
        });
    }

    fn read_entry(ring: &TestRing, i: u64) -> SlotRead<Vec<u64>> {
        ring.slots()
            .read(i, |body| body.iter().map(|w| w.load(Relaxed)).collect())
    }

    #[test]
    fn a_reader_never_accepts_a_torn_slot() {
        // Three preemptions take half a second; unbounded, minutes.
        model(Some(3), || {
            // One slot: every entry after the first overwrites the one being read.
            let ring = TestRing::new(1);
            let writer = {
                let ring = ring.clone();
                loom::thread::spawn(move || (0..3).for_each(|i| write_entry(&ring, i)))
            };
            for i in 0..2 {
                match read_entry(&ring, i) {
                    SlotRead::Entry(words) => assert_eq!(words, [100 + i, 100 + i]),
                    SlotRead::Lapped(resume) => assert!(resume > i),
                    SlotRead::Pending => {}
                }
            }
            writer.join().unwrap();
        });
    }

    #[test]
    fn a_lapped_reader_is_detected() {
        model(None, || {
            let ring = TestRing::new(2);
            write_entry(&ring, 0);
            let writer = {
                let ring = ring.clone();
                loom::thread::spawn(move || (1..3).for_each(|i| write_entry(&ring, i)))
            };
            // Entry 0 is read whole, or found overwritten by entry 2 (which shares its slot).
            let during = read_entry(&ring, 0);
            writer.join().unwrap();
            match during {
                SlotRead::Entry(words) => assert_eq!(words, [100, 100]),
                SlotRead::Lapped(resume) => assert!((1..=2).contains(&resume)),
                SlotRead::Pending => panic!("entry 0 was written before the reader started"),
            }
            // Once the writer is done, entry 0 is gone: the reader resumes at the oldest
            // entry still in the ring.
            assert_eq!(read_entry(&ring, 0), SlotRead::Lapped(2));
            assert_eq!(read_entry(&ring, 1), SlotRead::Entry(vec![101, 101]));
            assert_eq!(read_entry(&ring, 3), SlotRead::Pending);
        });
    }

    /// A chunk's words and its bytes, which are not atomic: loom reports any access to them
    /// that is not ordered by the pins.
    struct TestChunk {
        pins: AtomicU64,
        gen: AtomicU64,
        bytes: UnsafeCell<u64>,
    }

    impl TestChunk {
        fn new() -> Arc<TestChunk> {
            Arc::new(TestChunk {
                pins: AtomicU64::new(0),
                gen: AtomicU64::new(0),
                bytes: UnsafeCell::new(0),
            })
        }

        fn words(&self) -> ChunkWords<'_, AtomicU64> {
            ChunkWords {
                pins: &self.pins,
                gen: &self.gen,
            }
        }

        /// Takes, fills with the generation and hands over, as the ring's publisher does.
        fn fill(&self) -> Option<u64> {
            let gen = self.words().take()?;
            // SAFETY: `take` made the writer the chunk's only holder.
            self.bytes.with_mut(|b| unsafe { *b = gen });
            self.words().hand_over(0);
            Some(gen)
        }

        /// Pins generation `gen` and reads the bytes, as a ring reader does.
        fn read(&self, gen: u64, bit: usize) -> Option<u64> {
            if !self.words().pin(gen, bit) {
                return None;
            }
            // SAFETY: the pin keeps the writer off the bytes.
            let bytes = self.bytes.with(|b| unsafe { *b });
            self.words().unpin(bit);
            Some(bytes)
        }
    }

    #[test]
    fn a_chunk_cannot_be_retaken_while_pinned() {
        model(None, || {
            let chunk = TestChunk::new();
            let first = chunk.fill().unwrap();
            let reader = {
                let chunk = chunk.clone();
                loom::thread::spawn(move || chunk.read(first, 0))
            };
            // The refill races the reader: it either waits for nobody (the reader has not
            // pinned yet, or has let go) or fails; loom checks that its write never overlaps
            // the read.
            let second = chunk.fill();
            let read = reader.join().unwrap();
            assert!(read.is_none() || read == Some(first), "read {read:?}");
            if second.is_none() {
                assert_eq!(read, Some(first), "only a pin keeps the writer off");
            }
            assert_eq!(chunk.pins.load(Relaxed), 0, "every pin was let go");
        });
    }

    #[test]
    fn a_pin_of_a_stale_generation_fails() {
        model(None, || {
            let chunk = TestChunk::new();
            let first = chunk.fill().unwrap();
            let writer = {
                let chunk = chunk.clone();
                loom::thread::spawn(move || {
                    let mut taken = 0;
                    while chunk.fill().is_none() {
                        taken += 1;
                        loom::thread::yield_now();
                    }
                    taken
                })
            };
            // Pinning races the refill, so a pin that succeeds must see the first fill's
            // bytes, never the second's.
            let during = chunk.read(first, 0);
            assert!(during.is_none() || during == Some(first), "read {during:?}");
            writer.join().unwrap();
            assert_eq!(chunk.read(first, 1), None, "the chunk was refilled");
            assert_eq!(chunk.read(first + 1, 1), Some(first + 1));
            assert_eq!(chunk.pins.load(Relaxed), 0);
        });
    }

    #[test]
    fn a_failed_pin_keeps_other_holders_bits() {
        model(None, || {
            let chunk = TestChunk::new();
            let gen = chunk.fill().unwrap();
            assert!(chunk.words().pin(gen, 2));
            let stale = {
                let chunk = chunk.clone();
                loom::thread::spawn(move || chunk.read(gen + 7, 0))
            };
            let retake = chunk.words().take();
            assert_eq!(stale.join().unwrap(), None);
            assert_eq!(retake, None, "bit 2 still holds the chunk");
            assert_eq!(chunk.pins.load(Relaxed), 1 << 2);
            chunk.words().unpin(2);
            assert!(chunk.words().take().is_some());
        });
    }
}
