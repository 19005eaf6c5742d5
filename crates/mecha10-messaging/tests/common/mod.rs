//! Set-up shared by the bus's integration tests: buses joined through zenoh over loopback TCP,
//! as node processes are.
#![allow(dead_code)]

use mecha10_messaging::{Bus, NetworkConfig, NetworkMode};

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
    buses
}
