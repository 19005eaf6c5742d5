//! Shared memory of killed node processes does not pile up in `/dev/shm`.
//!
//! A test binary of its own: it counts the segments of the whole machine, so no other test may
//! be allocating shared memory in this process meanwhile (cargo runs test binaries one by one).
#![cfg(m10_shm)]

use std::time::Duration;

mod common;

use common::free_port;
use mecha10_messaging::{Bus, NetworkConfig, NetworkMode, TopicPath};

fn shm_segments() -> usize {
    std::fs::read_dir("/dev/shm")
        .map(|d| d.count())
        .unwrap_or(0)
}

const CHILD_VAR: &str = "MECHA10_SHM_TEST_CHILD";

/// Run as a child process by `killed_publisher_leaves_no_shared_memory_behind`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shm_child_allocates_and_waits() {
    let Ok(endpoint) = std::env::var(CHILD_VAR) else {
        return;
    };
    let bus = Bus::connect(&NetworkConfig {
        connect: vec![endpoint],
        ..Default::default()
    })
    .await
    .expect("bus");
    let publisher = bus
        .publisher(&TopicPath::new("/test/shm").expect("topic"), "child")
        .await
        .expect("pub");
    for _ in 0..200 {
        let buf = publisher.buffer(1024 * 1024);
        if buf.is_shared_memory() {
            publisher.publish_buffer(buf).await.expect("publish");
            println!("ALLOCATED");
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    tokio::time::sleep(Duration::from_secs(60)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn killed_publisher_leaves_no_shared_memory_behind() {
    if std::env::var_os(CHILD_VAR).is_some() || !std::path::Path::new("/dev/shm").is_dir() {
        return;
    }
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let router = Bus::connect(&NetworkConfig {
        mode: NetworkMode::Router,
        listen: vec![endpoint.clone()],
        ..Default::default()
    })
    .await
    .expect("router");
    let before = shm_segments();
    let mut rounds = Vec::new();
    for _ in 0..3 {
        let mut child = std::process::Command::new(std::env::current_exe().expect("exe"))
            .args([
                "--exact",
                "shm_child_allocates_and_waits",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_VAR, &endpoint)
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("child");
        let mut out = std::io::BufReader::new(child.stdout.take().expect("stdout"));
        let mut line = String::new();
        while std::io::BufRead::read_line(&mut out, &mut line).expect("read") > 0
            && !line.contains("ALLOCATED")
        {
            line.clear();
        }
        assert!(
            line.contains("ALLOCATED"),
            "the child never got a shared-memory buffer"
        );
        let while_alive = shm_segments();
        child.kill().expect("SIGKILL");
        let _ = child.wait();
        rounds.push(while_alive);
    }
    // A new process joining cleans up after the dead ones.
    let fresh = Bus::connect(&NetworkConfig {
        connect: vec![endpoint],
        ..Default::default()
    })
    .await
    .expect("fresh");
    let after = shm_segments();
    drop(fresh);
    drop(router);
    assert!(
        rounds[0] > before,
        "the child made no segment ({before} before, {} while alive)",
        rounds[0]
    );
    assert!(
        rounds[2] <= rounds[0],
        "segments piled up across restarts: {rounds:?} (before: {before})"
    );
    assert!(
        after <= before + 1,
        "{after} segments after cleanup, {before} before: {rounds:?}"
    );
}
