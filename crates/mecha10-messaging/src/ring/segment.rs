//! Shared-memory segments of the same-machine transport: a publisher's ring of message slots
//! and its pools of large-payload chunks, laid out for other processes to map.
//!
//! A ring is one file in `/dev/shm`:
//!
//! | offset | what |
//! |---|---|
//! | 0 | magic `M10RING1`, origin (u64), owner pid (u32), publisher name |
//! | 512 | `head`: entries written so far (u64) |
//! | 640 | [`MAX_READERS`] reader slots: the pid of each attached reader, 0 when free |
//! | 1024 | [`MAX_READERS`] `waiting` words: set by a reader about to sleep |
//! | 1536 | [`MAX_READERS`] doorbell ids (u64): where each reader sleeps |
//! | 2048 | [`MAX_READERS`] cursors (u64): the next entry each reader will read |
//! | 2560 | [`MAX_READERS`] `reliable` words (u32): set by a reader a reliable writer waits for |
//! | 3072 | `writer waiting` (u64): set by a reliable writer about to sleep |
//! | 3080 | the writer's doorbell id (u64) |
//! | 3088 | readers' generation (u64): counts claims and releases of reader slots |
//! | 4096 | [`SLOTS`] slots of [`SLOT_BYTES`]: a 64-byte header, then up to [`INLINE_MAX`] bytes |
//!
//! Entry `s` lives in slot `s % SLOTS`. Its header's first word is `s + 1` once written and 0
//! while being written, so a reader that copies a slot and finds the word unchanged knows it
//! read a whole entry (a seqlock); a changed word means the writer lapped the reader, and the
//! entries in between are counted as dropped. A best-effort writer never waits for readers; a
//! reliable one waits for its reliable readers (below). Every byte
//! of a ring is read and written as atomic words, so racing the writer is not a data race;
//! the protocol itself, and why it holds, is in [`protocol`](super::protocol).
//!
//! A reader with nothing to read sets its `waiting` word, checks the head once more, and
//! sleeps on a Unix datagram socket (abstract name `mecha10/bell/<id>`, see [`doorbell`]);
//! the writer, after moving the head, sends one byte to each waiting reader's doorbell. The
//! socket sits in the subscriber's async runtime, so the byte wakes the very task that asked
//! for the next message: one wake-up from publisher to subscriber.
//!
//! A reliable reader (a `reliable` subscription) marks its slot, and its cursor is then a
//! promise rather than a hint: it posts the cursor (sequentially consistent) only after it
//! has read the entries before it, and a reliable writer does not write entry `h` while such a
//! reader's cursor is `SLOTS` or more behind `h`. The writer waits instead: it sets `writer
//! waiting`, checks the cursors once more, and sleeps on its own doorbell; a reader that posts
//! its cursor and sees the flag rings it. The same handshake as a reader's, the other way.
//!
//! A payload larger than a slot lives in a pool chunk. A pool is a file of [`CHUNKS_PER_POOL`]
//! chunks of one power-of-two size, each with a `pins` word (one bit per attached reader, plus
//! [`WRITER`](super::protocol::WRITER) while the publisher fills it) and a generation. The
//! publisher takes a chunk only when no bit is set; a reader sets its bit and then checks the
//! generation the entry names, so a chunk is never rewritten while a subscriber holds a view
//! of it. Chunk bytes are plain memory, handed from writer to readers and back by the pins,
//! never accessed by both at once.

use std::fs::OpenOptions;
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use super::protocol::{self, load_bytes, store_bytes, ChunkWords, SlotRead, Slots};
use crate::error::{Error, Result};

const MAGIC: u64 = u64::from_le_bytes(*b"M10RING1");
/// Slots in a ring: how far a reader may fall behind before it loses entries.
pub(crate) const SLOTS: u64 = 1024;
/// Bytes per slot, header included.
pub(crate) const SLOT_BYTES: usize = 1024;
const SLOT_HEADER: usize = 64;
const SLOT_WORDS: usize = SLOT_BYTES / 8;
/// Words of a slot's header after its stamp.
const HEADER_WORDS: usize = SLOT_HEADER / 8 - 1;
/// The largest payload carried in a slot itself.
pub(crate) const INLINE_MAX: usize = SLOT_BYTES - SLOT_HEADER;
/// Readers one ring can have attached at once: their pin bits are 0 to 61, below the
/// publishing process's own (62) and [`WRITER`](super::protocol::WRITER) (63).
pub(crate) const MAX_READERS: usize = 62;
/// Chunks per pool file.
pub(crate) const CHUNKS_PER_POOL: usize = 4;
const NAME_MAX: usize = 400;

const RING_HEADER: usize = 4096;
const OFF_MAGIC: usize = 0;
const OFF_ORIGIN: usize = 8;
const OFF_PID: usize = 16;
const OFF_NAME_LEN: usize = 20;
const OFF_NAME: usize = 24;
const OFF_HEAD: usize = 512;
const OFF_READERS: usize = 640;
const OFF_WAITING: usize = 1024;
const OFF_BELLS: usize = 1536;
const OFF_CURSORS: usize = 2048;
const OFF_RELIABLE: usize = 2560;
const OFF_WRITER_WAITING: usize = 3072;
const OFF_WRITER_BELL: usize = 3080;
const OFF_READERS_GEN: usize = 3088;
const RING_BYTES: usize = RING_HEADER + SLOTS as usize * SLOT_BYTES;

const POOL_HEADER: usize = 4096;
const POOL_META: usize = 16;

/// The directory shared memory lives in.
pub(crate) fn shm_dir() -> &'static Path {
    Path::new("/dev/shm")
}

/// A shared mapping of one file in `/dev/shm`.
pub(crate) struct Mapping {
    ptr: *mut u8,
    len: usize,
    path: PathBuf,
    owner: bool,
    /// Its range, registered against another process truncating the file.
    guard: super::truncation::Guard,
}

// The mapping is plain shared memory; a ring's and a pool header's words are only accessed
// atomically, and chunk bytes only by their holder under the pin protocol.
unsafe impl Send for Mapping {}
unsafe impl Sync for Mapping {}

fn io_error(what: &str, path: &Path, e: std::io::Error) -> Error {
    Error::Transport(format!("{what} {}: {e}", path.display()))
}

impl Mapping {
    /// Creates `name` of `len` zeroed bytes, failing if it exists. The file is removed when
    /// the mapping is dropped.
    fn create(name: &str, len: usize) -> Result<Mapping> {
        let path = shm_dir().join(name);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&path)
            .map_err(|e| io_error("creating", &path, e))?;
        if let Err(e) = file.set_len(len as u64) {
            let _ = std::fs::remove_file(&path);
            return Err(io_error("sizing", &path, e));
        }
        Self::map(file, len, path, true)
    }

    /// Maps an existing `name` written by another process.
    fn open(name: &str) -> Result<Mapping> {
        let path = shm_dir().join(name);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| io_error("opening", &path, e))?;
        let len = file
            .metadata()
            .map_err(|e| io_error("reading", &path, e))?
            .len() as usize;
        Self::map(file, len, path, false)
    }

    fn map(file: std::fs::File, len: usize, path: PathBuf, owner: bool) -> Result<Mapping> {
        // SAFETY: a fresh shared mapping of a whole file we hold open; the kernel keeps the
        // pages alive until `munmap`, even once the file is unlinked.
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            let e = std::io::Error::last_os_error();
            if owner {
                let _ = std::fs::remove_file(&path);
            }
            return Err(io_error("mapping", &path, e));
        }
        Ok(Mapping {
            ptr: ptr.cast(),
            len,
            path,
            owner,
            guard: super::truncation::Guard::register(ptr.cast(), len),
        })
    }

    /// Whether another process truncated the file: its pages read as zeros now (see
    /// `truncation`), and whoever reads it should stop.
    pub(crate) fn truncated(&self) -> bool {
        self.guard.truncated()
    }

    fn u32_at(&self, off: usize) -> &AtomicU32 {
        assert!(off % 4 == 0 && off + 4 <= self.len);
        // SAFETY: in bounds, aligned (the mapping is page-aligned), and only ever accessed
        // atomically by every process.
        unsafe { &*self.ptr.add(off).cast::<AtomicU32>() }
    }

    fn u64_at(&self, off: usize) -> &AtomicU64 {
        assert!(off % 8 == 0 && off + 8 <= self.len);
        // SAFETY: as for `u32_at`.
        unsafe { &*self.ptr.add(off).cast::<AtomicU64>() }
    }

    /// The `count` words at `off`.
    fn words(&self, off: usize, count: usize) -> &[AtomicU64] {
        assert!(off % 8 == 0 && off + 8 * count <= self.len);
        // SAFETY: as for `u32_at`: every process only accesses these words atomically (the
        // ring's slots and header, never a pool's chunks).
        unsafe { std::slice::from_raw_parts(self.ptr.add(off).cast::<AtomicU64>(), count) }
    }

    /// The bytes at `off..off + len`.
    ///
    /// # Safety
    /// The caller must hold the range by the pool protocol (the writer bit, or a pin with a
    /// checked generation) for as long as the slice lives.
    pub(crate) unsafe fn slice(&self, off: usize, len: usize) -> &[u8] {
        assert!(off + len <= self.len);
        std::slice::from_raw_parts(self.ptr.add(off), len)
    }

    /// The bytes at `off..off + len`, writable.
    ///
    /// # Safety
    /// As for [`slice`](Self::slice), and the caller is the publisher holding
    /// [`WRITER`](super::protocol::WRITER).
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn slice_mut(&self, off: usize, len: usize) -> &mut [u8] {
        assert!(off + len <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(off), len)
    }
}

impl Drop for Mapping {
    fn drop(&mut self) {
        // Unguarded first: a fault in the range from now on is not a truncation.
        drop(std::mem::replace(
            &mut self.guard,
            super::truncation::Guard::none(),
        ));
        // SAFETY: unmapping exactly what `map` mapped; nothing borrows it any more (slices
        // handed out hold an `Arc` to the mapping).
        unsafe { libc::munmap(self.ptr.cast(), self.len) };
        if self.owner {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// The address of doorbell `id`: a socket a reader sleeps on.
pub(crate) fn doorbell(id: u64) -> std::io::Result<std::os::unix::net::SocketAddr> {
    use std::os::linux::net::SocketAddrExt;
    std::os::unix::net::SocketAddr::from_abstract_name(format!("mecha10/bell/{id:016x}"))
}

/// Binds doorbell `id`, non-blocking, for its owner to sleep on once it registers the
/// socket with the runtime it waits in.
pub(crate) fn bind_doorbell(id: u64) -> std::io::Result<std::os::unix::net::UnixDatagram> {
    let socket = std::os::unix::net::UnixDatagram::bind_addr(&doorbell(id)?)?;
    socket.set_nonblocking(true)?;
    Ok(socket)
}

/// Where an entry's payload is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Body {
    /// In the slot itself.
    Inline,
    /// In chunk `chunk` of pool `pool` of size class `class`, at generation `gen`.
    Chunk {
        class: u8,
        pool: u8,
        chunk: u8,
        gen: u64,
    },
}

/// One entry's header, as written to and read from a slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct EntryHeader {
    pub(crate) seq: u64,
    pub(crate) timestamp_ns: u64,
    pub(crate) encoding: u8,
    pub(crate) len: usize,
    pub(crate) body: Body,
}

// Slot header layout, after the 8-byte sequence word.
const S_SEQ: usize = 8;
const S_TIME: usize = 16;
const S_LEN: usize = 24;
const S_ENCODING: usize = 28;
const S_KIND: usize = 29;
const S_CLASS: usize = 30;
const S_POOL: usize = 31;
const S_CHUNK: usize = 32;
const S_GEN: usize = 40;

impl EntryHeader {
    fn encode(&self) -> [u8; SLOT_HEADER - 8] {
        let mut h = [0u8; SLOT_HEADER - 8];
        let at = |o: usize| o - 8;
        h[at(S_SEQ)..at(S_SEQ) + 8].copy_from_slice(&self.seq.to_le_bytes());
        h[at(S_TIME)..at(S_TIME) + 8].copy_from_slice(&self.timestamp_ns.to_le_bytes());
        h[at(S_LEN)..at(S_LEN) + 4].copy_from_slice(&(self.len as u32).to_le_bytes());
        h[at(S_ENCODING)] = self.encoding;
        if let Body::Chunk {
            class,
            pool,
            chunk,
            gen,
        } = self.body
        {
            h[at(S_KIND)] = 1;
            h[at(S_CLASS)] = class;
            h[at(S_POOL)] = pool;
            h[at(S_CHUNK)] = chunk;
            h[at(S_GEN)..at(S_GEN) + 8].copy_from_slice(&gen.to_le_bytes());
        }
        h
    }

    fn decode(h: &[u8; SLOT_HEADER - 8]) -> EntryHeader {
        let at = |o: usize| o - 8;
        let u64_at = |o: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&h[at(o)..at(o) + 8]);
            u64::from_le_bytes(b)
        };
        let mut len = [0u8; 4];
        len.copy_from_slice(&h[at(S_LEN)..at(S_LEN) + 4]);
        let body = if h[at(S_KIND)] == 1 {
            Body::Chunk {
                class: h[at(S_CLASS)],
                pool: h[at(S_POOL)],
                chunk: h[at(S_CHUNK)],
                gen: u64_at(S_GEN),
            }
        } else {
            Body::Inline
        };
        EntryHeader {
            seq: u64_at(S_SEQ),
            timestamp_ns: u64_at(S_TIME),
            encoding: h[at(S_ENCODING)],
            len: u32::from_le_bytes(len) as usize,
            body,
        }
    }
}

/// A ring: the publisher's end creates it, readers open it.
pub(crate) struct Ring {
    map: Mapping,
    name: String,
    /// A socket for ringing doorbells: the writer rings readers', a reader the writer's.
    bell: std::os::unix::net::UnixDatagram,
    /// The writer's end: it rings readers after each entry.
    writer: bool,
}

fn ringer() -> Result<std::os::unix::net::UnixDatagram> {
    std::os::unix::net::UnixDatagram::unbound()
        .and_then(|s| s.set_nonblocking(true).map(|()| s))
        .map_err(|e| Error::Transport(format!("a socket to ring doorbells: {e}")))
}

/// Sends one byte to doorbell `id`; false when nobody listens there any more.
fn ring_bell(socket: &std::os::unix::net::UnixDatagram, id: u64) -> bool {
    let Ok(addr) = doorbell(id) else { return true };
    // A full socket buffer means wake-ups are pending already; a refused one, that the
    // sleeper is gone.
    !matches!(
        socket.send_to_addr(&[1], &addr),
        Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused
    )
}

impl Ring {
    /// Creates the ring file `name` for a publisher called `publisher`, which sleeps on
    /// doorbell `bell` when it waits for reliable readers.
    pub(crate) fn create(name: &str, origin: u64, publisher: &str, bell: u64) -> Result<Ring> {
        let map = Mapping::create(name, RING_BYTES)?;
        let publisher = &publisher.as_bytes()[..publisher.len().min(NAME_MAX)];
        map.u64_at(OFF_ORIGIN).store(origin, Ordering::Relaxed);
        map.u32_at(OFF_PID)
            .store(std::process::id(), Ordering::Relaxed);
        map.u32_at(OFF_NAME_LEN)
            .store(publisher.len() as u32, Ordering::Relaxed);
        store_bytes(map.words(OFF_NAME, NAME_MAX / 8), publisher);
        map.u64_at(OFF_WRITER_BELL).store(bell, Ordering::Relaxed);
        map.u64_at(OFF_MAGIC).store(MAGIC, Ordering::Release);
        Ok(Ring {
            map,
            name: name.to_string(),
            bell: ringer()?,
            writer: true,
        })
    }

    /// Opens a ring another process created.
    pub(crate) fn open(name: &str) -> Result<Ring> {
        let map = Mapping::open(name)?;
        if map.len < RING_BYTES || map.u64_at(OFF_MAGIC).load(Ordering::Acquire) != MAGIC {
            return Err(Error::Transport(format!(
                "{} is not a Mecha10 ring of this version",
                map.path.display()
            )));
        }
        Ok(Ring {
            map,
            name: name.to_string(),
            bell: ringer()?,
            writer: false,
        })
    }

    /// The file name.
    pub(crate) fn name(&self) -> &str {
        &self.name
    }

    /// Whether another process truncated the ring's file.
    pub(crate) fn truncated(&self) -> bool {
        self.map.truncated()
    }

    /// The publisher's identity, the same in its zenoh headers.
    pub(crate) fn origin(&self) -> u64 {
        self.map.u64_at(OFF_ORIGIN).load(Ordering::Relaxed)
    }

    /// The publishing node's name.
    pub(crate) fn publisher(&self) -> String {
        let len = (self.map.u32_at(OFF_NAME_LEN).load(Ordering::Relaxed) as usize).min(NAME_MAX);
        let mut name = vec![0u8; len];
        load_bytes(self.map.words(OFF_NAME, NAME_MAX / 8), &mut name);
        String::from_utf8_lossy(&name).into_owned()
    }

    /// The pid of the publishing process.
    pub(crate) fn owner_pid(&self) -> u32 {
        self.map.u32_at(OFF_PID).load(Ordering::Relaxed)
    }

    /// Entries written so far.
    pub(crate) fn head(&self) -> u64 {
        self.slots().head()
    }

    fn reader_slot(&self, i: usize) -> &AtomicU32 {
        self.map.u32_at(OFF_READERS + 4 * i)
    }

    /// Whether any reader is attached.
    pub(crate) fn has_readers(&self) -> bool {
        (0..MAX_READERS).any(|i| self.reader_slot(i).load(Ordering::SeqCst) != 0)
    }

    /// Claims a reader slot for process `pid` sleeping on doorbell `bell`, a `reliable` one
    /// when a reliable writer is to wait for it. Returns the slot's
    /// index, which is the reader's pin bit, and the first entry it is to read: the head as
    /// it was *before* the claim. A writer that sees the claim writes after that, so the
    /// reader misses nothing it was counted in for (read after the claim, the head could
    /// already be past the first entry written for it).
    pub(crate) fn claim_reader(&self, pid: u32, bell: u64, reliable: bool) -> Option<(usize, u64)> {
        let start = self.head();
        let i = (0..MAX_READERS).find(|&i| {
            self.reader_slot(i)
                .compare_exchange(0, pid, Ordering::SeqCst, Ordering::SeqCst)
                .is_ok()
        })?;
        // Marked after the claim, but before the reader reads anything: a writer cannot be
        // `SLOTS` ahead of `start` yet, so it has nothing to overwrite meanwhile.
        self.set_cursor(i, start);
        self.reliable_word(i)
            .store(u32::from(reliable), Ordering::SeqCst);
        self.readers_changed();
        self.map
            .u64_at(OFF_BELLS + 8 * i)
            .store(bell, Ordering::SeqCst);
        Some((i, start))
    }

    /// Tells the publisher that reader `i` has read every entry before `next`, and rings the
    /// writer if it waits for that. For a best-effort reader the cursor is only a hint, for
    /// choosing which free chunk to reuse; for a reliable one, what a reliable writer waits
    /// for. Posted after the reads it vouches for (see [`protocol`]).
    pub(crate) fn set_cursor(&self, i: usize, next: u64) {
        if protocol::post_cursor(self.cursor_word(i), self.writer_waiting(), next) {
            let id = self.map.u64_at(OFF_WRITER_BELL).load(Ordering::Relaxed);
            ring_bell(&self.bell, id);
        }
    }

    fn cursor_word(&self, i: usize) -> &AtomicU64 {
        self.map.u64_at(OFF_CURSORS + 8 * i)
    }

    /// Where reader `i` is.
    pub(crate) fn cursor(&self, i: usize) -> u64 {
        self.cursor_word(i).load(Ordering::SeqCst)
    }

    /// Whether writing entry `head` would overwrite one reader `i` has yet to read.
    pub(crate) fn laps(&self, i: usize, head: u64) -> bool {
        protocol::laps(self.cursor_word(i), head, SLOTS)
    }

    fn writer_waiting(&self) -> &AtomicU64 {
        self.map.u64_at(OFF_WRITER_WAITING)
    }

    /// The reliable readers: (slot, pid) of each.
    pub(crate) fn reliable_readers(&self) -> impl Iterator<Item = (usize, u32)> + '_ {
        (0..MAX_READERS).filter_map(|i| {
            let pid = self.reader_slot(i).load(Ordering::SeqCst);
            (pid != 0 && self.reliable_word(i).load(Ordering::SeqCst) != 0).then_some((i, pid))
        })
    }

    /// Marks the writer as about to sleep until a reliable reader moves on (or awake again);
    /// see [`protocol`].
    pub(crate) fn set_writer_waiting(&self, waiting: bool) {
        protocol::set_writer_waiting(self.writer_waiting(), waiting);
    }

    fn readers_changed(&self) {
        self.map
            .u64_at(OFF_READERS_GEN)
            .fetch_add(1, Ordering::SeqCst);
    }

    /// Counts the claims and releases of reader slots: a writer that caches what it saw of
    /// its readers looks again when this moves.
    pub(crate) fn readers_generation(&self) -> u64 {
        self.map.u64_at(OFF_READERS_GEN).load(Ordering::SeqCst)
    }

    fn reliable_word(&self, i: usize) -> &AtomicU32 {
        self.map.u32_at(OFF_RELIABLE + 4 * i)
    }

    /// The oldest entry an attached reader has yet to read; `None` without readers.
    pub(crate) fn oldest_unread(&self) -> Option<u64> {
        (0..MAX_READERS)
            .filter(|&i| self.reader_slot(i).load(Ordering::Relaxed) != 0)
            .map(|i| self.cursor(i))
            .min()
    }

    /// Gives a reader slot back.
    pub(crate) fn release_reader(&self, i: usize) {
        self.set_waiting(i, false);
        self.reliable_word(i).store(0, Ordering::SeqCst);
        self.readers_changed();
        self.reader_slot(i).store(0, Ordering::SeqCst);
    }

    /// Marks reader `i` as about to sleep (or awake again). A reader sets this, then checks
    /// the head once more before sleeping; the writer moves the head, then reads this: one of
    /// the two always sees the other.
    pub(crate) fn set_waiting(&self, i: usize, waiting: bool) {
        self.map
            .u32_at(OFF_WAITING + 4 * i)
            .store(u32::from(waiting), Ordering::SeqCst);
    }

    fn is_waiting(&self, i: usize) -> bool {
        self.map.u32_at(OFF_WAITING + 4 * i).load(Ordering::SeqCst) != 0
    }

    /// The readers whose process has died, freeing their slots.
    pub(crate) fn reap_dead_readers(&self) -> u64 {
        let mut dead = 0u64;
        for i in 0..MAX_READERS {
            let pid = self.reader_slot(i).load(Ordering::SeqCst);
            if pid != 0 && !crate::process_exists(pid) {
                dead |= 1 << i;
            }
        }
        dead
    }

    /// The head and the slots, as the seqlock sees them.
    fn slots(&self) -> Slots<'_, AtomicU64> {
        Slots {
            head: self.map.u64_at(OFF_HEAD),
            words: self.map.words(RING_HEADER, SLOTS as usize * SLOT_WORDS),
            stride: SLOT_WORDS,
        }
    }

    /// Writes entry number `index` (the ring's head; the publisher's lock ensures one writer)
    /// with `inline` bytes in the slot, then wakes waiting readers.
    pub(crate) fn write(&self, index: u64, header: &EntryHeader, inline: &[u8]) {
        debug_assert!(inline.len() <= INLINE_MAX);
        self.slots().write(index, |body| {
            let (head, bytes) = body.split_at(HEADER_WORDS);
            store_bytes(head, &header.encode());
            store_bytes(bytes, inline);
        });
        if !self.writer {
            return;
        }
        for i in 0..MAX_READERS {
            if !self.is_waiting(i) {
                continue;
            }
            let id = self.map.u64_at(OFF_BELLS + 8 * i).load(Ordering::SeqCst);
            if !ring_bell(&self.bell, id) {
                self.set_waiting(i, false);
            }
        }
    }

    /// Reads entry `index`.
    pub(crate) fn read(&self, index: u64) -> SlotRead<(EntryHeader, Vec<u8>)> {
        let read = self.slots().read(index, |body| {
            let (head, bytes) = body.split_at(HEADER_WORDS);
            let mut h = [0u8; SLOT_HEADER - 8];
            load_bytes(head, &mut h);
            let header = EntryHeader::decode(&h);
            let mut inline = Vec::new();
            if header.body == Body::Inline {
                // Clamped: a torn header may name any length.
                inline = vec![0u8; header.len.min(INLINE_MAX)];
                load_bytes(bytes, &mut inline);
            }
            (header, inline)
        });
        match read {
            // Whole, yet not an entry this writer writes: skip it.
            SlotRead::Entry((h, _)) if h.body == Body::Inline && h.len > INLINE_MAX => {
                SlotRead::Lapped(index + 1)
            }
            read => read,
        }
    }
}

/// The file name of pool `pool` of size class `class` of ring `ring`.
pub(crate) fn pool_name(ring: &str, class: u8, pool: u8) -> String {
    format!("{ring}-{class}-{pool}")
}

/// One pool file: [`CHUNKS_PER_POOL`] chunks of `1 << class` bytes.
pub(crate) struct Pool {
    map: Mapping,
    class: u8,
}

impl Pool {
    pub(crate) fn create(ring: &str, class: u8, pool: u8) -> Result<Pool> {
        let map = Mapping::create(
            &pool_name(ring, class, pool),
            POOL_HEADER + (CHUNKS_PER_POOL << class),
        )?;
        Ok(Pool { map, class })
    }

    pub(crate) fn open(ring: &str, class: u8, pool: u8) -> Result<Pool> {
        let map = Mapping::open(&pool_name(ring, class, pool))?;
        if map.len < POOL_HEADER + (CHUNKS_PER_POOL << class) {
            return Err(Error::Transport(format!(
                "{} is shorter than its size class",
                map.path.display()
            )));
        }
        Ok(Pool { map, class })
    }

    /// Whether another process truncated the pool's file.
    pub(crate) fn truncated(&self) -> bool {
        self.map.truncated()
    }

    /// log2 of the chunk size.
    pub(crate) fn class(&self) -> u8 {
        self.class
    }

    pub(crate) fn chunk_bytes(&self) -> usize {
        1 << self.class
    }

    /// The words that say who holds `chunk` (see [`ChunkWords`]).
    pub(crate) fn words(&self, chunk: usize) -> ChunkWords<'_, AtomicU64> {
        ChunkWords {
            pins: self.map.u64_at(chunk * POOL_META),
            gen: self.map.u64_at(chunk * POOL_META + 8),
        }
    }

    /// Clears the pins of readers that died holding them.
    pub(crate) fn clear_bits(&self, dead: u64) {
        for chunk in 0..CHUNKS_PER_POOL {
            self.words(chunk).clear(dead);
        }
    }

    fn chunk_off(&self, chunk: usize) -> usize {
        POOL_HEADER + (chunk << self.class)
    }

    /// # Safety
    /// The caller holds the chunk (writer bit or a checked pin) while the slice lives.
    pub(crate) unsafe fn chunk(&self, chunk: usize, len: usize) -> &[u8] {
        self.map
            .slice(self.chunk_off(chunk), len.min(self.chunk_bytes()))
    }

    /// # Safety
    /// The caller holds the writer bit of the chunk while the slice lives.
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn chunk_mut(&self, chunk: usize, len: usize) -> &mut [u8] {
        self.map
            .slice_mut(self.chunk_off(chunk), len.min(self.chunk_bytes()))
    }
}

/// The size class (log2 of the chunk size) for `len` bytes: at least 64 KiB.
pub(crate) fn class_for(len: usize) -> u8 {
    len.max(64 * 1024).next_power_of_two().trailing_zeros() as u8
}

/// Removes the ring and pool files of processes that no longer exist (a node killed by a
/// signal cannot remove its own). Returns how many were removed.
pub(crate) fn remove_orphans() -> usize {
    let Ok(dir) = std::fs::read_dir(shm_dir()) else {
        return 0;
    };
    let mut removed = 0;
    for entry in dir.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(pid) = owner_pid(name) else { continue };
        if !crate::process_exists(pid) && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// File names are `mecha10-<pid>-<bus>-<n>[-<class>-<pool>]`.
pub(crate) fn owner_pid(name: &str) -> Option<u32> {
    name.strip_prefix("mecha10-")?
        .split('-')
        .next()?
        .parse()
        .ok()
}

#[cfg(test)]
#[path = "segment_tests.rs"]
mod tests;
