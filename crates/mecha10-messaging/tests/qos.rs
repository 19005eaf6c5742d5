//! Quality of service between two processes' buses joined through zenoh: a reliable topic
//! loses nothing in a burst to a slow subscriber, on the same machine too (where the
//! publisher's ring, which laps a best-effort reader, waits for a reliable one).
#![cfg(feature = "zenoh")]

use std::time::Duration;

mod common;

use mecha10_messaging::{Qos, TopicPath};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reliable_burst_to_a_slow_subscriber_in_another_process_loses_nothing() {
    const BURST: u32 = 20_000;
    let mut buses = common::network(1, 0).await;
    let (b, a) = (buses.pop().expect("peer"), buses.pop().expect("router"));
    let topic = TopicPath::new("/test/reliable").expect("topic");
    let sub = b
        .subscribe_as(topic.clone(), Qos::reliable().depth(16), "slow")
        .await
        .expect("sub");
    let publisher = a
        .publisher_with(&topic, "burst", Qos::reliable())
        .await
        .expect("pub");
    common::wait_for_routes(&publisher, &[&sub]).await;
    let before = publisher.stats();
    let sending = tokio::spawn(async move {
        for i in 0..BURST {
            publisher.publish_json(&i).await.expect("publish");
        }
        publisher
    });
    for i in 0..BURST {
        let e = tokio::time::timeout(Duration::from_secs(20), sub.recv())
            .await
            .expect("in time")
            .expect("open");
        assert_eq!(
            e.decode::<u32>().expect("decode"),
            i,
            "in order, none missing"
        );
        if i % 1000 == 0 {
            // Slower than the publisher: its queue of 16 fills while this sleeps.
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }
    let publisher = sending.await.expect("sender");
    assert_eq!(sub.dropped(), 0);
    let after = publisher.stats();
    assert_eq!(
        (
            after.shared_memory - before.shared_memory,
            after.network - before.network
        ),
        if cfg!(all(feature = "shm", target_os = "linux")) {
            (u64::from(BURST), 0)
        } else {
            (0, u64::from(BURST))
        },
        "with shared memory, a reliable reader reads the ring, whose reliable writer waits for it"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_late_transient_local_subscriber_in_another_process_gets_the_history_then_live() {
    let mut buses = common::network(1, 0).await;
    let (b, a) = (buses.pop().expect("peer"), buses.pop().expect("router"));
    let topic = TopicPath::new("/test/status").expect("topic");
    let publisher = a
        .publisher_with(&topic, "executor", Qos::reliable().transient_local(3))
        .await
        .expect("pub");
    for i in 0..10u32 {
        publisher.publish_json(&i).await.expect("publish");
    }
    // Joins after the fact, on the other bus: the last three come first.
    let late = b
        .subscribe(topic.clone(), Qos::reliable().transient_local(16))
        .await
        .expect("sub");
    let volatile = b
        .subscribe(topic.clone(), Qos::reliable())
        .await
        .expect("sub");
    let mut got = Vec::new();
    for _ in 0..3 {
        let e = tokio::time::timeout(Duration::from_secs(10), late.recv())
            .await
            .expect("in time")
            .expect("open");
        got.push(e.decode::<u32>().expect("decode"));
    }
    assert_eq!(got, [7, 8, 9]);
    assert!(volatile.try_recv().is_none(), "volatile: no history");
    // Live messages follow, once each, in order.
    common::wait_for_routes(&publisher, &[&volatile]).await;
    while late.try_recv().is_some() {}
    publisher.publish_json(&100u32).await.expect("publish");
    let next = tokio::time::timeout(Duration::from_secs(10), late.recv())
        .await
        .expect("in time")
        .expect("open");
    assert_eq!(next.decode::<u32>().expect("decode"), 100);
}
