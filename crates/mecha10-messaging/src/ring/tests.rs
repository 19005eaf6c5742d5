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
    publisher: RingPublisher,
    queue: Arc<BoundedQueue<Envelope>>,
    reader: Arc<RingReader>,
    // Kept for the announcements; dropped last.
    _rings: (LocalRings, LocalRings),
}

/// A publisher's ring with `pool_bytes` of chunks, and a reader of another bus attached to it,
/// feeding a queue of `capacity`.
async fn pair(pool_bytes: usize, capacity: usize) -> Pair {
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
    let publisher = writing.publisher(&topic, "speaker").await.unwrap();
    let queue = BoundedQueue::new(QueueOptions { capacity });
    let pattern = TopicPattern::new("/ring/**").unwrap();
    let reader = reading.reader(&pattern, queue.clone()).unwrap();
    until("the reader attaches to the announced ring", || {
        publisher.has_readers()
    })
    .await;
    Pair {
        topic,
        publisher,
        queue,
        reader,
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
