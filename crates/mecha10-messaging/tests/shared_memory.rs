//! The same-machine transport: buses of one machine exchange messages through publishers'
//! shared-memory rings, not through zenoh, and nothing is lost silently or delivered twice.
#![cfg(m10_shm)]

use std::time::Duration;

mod common;

use common::{network, wait_for_routes};
use mecha10_messaging::{Publisher, QueueOptions, Subscription, TopicPath};

async fn next(sub: &Subscription) -> mecha10_messaging::Envelope {
    tokio::time::timeout(Duration::from_secs(5), sub.recv())
        .await
        .expect("a message in time")
        .expect("subscription open")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn same_machine_messages_take_the_ring_and_not_zenoh() {
    let buses = network(1, 0).await;
    let topic = TopicPath::new("/test/ring/only").expect("topic");
    let sub = buses[1]
        .subscribe(topic.clone(), QueueOptions { capacity: 1024 })
        .await
        .expect("sub");
    let publisher = buses[0].publisher(&topic, "talker").await.expect("pub");
    wait_for_routes(&publisher, &[&sub]).await;
    let before = publisher.stats();
    let first = publisher.sent();
    for i in 0..500u32 {
        publisher.publish_json(&i).await.expect("publish");
    }
    for i in 0..500u32 {
        let e = next(&sub).await;
        assert_eq!(e.decode::<u32>().expect("json"), i);
        assert_eq!(e.seq, first + u64::from(i));
        assert_eq!(&*e.publisher, "talker");
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    assert!(sub.try_recv().is_none(), "nothing arrives twice");
    let after = publisher.stats();
    assert_eq!(after.shared_memory - before.shared_memory, 500);
    assert_eq!(after.network, before.network, "no zenoh copies: {after:?}");
    assert_eq!(sub.dropped(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_subscriber_without_shared_memory_gets_zenoh_copies_and_no_one_gets_two() {
    let buses = network(2, 1).await;
    let topic = TopicPath::new("/test/ring/mixed").expect("topic");
    let ring_sub = buses[1]
        .subscribe(topic.clone(), QueueOptions { capacity: 1024 })
        .await
        .expect("ring sub");
    let net_sub = buses[2]
        .subscribe(topic.clone(), QueueOptions { capacity: 1024 })
        .await
        .expect("network sub");
    let publisher = buses[0].publisher(&topic, "talker").await.expect("pub");
    wait_for_routes(&publisher, &[&ring_sub, &net_sub]).await;
    let before = publisher.stats();
    for i in 0..300u32 {
        publisher.publish_json(&i).await.expect("publish");
    }
    for sub in [&ring_sub, &net_sub] {
        for i in 0..300u32 {
            assert_eq!(next(sub).await.decode::<u32>().expect("json"), i);
        }
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert!(
        ring_sub.try_recv().is_none(),
        "the ring reader ignored zenoh's copies"
    );
    assert!(net_sub.try_recv().is_none());
    let after = publisher.stats();
    assert_eq!(after.shared_memory - before.shared_memory, 300);
    assert_eq!(after.network - before.network, 300);
    assert!(!next_is_shared(&ring_sub, &publisher).await);
}

/// Whether a small message reached `sub` in shared memory (it should not: small messages are
/// copied out of the ring onto the subscriber's heap).
async fn next_is_shared(sub: &Subscription, publisher: &Publisher) -> bool {
    publisher.publish_json(&"small").await.expect("publish");
    next(sub).await.payload.is_shared_memory()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn large_payloads_stay_intact_while_held_and_arrive_without_a_copy() {
    let buses = network(1, 0).await;
    let topic = TopicPath::new("/test/ring/frames").expect("topic");
    let sub = buses[1]
        .subscribe(topic.clone(), QueueOptions { capacity: 64 })
        .await
        .expect("sub");
    let publisher = buses[0].publisher(&topic, "camera").await.expect("pub");
    wait_for_routes(&publisher, &[&sub]).await;
    // Counted from here: while routes form, a ping may rightly go through zenoh (zenoh reports
    // the subscriber before its Mecha10 announcement says that it reads rings).
    let before = publisher.stats();
    const FRAME: usize = 1024 * 1024 + 17;
    // A payload that fits a ring slot is copied there anyway: its buffer is on the heap, and
    // takes no chunk of the pool.
    assert!(!publisher.buffer(8).is_shared_memory());
    assert!(!publisher.buffer(1023).is_shared_memory());
    let mut held = Vec::new();
    for i in 0..24u8 {
        let mut buf = publisher.buffer(FRAME);
        assert!(buf.is_shared_memory());
        buf.fill(i);
        publisher.publish_buffer(buf).await.expect("publish");
        // The subscriber keeps every frame: the publisher must neither reuse a held chunk
        // nor stall.
        held.push(next(&sub).await);
    }
    for (i, e) in held.iter().enumerate() {
        let bytes = e.payload.bytes();
        assert_eq!(bytes.len(), FRAME);
        assert!(
            bytes.iter().all(|b| *b == i as u8),
            "frame {i} was overwritten while held"
        );
    }
    assert!(held[0].payload.is_shared_memory(), "zero-copy receive");
    assert_eq!(sub.dropped(), 0);
    let after = publisher.stats();
    assert_eq!(
        after.shared_memory - before.shared_memory,
        24,
        "every frame took the ring: {after:?}"
    );
    assert_eq!(
        after.network, before.network,
        "no frame took zenoh: {after:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_subscriber_that_falls_a_ring_behind_counts_what_it_lost() {
    let buses = network(1, 0).await;
    let topic = TopicPath::new("/test/ring/lapped").expect("topic");
    let sub = buses[1]
        .subscribe(topic.clone(), QueueOptions { capacity: 4096 })
        .await
        .expect("sub");
    let publisher = buses[0].publisher(&topic, "burst").await.expect("pub");
    wait_for_routes(&publisher, &[&sub]).await;
    const BURST: u64 = 3000;
    for i in 0..BURST {
        publisher
            .publish_raw(i.to_le_bytes().to_vec())
            .await
            .expect("publish");
    }
    let mut received = Vec::new();
    while let Some(e) = sub.try_recv() {
        received.push(u64::from_le_bytes(
            e.payload.bytes()[..8].try_into().expect("8 bytes"),
        ));
    }
    assert!(
        sub.dropped() > 0,
        "a burst larger than the ring laps the reader"
    );
    assert_eq!(
        received.len() as u64 + sub.dropped(),
        BURST,
        "every message is delivered or counted"
    );
    assert!(
        received.windows(2).all(|w| w[1] == w[0] + 1),
        "what arrives is the newest, in order"
    );
    assert_eq!(received.last(), Some(&(BURST - 1)));
}
