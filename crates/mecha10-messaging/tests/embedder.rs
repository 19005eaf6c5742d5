//! A user's own program on a current-thread tokio runtime (`#[tokio::main(flavor =
//! "current_thread")]`), which zenoh cannot run on: `Bus::connect` says why instead of
//! panicking, and the in-process bus works there.
#![cfg(feature = "zenoh")]

mod common;

use mecha10_messaging::{Bus, Error, NetworkConfig, NetworkMode, QueueOptions, TopicPath};

#[tokio::test(flavor = "current_thread")]
async fn connect_on_a_current_thread_runtime_says_why_it_cannot() {
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let result = Bus::connect(&NetworkConfig {
        mode: NetworkMode::Router,
        listen: vec![endpoint],
        ..Default::default()
    })
    .await;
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
    let bus = Bus::in_process();
    let topic = TopicPath::new("/embedded").unwrap();
    let sub = bus
        .subscribe(topic.clone(), QueueOptions::default())
        .await
        .unwrap();
    bus.publisher(&topic, "me")
        .await
        .unwrap()
        .publish_json(&1)
        .await
        .unwrap();
    assert_eq!(sub.recv().await.unwrap().decode::<i32>().unwrap(), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 1)]
async fn one_worker_thread_is_enough() {
    let endpoint = format!("tcp/127.0.0.1:{}", common::free_port());
    let bus = Bus::connect(&NetworkConfig {
        mode: NetworkMode::Router,
        listen: vec![endpoint],
        ..Default::default()
    })
    .await
    .expect("connect on one worker");
    let topic = TopicPath::new("/embedded").unwrap();
    let sub = bus
        .subscribe(topic.clone(), QueueOptions::default())
        .await
        .unwrap();
    bus.publisher(&topic, "me")
        .await
        .unwrap()
        .publish_json(&2)
        .await
        .unwrap();
    assert_eq!(sub.recv().await.unwrap().decode::<i32>().unwrap(), 2);
    bus.close().await;
}
