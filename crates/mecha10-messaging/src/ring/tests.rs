//! The ring end to end inside one process: a publisher of one bus, a reader of another, found
//! through the announcements of one zenoh session that talks to nobody else.

use std::sync::Arc;
use std::time::Duration;

use super::publisher::Carried;
use super::segment::{INLINE_MAX, SLOTS};
use super::*;
use crate::envelope::{Encoding, Payload, SharedBuf};
use crate::network::NetworkConfig;
use crate::queue::QueueOptions;

/// One pool of the smallest size class: four chunks of 64 KiB.
const ONE_POOL: usize = 4 * 64 * 1024;
const LARGE: usize = INLINE_MAX + 1;

struct Pair {
    topic: TopicPath,
    publisher: Arc<RingPublisher>,
    queue: Arc<BoundedQueue<Envelope>>,
    reader: Arc<RingReader>,
    /// Told when a reliable writer waits (see `write_reliably`).
    waiting: tokio::sync::Notify,
    // Kept for the announcements; dropped last.
    _rings: (LocalRings, LocalRings),
}

/// A publisher's ring with `pool_bytes` of chunks, and a reader of another bus attached to it,
/// feeding a queue of `capacity`.
async fn pair(pool_bytes: usize, capacity: usize) -> Pair {
    pair_with(pool_bytes, capacity, false).await
}

/// [`pair`], with both ends `reliable` or both best effort.
async fn pair_with(pool_bytes: usize, capacity: usize, reliable: bool) -> Pair {
    let config = NetworkConfig {
        shared_memory: false,
        ..NetworkConfig::default()
    };
    let session = zenoh::open(config.zenoh_config().unwrap()).await.unwrap();
    let host = host_id().expect("shared memory");
    let start = |bus| LocalRings::start(&session, bus, pool_bytes, host.clone());
    let writing = start(random_u64()).await.unwrap();
    let reading = start(random_u64()).await.unwrap();
    let topic = TopicPath::new("/ring/unit").unwrap();
    let publisher = Arc::new(
        writing
            .publisher(&topic, "speaker", reliable)
            .await
            .unwrap(),
    );
    let queue = if reliable {
        BoundedQueue::with_qos(&crate::Qos::reliable().depth(capacity))
    } else {
        BoundedQueue::new(QueueOptions { capacity })
    };
    let pattern = TopicPattern::new("/ring/**").unwrap();
    let reader = reading.reader(&pattern, queue.clone(), reliable).unwrap();
    until("the reader attaches to the announced ring", || {
        publisher.has_readers()
    })
    .await;
    Pair {
        topic,
        publisher,
        queue,
        reader,
        waiting: tokio::sync::Notify::new(),
        _rings: (writing, reading),
    }
}

async fn until(what: &str, done: impl Fn() -> bool) {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    while !done() {
        assert!(tokio::time::Instant::now() < deadline, "timed out: {what}");
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
}

impl Pair {
    fn envelope(&self, seq: u64, payload: Payload) -> Envelope {
        Envelope {
            topic: self.topic.clone(),
            publisher: Arc::from("speaker"),
            timestamp_ns: 1_000 + seq,
            seq,
            encoding: Encoding::Raw,
            payload,
        }
    }

    /// Sends `len` bytes of `seq`'s value.
    fn send(&self, seq: u64, len: usize) -> Carried {
        let payload = Payload::from(vec![seq as u8; len]);
        self.publisher.write(&self.envelope(seq, payload))
    }

    fn received(&self) -> Vec<Envelope> {
        self.reader.drain();
        std::iter::from_fn(|| self.queue.try_pop()).collect()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn small_and_large_messages_sent_are_drained_by_a_reader_of_another_bus() {
    let p = pair(ONE_POOL, 16).await;
    for seq in 0..3 {
        assert_eq!(p.send(seq, 8), Carried::ToReaders);
    }
    assert_eq!(p.send(3, LARGE), Carried::ToReaders);
    let got = p.received();
    let seqs: Vec<u64> = got.iter().map(|e| e.seq).collect();
    assert_eq!(seqs, [0, 1, 2, 3]);
    for e in &got {
        assert_eq!(e.topic, p.topic);
        assert_eq!(&*e.publisher, "speaker");
        assert_eq!(e.timestamp_ns, 1_000 + e.seq);
        assert_eq!(e.encoding, Encoding::Raw);
        let len = if e.seq == 3 { LARGE } else { 8 };
        assert_eq!(*e.payload.bytes(), vec![e.seq as u8; len]);
    }
    assert!(!got[0].payload.is_shared_memory(), "copied out of its slot");
    assert!(
        got[3].payload.is_shared_memory(),
        "read in place, in its chunk"
    );
    assert_eq!(p.queue.dropped(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lapped_reader_counts_the_entries_it_lost() {
    let p = pair(ONE_POOL, 2 * SLOTS as usize).await;
    let sent = SLOTS + 10;
    for seq in 0..sent {
        p.send(seq, 8);
    }
    let got = p.received();
    // The oldest entry still in the ring may be being overwritten by the next one, so the
    // reader resumes one after it.
    let lost = sent - SLOTS + 1;
    assert_eq!(p.queue.dropped(), lost);
    assert_eq!(got.len() as u64, sent - lost);
    assert_eq!(got.first().map(|e| e.seq), Some(lost));
    assert_eq!(got.last().map(|e| e.seq), Some(sent - 1));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_received_chunk_is_released_when_its_message_is_dropped() {
    let p = pair(ONE_POOL, 16).await;
    for seq in 0..4 {
        assert_eq!(p.send(seq, LARGE), Carried::ToReaders);
    }
    let mut held = p.received();
    assert!(held.iter().all(|e| e.payload.is_shared_memory()));
    // All four chunks are pinned by the reader: the publisher has none left.
    assert_eq!(p.send(4, LARGE), Carried::No);
    held.remove(1);
    assert_eq!(p.send(5, LARGE), Carried::ToReaders);
    let got = p.received();
    assert_eq!(*got[0].payload.bytes(), vec![5u8; LARGE]);
    for (e, seq) in held.iter().zip([0u8, 2, 3]) {
        assert_eq!(
            *e.payload.bytes(),
            vec![seq; LARGE],
            "a held chunk was reused"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reader_behind_by_more_than_a_pool_of_chunks_loses_no_large_message() {
    let p = pair(2 * ONE_POOL, 16).await;
    // Nothing is pinned until the reader reads, yet the publisher makes a second pool rather
    // than reuse chunks whose messages the reader has still to read.
    for seq in 0..8 {
        assert_eq!(p.send(seq, LARGE), Carried::ToReaders);
    }
    let got = p.received();
    assert_eq!(p.queue.dropped(), 0);
    let seqs: Vec<u64> = got.iter().map(|e| e.seq).collect();
    assert_eq!(seqs, (0..8).collect::<Vec<_>>());
    for e in &got {
        assert_eq!(*e.payload.bytes(), vec![e.seq as u8; LARGE]);
    }
    drop(got);
    // Past both pools, the oldest unread chunk is reused and its message counted as lost.
    for seq in 8..17 {
        assert_eq!(p.send(seq, LARGE), Carried::ToReaders);
    }
    let got = p.received();
    assert_eq!(p.queue.dropped(), 1);
    assert_eq!(got.first().map(|e| e.seq), Some(9));
    assert_eq!(got.len(), 8);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reader_holding_its_share_of_chunks_copies_further_ones_out() {
    // Two pools: room for more chunks than one reader may hold.
    let p = pair(2 * ONE_POOL, 16).await;
    let share = reader::MAX_PINS_PER_READER as u64;
    let mut got = Vec::new();
    for seq in 0..share + 2 {
        assert_eq!(p.send(seq, LARGE), Carried::ToReaders);
        // Received before the next send: a chunk nobody pinned yet is the publisher's to
        // reuse.
        got.extend(p.received());
    }
    assert_eq!(got.len() as u64, share + 2);
    for e in &got {
        let in_place = e.seq < share;
        assert_eq!(e.payload.is_shared_memory(), in_place, "message {}", e.seq);
        assert_eq!(*e.payload.bytes(), vec![e.seq as u8; LARGE]);
    }
    // The copied-out ones gave their chunks back; the held ones did not.
    let free: Vec<_> = std::iter::from_fn(|| p.publisher.buffer(LARGE)).collect();
    assert_eq!(free.len() as u64, 8 - share);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_buffer_sent_twice_stays_held_until_both_of_its_messages_are_dropped() {
    let p = pair(ONE_POOL, 16).await;
    let mut buf = p.publisher.buffer(LARGE).unwrap();
    buf.bytes_mut().fill(9);
    let payload = Payload::from_shared(buf.into_lease());
    for seq in 0..2 {
        assert_eq!(
            p.publisher.write(&p.envelope(seq, payload.clone())),
            Carried::ToReaders
        );
    }
    drop(payload);
    let mut got = p.received();
    assert_eq!(got.len(), 2);
    assert!(got.iter().all(|e| e.payload.is_shared_memory()));
    got.remove(0);
    // The reader's one pin bit on the chunk must outlive its first message.
    let free: Vec<_> = std::iter::from_fn(|| p.publisher.buffer(LARGE)).collect();
    assert_eq!(free.len(), 3, "the chunk still held was handed out again");
    drop(free);
    assert_eq!(*got[0].payload.bytes(), vec![9u8; LARGE]);
    got.clear();
    let free: Vec<_> = std::iter::from_fn(|| p.publisher.buffer(LARGE)).collect();
    assert_eq!(free.len(), 4);
}

/// Writes `count` entries from `first` as a reliable publisher does: waiting for room first,
/// and telling `waiting` each time it waits. Returns how many times it waited.
async fn write_reliably(p: &Pair, first: u64, count: u64, max_block: Duration) -> usize {
    let mut waits = 0;
    for seq in first..first + count {
        if let Some(wait) = crate::transport::Outlet::room(&*p.publisher, max_block) {
            waits += 1;
            p.waiting.notify_one();
            wait.await;
        }
        assert_eq!(p.send(seq, 8), Carried::ToReaders, "entry {seq}");
    }
    waits
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reliable_writer_waits_for_its_slow_reliable_reader_and_nothing_is_lost() {
    let p = Arc::new(pair_with(ONE_POOL, 16, true).await);
    let total = 3 * SLOTS + 7;
    let writer = {
        let p = p.clone();
        tokio::spawn(async move { write_reliably(&p, 0, total, Duration::from_secs(30)).await })
    };
    // The reader starts once the writer waits for it: a whole ring and a queue behind.
    p.waiting.notified().await;
    let mut next = 0;
    while next < total {
        let e = p.reader.recv().await.expect("the queue stays open");
        assert_eq!(e.seq, next, "in order, none lost");
        next += 1;
        if next % 7 == 0 {
            tokio::task::yield_now().await;
        }
    }
    let waits = writer.await.unwrap();
    assert!(waits >= 1);
    assert_eq!(p.queue.dropped(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reliable_writer_waits_once_for_a_reader_that_stalls_then_laps_it_until_it_reads() {
    let p = pair_with(ONE_POOL, 4, true).await;
    let block = Duration::from_millis(50);
    // The reader reads nothing: one wait of `block`, then the writer goes on without it.
    assert_eq!(write_reliably(&p, 0, SLOTS + 100, block).await, 1);
    let got = p.received();
    assert_eq!(got.len(), 4, "what its queue holds");
    assert!(p.queue.dropped() > 0, "the entries lapped are counted");
    // It read again, so it is waited for again.
    let before = p.queue.len();
    assert_eq!(before, 0);
    assert_eq!(write_reliably(&p, SLOTS + 100, SLOTS + 8, block).await, 1);
}

/// Truncates every file of the reader's rings (a ring and its pools share its name's prefix),
/// as a hostile or broken process of the same user could.
fn truncate_rings_of(reader: &RingReader) {
    let rings: Vec<String> = reader
        .attached()
        .into_iter()
        .map(|(file, _)| file)
        .collect();
    assert!(!rings.is_empty());
    for entry in std::fs::read_dir(segment::shm_dir()).unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if rings.iter().any(|ring| name.starts_with(ring.as_str())) {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .open(entry.path())
                .unwrap();
            file.set_len(0).unwrap();
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reader_whose_ring_another_process_truncates_stops_reading_it_and_does_not_crash() {
    if !truncation::alone(
        "ring::tests::a_reader_whose_ring_another_process_truncates_stops_reading_it_and_does_not_crash",
    ) {
        return;
    }
    let p = pair(ONE_POOL, 16).await;
    assert_eq!(p.send(0, 8), Carried::ToReaders);
    assert_eq!(p.send(1, LARGE), Carried::ToReaders);
    let got = p.received();
    assert_eq!(got.len(), 2);
    assert!(
        got[1].payload.is_shared_memory(),
        "read in place, in its chunk"
    );
    let origin = p.reader.attached()[0].1;
    assert!(p.reader.reads_origin(origin));
    truncate_rings_of(&p.reader);
    // The held message's bytes are in the truncated pool: they read as zeros instead of
    // raising a SIGBUS in whoever holds them.
    assert_eq!(*got[1].payload.bytes(), vec![0u8; LARGE]);
    // The publisher's writes land in its own zeroed pages; the reader sees the truncation
    // and stops reading the ring.
    for seq in 2..5 {
        p.send(seq, 8);
    }
    assert!(p.received().is_empty());
    assert!(p.reader.attached().is_empty());
    assert!(
        !p.reader.reads_origin(origin),
        "its zenoh copies are taken again"
    );
}
