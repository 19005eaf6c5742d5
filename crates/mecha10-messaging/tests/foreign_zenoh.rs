//! Plain zenoh sessions (not Mecha10) beside Mecha10 buses: a subscriber on a public key gets
//! every message while a same-machine Mecha10 subscriber reads the ring, the ring alone
//! carries messages again once it leaves, and a put without a Mecha10 header reaches Mecha10
//! subscribers as a foreign message.
#![cfg(m10_shm)]

use std::time::Duration;

mod common;

use common::network_at;
use mecha10_messaging::{Encoding, Envelope, QueueOptions, Subscription, TopicPath};

/// A plain zenoh session in client mode against the router at `endpoint`.
async fn plain_client(endpoint: &str) -> zenoh::Session {
    let mut config = zenoh::Config::default();
    config.insert_json5("mode", "\"client\"").expect("mode");
    config
        .insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
        .expect("endpoints");
    zenoh::open(config).await.expect("plain zenoh session")
}

/// The seq of a sample's Mecha10 header (bytes 3..11 of the attachment).
fn seq_of(sample: &zenoh::sample::Sample) -> u64 {
    let header = sample.attachment().expect("a Mecha10 header").to_bytes();
    let mut seq = [0; 8];
    seq.copy_from_slice(&header[3..11]);
    u64::from_le_bytes(seq)
}

async fn next(sub: &Subscription) -> Envelope {
    tokio::time::timeout(Duration::from_secs(10), sub.recv())
        .await
        .expect("a message in time")
        .expect("subscription open")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_subscriber_gets_every_message_beside_a_ring_reader() {
    // The publisher is the router's bus, as in the other tests: peers here have no listening
    // endpoint to meet each other on.
    let (buses, endpoint) = network_at(1, 0).await;
    let topic = TopicPath::new("/test/foreign/out").expect("topic");
    let ring_reader = buses[1]
        .subscribe(topic.clone(), QueueOptions { capacity: 4096 })
        .await
        .expect("sub");
    let publisher = buses[0].publisher(&topic, "talker").await.expect("pub");
    // The ring reader is attached: a message reaches it through the ring.
    let mut n = 0u64;
    loop {
        publisher.publish_json(&n).await.expect("publish");
        n += 1;
        let heard = ring_reader.try_recv().is_some();
        if heard && publisher.stats().shared_memory > 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    while ring_reader.try_recv().is_some() {}
    let from = n;

    let plain = plain_client(&endpoint).await;
    let samples = plain
        .declare_subscriber("mecha10/**")
        .with(zenoh::handlers::FifoChannel::new(4096))
        .await
        .expect("plain subscriber");
    // Until the gateway has seen it and the publisher has heard so, messages go by the ring
    // only; from the first one the plain subscriber gets, it gets them all.
    let first = loop {
        publisher.publish_json(&n).await.expect("publish");
        n += 1;
        if let Ok(sample) =
            tokio::time::timeout(Duration::from_millis(20), samples.recv_async()).await
        {
            break seq_of(&sample.expect("sample"));
        }
    };
    for _ in 0..500 {
        publisher.publish_json(&n).await.expect("publish");
        n += 1;
    }
    for expected in first + 1..n {
        let sample = tokio::time::timeout(Duration::from_secs(10), samples.recv_async())
            .await
            .expect("a sample in time")
            .expect("sample");
        assert_eq!(sample.key_expr().as_str(), "mecha10/test/foreign/out");
        assert_eq!(seq_of(&sample), expected);
        let value: u64 = serde_json::from_slice(&sample.payload().to_bytes()).expect("json");
        assert_eq!(value, expected);
    }
    // The ring reader got them all too, once.
    let mut heard = 0;
    while let Some(e) = ring_reader.try_recv() {
        assert_eq!(e.decode::<u64>().expect("json"), e.seq);
        heard += 1;
    }
    assert_eq!(heard, n - from, "{:?}", publisher.stats());

    // Once the plain subscriber has gone, the ring alone carries messages again.
    drop(samples);
    loop {
        let before = publisher.stats();
        publisher.publish_json(&n).await.expect("publish");
        n += 1;
        let after = publisher.stats();
        if after.network == before.network {
            assert_eq!(after.shared_memory, before.shared_memory + 1);
            break;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_put_reaches_mecha10_subscribers_as_a_foreign_message() {
    let (buses, endpoint) = network_at(1, 0).await;
    let topic = TopicPath::new("/test/foreign/in").expect("topic");
    let sub = buses[1]
        .subscribe(topic.clone(), QueueOptions { capacity: 4096 })
        .await
        .expect("sub");
    let plain = plain_client(&endpoint).await;
    // Routes form: put until one arrives, then take the rest up to the last put.
    let mut last = 0u32;
    let mut first = None;
    while first.is_none() {
        last += 1;
        assert!(last < 1000, "no plain put reached the subscriber");
        plain
            .put(topic.key_expr(), format!("{{\"n\": {last}}}"))
            .await
            .expect("put");
        first = tokio::time::timeout(Duration::from_millis(20), sub.recv())
            .await
            .ok()
            .flatten();
    }
    let mut e = first.expect("first");
    loop {
        assert_eq!(&*e.publisher, "zenoh:foreign");
        assert_eq!(e.encoding, Encoding::Json);
        assert_eq!(e.topic, topic);
        if e.decode::<serde_json::Value>().expect("json")["n"] == last {
            break;
        }
        e = next(&sub).await;
    }

    plain
        .put(topic.key_expr(), vec![0u8, 1, 2, 255])
        .await
        .expect("put raw");
    plain
        .put(topic.key_expr(), "[1, 2]")
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .await
        .expect("put json");
    let raw = next(&sub).await;
    assert_eq!(raw.encoding, Encoding::Raw);
    assert_eq!(&*raw.payload.bytes(), &[0, 1, 2, 255]);
    let json = next(&sub).await;
    assert_eq!(json.decode::<Vec<u8>>().expect("json"), [1, 2]);
    assert_eq!(json.seq, raw.seq + 1, "numbered in order from one source");
    assert!(json.timestamp_ns >= raw.timestamp_ns && raw.timestamp_ns > 0);
    assert_eq!(&*json.publisher, "zenoh:foreign");
}
