//! Two buses joined through zenoh over loopback TCP, as two node processes are.
#![cfg(feature = "zenoh")]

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

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_network_says_who_publishes_and_who_subscribes() {
    use mecha10_messaging::{Direction, TopicPattern};
    let (a, b) = joined_pair().await;
    let topic = TopicPath::new("/test/presence").expect("topic");
    let publisher = a.publisher(&topic, "speaker").await.expect("pub");
    let sub = b
        .subscribe_as(topic.clone(), QueueOptions::default(), "listener")
        .await
        .expect("sub");
    let _anonymous = b
        .subscribe(
            TopicPattern::new("/test/*").expect("pattern"),
            QueueOptions::default(),
        )
        .await
        .expect("sub");
    common::wait_for_routes(&publisher, &[&sub]).await;
    // The tokens reach the router's side as the routes do; ask from the other bus.
    let found = within(async {
        loop {
            let found = a.presence(Duration::from_secs(2)).await.expect("presence");
            if found.len() >= 3 {
                break found;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
    let summary: Vec<(Direction, &str, Option<&str>)> = found
        .iter()
        .filter(|p| p.topic.starts_with("/test/"))
        .map(|p| (p.direction, p.topic.as_str(), p.node.as_deref()))
        .collect();
    assert_eq!(
        summary,
        [
            (Direction::Subscribes, "/test/*", None),
            (Direction::Publishes, "/test/presence", Some("speaker")),
            (Direction::Subscribes, "/test/presence", Some("listener")),
        ]
    );
    // Dropped, it is gone, and the subscriptions stay. An answer can come back empty while
    // the network takes the token back (once in twelve runs, right after the drop), so wait for the state
    // itself rather than for the first answer without the publisher.
    drop(publisher);
    let subscribes_only = |found: &[mecha10_messaging::Presence]| {
        found.len() == 2 && found.iter().all(|p| p.direction == Direction::Subscribes)
    };
    within(async {
        loop {
            let found = b.presence(Duration::from_secs(2)).await.expect("presence");
            if subscribes_only(&found) {
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
}

/// `future`, or a failure after 20 s: a stuck wait fails rather than hangs.
async fn within<T>(future: impl std::future::Future<Output = T>) -> T {
    tokio::time::timeout(Duration::from_secs(20), future)
        .await
        .expect("in time")
}
