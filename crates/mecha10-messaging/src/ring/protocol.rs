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
//!
//! **Reliable readers: cursors and a waiting writer.** A reader posts its cursor, the next
//! entry it will read, after it has read the ones before ([`post_cursor`]); a reliable writer
//! writes entry `h` only while no reliable reader's cursor [`laps`] at `h`. A writer without
//! room sets its `waiting` word ([`set_writer_waiting`]), looks at the cursors once more, and
//! only then sleeps; a reader posts, then loads `waiting` and rings the writer when it is set.
//! A sequentially consistent fence sits between the store and the load on each side, so of a
//! post and a flag at least one sees the other: the writer never sleeps through the post that
//! gave it room. (Fences rather than sequentially consistent accesses: they say the same here,
//! and `loom` models the fences exactly.) And the post, a release store, follows the reader's
//! loads of the slot, which the writer's load of the cursor (an acquire) orders before its
//! overwrite.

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

/// A reader's post: every entry before `next` has been read. Returns whether the writer
/// waits, and is to be rung.
pub(crate) fn post_cursor<W: Word>(cursor: &W, writer_waiting: &W, next: u64) -> bool {
    cursor.store(next, Release);
    W::fence(SeqCst);
    writer_waiting.load(Relaxed) != 0
}

/// Whether writing entry `head` into a ring of `slots` slots would overwrite an entry the
/// reader with `cursor` has yet to read.
pub(crate) fn laps<W: Word>(cursor: &W, head: u64, slots: u64) -> bool {
    head.saturating_sub(cursor.load(Acquire)) >= slots
}

/// The writer is about to sleep until a reader posts (or is awake again); a look at the
/// cursors after this sees every post made before a reader could see the flag.
pub(crate) fn set_writer_waiting<W: Word>(writer_waiting: &W, waiting: bool) {
    writer_waiting.store(u64::from(waiting), Relaxed);
    W::fence(SeqCst);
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

    /// A doorbell that keeps one pending ring, like the datagram socket it stands for.
    struct Bell {
        rung: loom::sync::Mutex<bool>,
        cv: loom::sync::Condvar,
    }

    impl Bell {
        fn ring(&self) {
            *self.rung.lock().unwrap() = true;
            self.cv.notify_one();
        }

        fn wait(&self) {
            let mut rung = self.rung.lock().unwrap();
            while !*rung {
                rung = self.cv.wait(rung).unwrap();
            }
            *rung = false;
        }
    }

    #[test]
    fn a_reliable_writer_never_laps_its_reader_nor_sleeps_through_its_post() {
        // A writer asleep for good would be a deadlock, which loom reports.
        model(Some(3), || {
            let ring = TestRing::new(2);
            let cursor = Arc::new(AtomicU64::new(0));
            let waiting = Arc::new(AtomicU64::new(0));
            let bell = || {
                Arc::new(Bell {
                    rung: loom::sync::Mutex::new(false),
                    cv: loom::sync::Condvar::new(),
                })
            };
            // The writer's doorbell, and the reader's (which the real writer rings only when
            // the reader waits: that half is not modelled here).
            let (bell, reader_bell) = (bell(), bell());
            let writer = {
                let (ring, cursor, waiting, bell, reader_bell) = (
                    ring.clone(),
                    cursor.clone(),
                    waiting.clone(),
                    bell.clone(),
                    reader_bell.clone(),
                );
                loom::thread::spawn(move || {
                    for i in 0..3 {
                        // `Flow::room`'s loop.
                        while laps(&*cursor, i, 2) {
                            set_writer_waiting(&*waiting, true);
                            if laps(&*cursor, i, 2) {
                                bell.wait();
                            }
                            set_writer_waiting(&*waiting, false);
                        }
                        write_entry(&ring, i);
                        reader_bell.ring();
                    }
                })
            };
            for i in 0..3 {
                loop {
                    match read_entry(&ring, i) {
                        SlotRead::Entry(words) => {
                            assert_eq!(words, [100 + i, 100 + i]);
                            break;
                        }
                        SlotRead::Pending => reader_bell.wait(),
                        SlotRead::Lapped(_) => panic!("the writer lapped a reliable reader"),
                    }
                }
                if post_cursor(&*cursor, &*waiting, i + 1) {
                    bell.ring();
                }
            }
            writer.join().unwrap();
        });
    }
}
