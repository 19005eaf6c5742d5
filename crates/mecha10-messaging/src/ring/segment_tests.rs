//! Unit tests of the ring's shared-memory layout: slots, pins, doorbells, reader slots.

use super::*;

fn unique(tag: &str) -> String {
    use std::sync::atomic::AtomicUsize;
    static N: AtomicUsize = AtomicUsize::new(0);
    format!(
        "mecha10-{}-t{tag}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

fn entry(seq: u64, len: usize) -> EntryHeader {
    EntryHeader {
        seq,
        timestamp_ns: 7,
        encoding: 2,
        len,
        body: Body::Inline,
    }
}

#[test]
fn entries_written_are_read_back_in_order() {
    let name = unique("order");
    let w = Ring::create(&name, 42, "speaker", 0).unwrap();
    let r = Ring::open(&name).unwrap();
    assert_eq!((r.origin(), r.publisher().as_str()), (42, "speaker"));
    for i in 0..10u64 {
        let body = i.to_le_bytes();
        w.write(i, &entry(i, 8), &body);
    }
    assert_eq!(r.head(), 10);
    for i in 0..10u64 {
        match r.read(i) {
            SlotRead::Entry((h, bytes)) => {
                assert_eq!(h.seq, i);
                assert_eq!(bytes, i.to_le_bytes());
            }
            other => panic!("entry {i}: {other:?}"),
        }
    }
}

#[test]
fn a_lapped_reader_is_told_where_to_resume() {
    let name = unique("lap");
    let w = Ring::create(&name, 1, "p", 0).unwrap();
    for i in 0..SLOTS * 2 + 5 {
        w.write(i, &entry(i, 1), &[1]);
    }
    match w.read(3) {
        SlotRead::Lapped(resume) => {
            assert_eq!(resume, SLOTS * 2 + 5 - SLOTS + 1);
            assert!(matches!(w.read(resume), SlotRead::Entry((h, _)) if h.seq == resume));
        }
        other => panic!("entry 3 was overwritten long ago: {other:?}"),
    }
}

#[test]
fn chunk_headers_round_trip() {
    let h = EntryHeader {
        seq: 9,
        timestamp_ns: 10,
        encoding: 1,
        len: 5_000_000,
        body: Body::Chunk {
            class: 23,
            pool: 1,
            chunk: 3,
            gen: 77,
        },
    };
    assert_eq!(EntryHeader::decode(&h.encode()), h);
}

#[test]
fn a_pinned_chunk_is_not_taken_and_a_retaken_chunk_cannot_be_pinned() {
    let ring = unique("pool");
    let pool = Pool::create(&ring, class_for(1), 0).unwrap();
    let reader = Pool::open(&ring, class_for(1), 0).unwrap();
    let (writer, reader) = (pool.words(0), reader.words(0));
    let gen = writer.take().unwrap();
    // Being filled: a reader cannot pin it.
    assert!(!reader.pin(gen, 0));
    writer.hand_over(0);
    assert!(reader.pin(gen, 0));
    assert!(writer.take().is_none(), "pinned chunks are not reused");
    reader.unpin(0);
    let newer = writer.take().unwrap();
    writer.hand_over(0);
    assert!(!reader.pin(gen, 1), "an old entry's generation is stale");
    assert!(reader.pin(newer, 1));
    pool.clear_bits(1 << 1);
    assert!(writer.take().is_some());
}

#[test]
fn the_writer_rings_only_waiting_readers() {
    let name = unique("bell");
    let w = Ring::create(&name, 1, "p", 0).unwrap();
    let r = Ring::open(&name).unwrap();
    let bell = 0x5eed_0000_0000_0000 | u64::from(std::process::id());
    let (slot, _) = r.claim_reader(std::process::id(), bell, false).unwrap();
    let sock = std::os::unix::net::UnixDatagram::bind_addr(&doorbell(bell).unwrap()).unwrap();
    sock.set_nonblocking(true).unwrap();
    let mut buf = [0u8; 8];
    w.write(0, &entry(0, 1), &[5]);
    assert!(sock.recv(&mut buf).is_err(), "an awake reader is not rung");
    r.set_waiting(slot, true);
    w.write(1, &entry(1, 1), &[6]);
    assert_eq!(sock.recv(&mut buf).unwrap(), 1);
    r.release_reader(slot);
    assert!(!r.has_readers());
}

#[test]
fn a_reader_starts_at_the_head_it_claimed_at_so_the_writers_next_entry_is_its_first() {
    let name = unique("start");
    let w = Ring::create(&name, 1, "p", 0).unwrap();
    let r = Ring::open(&name).unwrap();
    w.write(0, &entry(0, 1), &[1]);
    let (slot, start) = r.claim_reader(std::process::id(), 7, false).unwrap();
    // The writer sees the reader and writes entry 1 before the reader looks again.
    assert!(w.has_readers());
    w.write(1, &entry(1, 1), &[2]);
    assert_eq!(
        start, 1,
        "the head before the claim, not the head after entry 1"
    );
    assert_eq!(w.oldest_unread(), Some(1));
    assert!(matches!(r.read(start), SlotRead::Entry((h, _)) if h.seq == 1));
    r.release_reader(slot);
}

#[test]
fn readers_of_dead_processes_are_found_and_their_pins_cleared() {
    let name = unique("reap");
    let ring = Ring::create(&name, 1, "p", 0).unwrap();
    let pool = Pool::create(&name, class_for(1), 0).unwrap();
    let (alive, _) = ring.claim_reader(std::process::id(), 1, false).unwrap();
    // A pid far above any pid_max stands for a reader that was killed.
    let (dead, _) = ring.claim_reader(2_147_483_000, 2, false).unwrap();
    let chunk = pool.words(0);
    let gen = chunk.take().unwrap();
    chunk.hand_over(0);
    assert!(chunk.pin(gen, alive));
    assert!(chunk.pin(gen, dead));
    let reaped = ring.reap_dead_readers();
    assert_eq!(reaped, 1 << dead);
    pool.clear_bits(reaped);
    ring.release_reader(dead);
    assert!(
        chunk.take().is_none(),
        "the live reader still holds the chunk"
    );
    chunk.unpin(alive);
    assert!(chunk.take().is_some());
    assert_eq!(ring.reap_dead_readers(), 0);
}

#[test]
fn files_are_removed_with_their_owner_and_orphans_of_dead_processes_too() {
    let name = unique("gone");
    let ring = Ring::create(&name, 1, "p", 0).unwrap();
    assert!(shm_dir().join(&name).exists());
    drop(ring);
    assert!(!shm_dir().join(&name).exists());
    // A pid far above any pid_max stands for a dead process.
    let orphan = shm_dir().join("mecha10-2147483000-1-1");
    std::fs::write(&orphan, b"x").unwrap();
    assert_eq!(owner_pid("mecha10-2147483000-1-1"), Some(2147483000));
    remove_orphans();
    assert!(!orphan.exists());
    assert_eq!(owner_pid("other-file"), None);
}

#[test]
fn a_ring_another_process_truncates_reads_as_zeros_instead_of_crashing() {
    if !super::super::truncation::alone(
        "ring::segment::tests::a_ring_another_process_truncates_reads_as_zeros_instead_of_crashing",
    ) {
        return;
    }
    let name = unique("truncated");
    let w = Ring::create(&name, 9, "speaker", 0).unwrap();
    let r = Ring::open(&name).unwrap();
    w.write(0, &entry(0, 8), &7u64.to_le_bytes());
    assert_eq!(r.head(), 1);
    assert!(!r.truncated());
    // What a hostile or broken process of the same user can do to the file.
    std::fs::OpenOptions::new()
        .write(true)
        .open(shm_dir().join(&name))
        .unwrap()
        .set_len(0)
        .unwrap();
    // Every page of both mappings is past the end of the file now: without the handler the
    // first access below is a SIGBUS that kills the test process.
    assert_eq!(r.head(), 0);
    assert!(r.truncated());
    assert!(!w.truncated(), "the writer has not touched its pages since");
    w.write(1, &entry(1, 8), &[1; 8]);
    assert!(w.truncated());
    assert_eq!(
        r.head(),
        0,
        "the reader's zeros are its own, not the writer's"
    );
}
