//! Set-up shared by the bus's integration tests: buses joined through zenoh over loopback TCP,
//! as node processes are.
#![allow(dead_code)]

use std::time::Duration;

use mecha10_messaging::{Bus, NetworkConfig, NetworkMode, Publisher, Subscription};

/// A loopback TCP port nobody listens on.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("free port")
}

/// A router bus and `peers` more buses connected to it, the last `without_shm` of them with
/// shared memory off (as a process on another machine would be).
pub async fn network(peers: usize, without_shm: usize) -> Vec<Bus> {
    network_at(peers, without_shm).await.0
}

/// [`network`], and the router's endpoint.
pub async fn network_at(peers: usize, without_shm: usize) -> (Vec<Bus>, String) {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut buses = vec![Bus::connect(&NetworkConfig {
        mode: NetworkMode::Router,
        listen: vec![endpoint.clone()],
        ..Default::default()
    })
    .await
    .expect("router")];
    for i in 0..peers {
        buses.push(
            Bus::connect(&NetworkConfig {
                mode: NetworkMode::Peer,
                connect: vec![endpoint.clone()],
                shared_memory: i + without_shm < peers,
                ..Default::default()
            })
            .await
            .expect("peer"),
        );
    }
    (buses, endpoint)
}

/// Publishes pings until every subscriber has seen one, then empties their queues.
pub async fn wait_for_routes(publisher: &Publisher, subs: &[&Subscription]) {
    let mut seen = vec![false; subs.len()];
    for _ in 0..200 {
        publisher.publish_json(&"ping").await.expect("ping");
        tokio::time::sleep(Duration::from_millis(25)).await;
        for (s, sub) in subs.iter().enumerate() {
            if sub.try_recv().is_some() {
                seen[s] = true;
            }
        }
        if seen.iter().all(|s| *s) {
            // Announcements settle a little after the first message gets through.
            tokio::time::sleep(Duration::from_millis(200)).await;
            for sub in subs {
                while sub.try_recv().is_some() {}
            }
            return;
        }
    }
    panic!("subscribers reached: {seen:?}");
}
