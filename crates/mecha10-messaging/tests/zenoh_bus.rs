//! Two buses joined through zenoh over loopback TCP, as two node processes are.

use std::time::Duration;

mod common;

use mecha10_messaging::{Bus, Encoding, QueueOptions, TopicPath};

async fn joined_pair() -> (Bus, Bus) {
    let mut buses = common::network(1, 0).await;
    let peer = buses.pop().expect("peer");
    (buses.pop().expect("router"), peer)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn messages_cross_zenoh_in_order_without_local_duplicates() {
    let (a, b) = joined_pair().await;
    let topic = TopicPath::new("/test/order").expect("topic");
    let sub = b
        .subscribe(topic.clone(), QueueOptions { capacity: 1024 })
        .await
        .expect("sub");
    let local = a
        .subscribe(topic.clone(), QueueOptions { capacity: 1024 })
        .await
        .expect("local sub");
    let publisher = a.publisher(&topic, "tester").await.expect("pub");
    common::wait_for_routes(&publisher, &[&sub]).await;
    while local.try_recv().is_some() {}
    let first_seq = publisher.sent();
    for i in 0..200u32 {
        publisher.publish_json(&i).await.expect("publish");
    }
    for i in 0..200u32 {
        let e = tokio::time::timeout(Duration::from_secs(5), sub.recv())
            .await
            .expect("in time")
            .expect("open");
        assert_eq!(e.decode::<u32>().expect("decode"), i);
        assert_eq!(e.seq, first_seq + u64::from(i));
        assert_eq!(&*e.publisher, "tester");
    }
    // The publisher's own bus delivered each message once, in-process, not again via zenoh.
    let mut local_count = 0;
    while local.try_recv().is_some() {
        local_count += 1;
    }
    assert_eq!(local_count, 200);
    assert_eq!(sub.dropped(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn large_raw_buffer_arrives_intact() {
    let (a, b) = joined_pair().await;
    let topic = TopicPath::new("/test/big").expect("topic");
    let sub = b
        .subscribe(topic.clone(), QueueOptions::default())
        .await
        .expect("sub");
    let publisher = a.publisher(&topic, "camera").await.expect("pub");
    common::wait_for_routes(&publisher, &[&sub]).await;
    let mut buf = publisher.buffer(4 * 1024 * 1024);
    for (i, byte) in buf.iter_mut().enumerate() {
        *byte = (i % 251) as u8;
    }
    publisher.publish_buffer(buf).await.expect("publish");
    let e = tokio::time::timeout(Duration::from_secs(5), sub.recv())
        .await
        .expect("in time")
        .expect("open");
    assert_eq!(e.encoding, Encoding::Raw);
    let bytes = e.payload.bytes();
    assert_eq!(bytes.len(), 4 * 1024 * 1024);
    assert!(bytes.iter().enumerate().all(|(i, b)| *b == (i % 251) as u8));
}
