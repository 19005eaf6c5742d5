//! A user's own program on a current-thread tokio runtime (`#[tokio::main(flavor =
//! "current_thread")]`), which zenoh cannot run on: `Bus::connect` says why instead of
//! panicking, and the in-process bus works there.
#![cfg(feature = "zenoh")]

mod common;

use mecha10_messaging::{Bus, Error, NetworkConfig, NetworkMode, QueueOptions, TopicPath};

/// A router listening on a free loopback port.
fn router() -> NetworkConfig {
    NetworkConfig {
        mode: NetworkMode::Router,
        listen: vec![format!("tcp/127.0.0.1:{}", common::free_port())],
        ..Default::default()
    }
}

/// Publishes `value` on `bus` and receives it back.
async fn round_trip(bus: &Bus, value: i32) {
    let topic = TopicPath::new("/embedded").unwrap();
    let sub = bus
        .subscribe(topic.clone(), QueueOptions::default())
        .await
        .unwrap();
    bus.publisher(&topic, "me")
        .await
        .unwrap()
        .publish_json(&value)
        .await
        .unwrap();
    assert_eq!(sub.recv().await.unwrap().decode::<i32>().unwrap(), value);
}

#[tokio::test(flavor = "current_thread")]
async fn connect_on_a_current_thread_runtime_says_why_it_cannot() {
    let result = Bus::connect(&router()).await;
    let Err(error @ Error::Runtime(_)) = result else {
        panic!("expected Error::Runtime, got {:?}", result.map(|_| ()));
    };
    let text = error.to_string();
    assert!(
        text.contains("needs a multi-thread tokio runtime"),
        "{text}"
    );
    assert!(text.contains("worker_threads = 1"), "{text}");
    // The in-process bus runs there.
    round_trip(&Bus::in_process(), 1).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 1)]
async fn one_worker_thread_is_enough() {
    let bus = Bus::connect(&router())
        .await
        .expect("connect on one worker");
    round_trip(&bus, 2).await;
    bus.close().await;
}
