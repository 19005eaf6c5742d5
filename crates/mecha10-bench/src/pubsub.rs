//! `pubsub`: one-way latency and throughput between two processes, Mecha10's bus against raw
//! zenoh on the same payloads and the same zenoh configuration, against iceoryx2 (zero-copy
//! shared memory, event-driven) and against Redis Streams when a `redis-server` is installed;
//! plus in-process delivery, the machine's wake-up floors, and the ratios issue 12's targets
//! are stated in. The two same-machine transports, Mecha10's ring and iceoryx2, are also
//! compared on bursts (`pubsub_burst`) and on what they leave in shared memory after
//! `kill -9` and whether the next start removes it (`shm_cleanup`).
//!
//! The subscriber is a child process (this binary, `__pubsub-peer`, see `peer_process`). Every
//! measured message carries the publisher's wall-clock time taken *before* the buffer was
//! allocated and filled, and (16 bytes or more) the time the fill ended; the subscriber
//! subtracts both from its own wall clock on arrival (`timestamped_frame`). Both processes read
//! the same kernel clock, so this is one-way latency, filling included, and what the transport
//! added on top of the fill. Warm-up messages carry 0 and are not counted.
//!
//! Mecha10's latency subscriber waits as a node's code does (`mecha10_runtime`'s node
//! process): on a current-thread runtime of its own, the bus on a two-worker one.
//! `mecha10_two_workers` is the shape node processes had before, the subscriber a task on the
//! bus's runtime, kept in the report to show what the receive path costs.

use std::io::Write;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use mecha10_messaging::{
    wall_clock_ns, Bus, NetworkConfig, NetworkMode, QueueOptions, Subscription, TopicPath,
};
use serde_json::{json, Value};

use crate::peer_process::{ready, PeerProcess};
use crate::timestamped_frame::{stamp, Arrivals};
use crate::wake_floor::{wake_floor, WakeReceiver};

/// Payload sizes measured: small, a page, a 640x480 RGB camera frame, a large frame.
const SIZES: [usize; 4] = [8, 4096, CAMERA_FRAME, 4 * 1024 * 1024];
/// 640 x 480 x 3 bytes, sent at a camera's 30 Hz.
const CAMERA_FRAME: usize = 640 * 480 * 3;
const WARMUP: usize = 50;

fn messages_for(size: usize) -> (usize, Duration) {
    if size >= 1024 * 1024 {
        (200, Duration::from_millis(20))
    } else if size == CAMERA_FRAME {
        (200, Duration::from_micros(33_333))
    } else {
        (2000, Duration::from_micros(500))
    }
}

/// Runs the suite and returns its JSON.
pub fn run() -> Result<Value> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let mut latency = serde_json::Map::new();
    for transport in [
        Transport::Mecha10,
        Transport::Mecha10TwoWorkers,
        Transport::Zenoh,
    ] {
        let mut per_size = serde_json::Map::new();
        for size in SIZES {
            let stats = rt.block_on(latency_case(transport, size, None))?;
            per_size.insert(size_name(size), stats);
        }
        latency.insert(transport.name().into(), Value::Object(per_size));
    }
    let iceoryx2_dead_runs_removed = crate::iceoryx2_pubsub::remove_domains_of_dead_runs()?;
    let mut per_size = serde_json::Map::new();
    for size in SIZES {
        let (count, interval) = messages_for(size);
        let stats = crate::iceoryx2_pubsub::latency(size, count, WARMUP, interval)?;
        per_size.insert(size_name(size), stats);
    }
    latency.insert("iceoryx2".into(), Value::Object(per_size));
    let mut throughput = serde_json::Map::new();
    for transport in [Transport::Mecha10, Transport::Zenoh] {
        throughput.insert(
            transport.name().into(),
            rt.block_on(throughput_case(transport))?,
        );
    }
    let reliable = rt.block_on(reliable_throughput_case())?;
    let redis = match crate::redis_streams::find_server() {
        Some(server) => crate::redis_streams::latency(&server)?,
        None => json!(REDIS_SKIPPED),
    };
    // Nodes of one process share its runtime; both of its shapes are measured.
    let same_thread = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let in_process = json!({
        "same_thread": same_thread.block_on(in_process_latency())?,
        "cross_thread": rt.block_on(in_process_latency())?,
    });
    let wake_floor = json!({
        "blocking_thread": wake_floor(WakeReceiver::Thread)?,
        "tokio_task_2_workers": wake_floor(WakeReceiver::Tokio)?,
    });
    let burst = crate::pubsub_burst::run(&rt)?;
    let cleanup_after_kill_9 = crate::shm_cleanup::run()?;
    let mut report = json!({
        "suite": "pubsub",
        "method": "two processes on one machine. Mecha10 and raw zenoh: zenoh peers over loopback TCP with shared memory on, published from a tokio task; the subscriber: Mecha10, where recv() returns on a current-thread runtime of its own, as in a node process, with the bus on a 2-worker runtime (mecha10_two_workers: recv() on that 2-worker runtime); zenoh, its callback on a 2-worker runtime. iceoryx2: a publish-subscribe service of [u8] and an event service, the subscriber a thread blocked in Listener::timed_wait, the publisher a thread that loans, fills in place, sends and notifies. Every publisher is paced by a sleeping thread at 2 kHz (8 B, 4 KB), 30 Hz (900 KB: a 640x480x3 camera frame) or 50 Hz (4 MB): publish_rate_hz is the rate it reached. One-way latency from the publisher's clock before taking the buffer to the subscriber's wall clock on arrival; minus_fill: from the publisher's clock once the buffer was filled",
        "one_way_latency": latency,
        "iceoryx2_domains_of_dead_runs_removed": iceoryx2_dead_runs_removed,
        "throughput_8B": throughput,
        "reliable_8B": reliable,
        "reliable_method": "Mecha10 only: 200000 × 8 B as fast as the publisher can, both sides reliable (the subscriber's queue of 1024 holds the publisher back instead of dropping); lost counts the sequence numbers that never arrived, msgs_per_s is the subscriber's rate from its first message to its last",
        "redis_streams": redis,
        "in_process_8B": in_process,
        "in_process_method": "publish on an in-process bus to a subscriber task waiting in recv(); same_thread: a current-thread runtime (the receiver runs when the publisher yields), cross_thread: a 2-worker runtime (the receiver is woken on the other worker)",
        "wake_floor_8B": wake_floor,
        "burst": burst,
        "burst_method": crate::pubsub_burst::METHOD,
        "cleanup_after_kill_9": cleanup_after_kill_9,
        "cleanup_method": crate::shm_cleanup::METHOD,
        "wake_floor_method": "one datagram over a Unix socket from a thread to a receiver that sleeps until it arrives, every 1 ms; the receiver is a plain thread blocked in recv, or a task on a 2-worker tokio runtime (as a node process runs) awaiting it: the least a wake-up across threads costs on this machine",
    });
    report["ratios"] = ratios(&report);
    report["targets"] = targets(&report);
    Ok(report)
}

const REDIS_SKIPPED: &str = "skipped: redis-server is not on PATH (apt-get install redis-server)";

/// A p50 of the report, in microseconds (NaN when it was not measured).
fn p50_at(report: &Value, path: &[&str]) -> f64 {
    path.iter()
        .fold(report, |v, key| &v[*key])
        .get("p50_us")
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

fn ratios(report: &Value) -> Value {
    let p50 = |t: &str, s: &str| p50_at(report, &["one_way_latency", t, s]);
    json!({
        "mecha10_over_zenoh_p50_8B": p50("mecha10", "8B") / p50("zenoh", "8B"),
        "mecha10_over_zenoh_p50_4KB": p50("mecha10", "4KB") / p50("zenoh", "4KB"),
        "mecha10_over_iceoryx2_p50_8B": p50("mecha10", "8B") / p50("iceoryx2", "8B"),
        "mecha10_over_iceoryx2_p50_4KB": p50("mecha10", "4KB") / p50("iceoryx2", "4KB"),
        "mecha10_4MB_p50_us": p50("mecha10", "4MB"),
        "mecha10_over_mecha10_two_workers_p50_8B": p50("mecha10", "8B") / p50("mecha10_two_workers", "8B"),
        "mecha10_over_mecha10_two_workers_p50_4KB": p50("mecha10", "4KB") / p50("mecha10_two_workers", "4KB"),
    })
}

/// Issue 12's performance targets, each as its value in this run, the bound, and whether it
/// was met (null when a peer was not measured).
fn targets(report: &Value) -> Value {
    let lat = |path: &[&str]| {
        let mut full = vec!["one_way_latency"];
        full.extend_from_slice(path);
        p50_at(report, &full)
    };
    let mecha10_8b = lat(&["mecha10", "8B"]);
    let blocked_floor = p50_at(report, &["wake_floor_8B", "blocking_thread"]);
    let redis_task = p50_at(report, &["redis_streams", "consumer_tokio_task_8B"]);
    let added = |t: &str| lat(&[t, "4MB", "minus_fill"]);
    let number = |path: &[&str]| {
        path.iter()
            .try_fold(report, |v, k| v.get(k))
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN)
    };
    let target = |value: f64, bound: f64, at_most: bool| {
        let met = if value.is_nan() {
            Value::Null
        } else {
            json!(if at_most {
                value <= bound
            } else {
                value >= bound
            })
        };
        let bound_key = if at_most { "at_most" } else { "at_least" };
        json!({"value": finite_or_null(value), bound_key: bound, "met": met})
    };
    json!({
        "mecha10_8B_p50_over_iceoryx2_8B_p50": target(mecha10_8b / lat(&["iceoryx2", "8B"]), 2.0, true),
        "mecha10_8B_p50_over_blocked_floor_plus_10us": target(mecha10_8b / (blocked_floor + 10.0), 1.3, true),
        "redis_tokio_task_p50_over_mecha10_8B_p50": target(redis_task / mecha10_8b, 2.0, false),
        "mecha10_4MB_added_minus_iceoryx2_4MB_added_us": target(added("mecha10") - added("iceoryx2"), 20.0, true),
        "reliable_8B_lost": target(number(&["reliable_8B", "lost"]), 0.0, true),
        "reliable_8B_received_msgs_per_s": target(number(&["reliable_8B", "msgs_per_s"]), 1e6, false),
    })
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// Paces a publisher at one message every `interval` by the monotonic clock, sleeping its
/// thread: tokio's timer rounds every sleep up to a whole millisecond, which would turn 2 kHz
/// into about 600 Hz.
pub(crate) struct Pacer {
    interval: Duration,
    next: Instant,
}

impl Pacer {
    pub(crate) fn new(interval: Duration) -> Self {
        Self {
            interval,
            next: Instant::now() + interval,
        }
    }

    /// Sleeps until the next message is due.
    pub(crate) fn wait(&mut self) {
        let now = Instant::now();
        if let Some(left) = self.next.checked_duration_since(now) {
            std::thread::sleep(left);
        }
        // A late message does not make the next ones come in a burst.
        self.next = self.next.max(now) + self.interval;
    }
}

fn size_name(size: usize) -> String {
    match size {
        8 => "8B".into(),
        4096 => "4KB".into(),
        CAMERA_FRAME => "900KB".into(),
        s if s == 4 * 1024 * 1024 => "4MB".into(),
        s => format!("{s}B"),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Transport {
    /// Mecha10 as a node process runs it: the subscriber's `recv` on a current-thread runtime
    /// of its own, the bus (zenoh) on a two-worker one.
    Mecha10,
    /// Mecha10 with the subscriber's `recv` on the bus's two-worker runtime, as node
    /// processes ran before (latency only).
    Mecha10TwoWorkers,
    Zenoh,
}

impl Transport {
    fn name(self) -> &'static str {
        match self {
            Transport::Mecha10 => "mecha10",
            Transport::Mecha10TwoWorkers => "mecha10_two_workers",
            Transport::Zenoh => "zenoh",
        }
    }

    fn parse(s: &str) -> Result<Self> {
        match s {
            "mecha10" => Ok(Transport::Mecha10),
            "mecha10_two_workers" => Ok(Transport::Mecha10TwoWorkers),
            "zenoh" => Ok(Transport::Zenoh),
            other => bail!("unknown transport `{other}`"),
        }
    }
}

pub(crate) fn free_port() -> Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

pub(crate) fn network(listen: Option<&str>, connect: Option<&str>) -> NetworkConfig {
    NetworkConfig {
        mode: NetworkMode::Peer,
        listen: listen.into_iter().map(String::from).collect(),
        connect: connect.into_iter().map(String::from).collect(),
        ..Default::default()
    }
}

/// One latency run; with `recorder`, a recorder process (`__record`, as `mecha10 record --all`)
/// joins the subscriber's endpoint first and records into that file throughout, and its
/// counts are in the result's `recorder`.
pub(crate) async fn latency_case(
    transport: Transport,
    size: usize,
    recorder: Option<&std::path::Path>,
) -> Result<Value> {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let (count, interval) = messages_for(size);
    let peer = PeerProcess::spawn(&[
        "latency".into(),
        transport.name().into(),
        endpoint.clone(),
        count.to_string(),
    ])?;
    let recorder = match recorder {
        Some(file) => {
            let secs = (interval * (WARMUP + count) as u32).as_secs() + 5;
            let process = PeerProcess::spawn_as(
                "__record",
                &[
                    endpoint.clone(),
                    file.display().to_string(),
                    secs.to_string(),
                ],
            )?;
            tokio::time::sleep(Duration::from_secs(1)).await;
            Some(process)
        }
        None => None,
    };
    let config = network(None, Some(&endpoint));
    match transport {
        Transport::Mecha10 | Transport::Mecha10TwoWorkers => {
            let bus = Bus::connect(&config).await?;
            let publisher = bus
                .publisher(&TopicPath::new("/bench/latency")?, "bench")
                .await?;
            tokio::time::sleep(Duration::from_millis(500)).await;
            // The publisher's two steps of every measured message, timed apart.
            let (mut fills, mut publishes) = (Vec::new(), Vec::new());
            let mut measured_since = Instant::now();
            let mut pacer = Pacer::new(interval);
            for i in 0..WARMUP + count {
                if i == WARMUP {
                    measured_since = Instant::now();
                }
                let t0 = if i < WARMUP { 0 } else { wall_clock_ns() };
                let started = Instant::now();
                let mut buf = publisher.buffer(size);
                stamp(&mut buf, t0, i as u8);
                let filled = Instant::now();
                publisher.publish_buffer(buf).await?;
                if i >= WARMUP {
                    fills.push((filled - started).as_nanos() as u64);
                    publishes.push(filled.elapsed().as_nanos() as u64);
                }
                tokio::task::block_in_place(|| pacer.wait());
            }
            let rate = count as f64 / measured_since.elapsed().as_secs_f64();
            let mut result = tokio::task::spawn_blocking(move || peer.result()).await??;
            result["sent"] = json!(count);
            result["publish_rate_hz"] = json!(rate);
            result["producer_alloc_and_fill_in_run"] = summarize(fills);
            result["publish_buffer_call"] = summarize(publishes);
            // The same work back to back, with warm caches, and no publishing.
            let mut fill = Vec::with_capacity(50);
            for i in 0..50u8 {
                let t0 = std::time::Instant::now();
                let mut buf = publisher.buffer(size);
                stamp(&mut buf, 1, i);
                fill.push(t0.elapsed().as_nanos() as u64);
                drop(buf);
            }
            result["producer_alloc_and_fill"] = summarize(fill);
            bus.close().await;
            if let Some(recorder) = recorder {
                result["recorder"] =
                    tokio::task::spawn_blocking(move || recorder.result()).await??;
            }
            Ok(result)
        }
        Transport::Zenoh => {
            let (session, publisher) = raw_publisher(&config, "bench/latency").await?;
            let mut measured_since = Instant::now();
            let mut pacer = Pacer::new(interval);
            for i in 0..WARMUP + count {
                if i == WARMUP {
                    measured_since = Instant::now();
                }
                let t0 = if i < WARMUP { 0 } else { wall_clock_ns() };
                let payload = zenoh_buffer(&session, size, t0, i as u8);
                publisher.put(payload).await.map_err(anyhow::Error::msg)?;
                tokio::task::block_in_place(|| pacer.wait());
            }
            let rate = count as f64 / measured_since.elapsed().as_secs_f64();
            let mut result = tokio::task::spawn_blocking(move || peer.result()).await??;
            result["sent"] = json!(count);
            result["publish_rate_hz"] = json!(rate);
            let _ = session.close().await;
            Ok(result)
        }
    }
}

/// A raw zenoh session and publisher on `key`, configured as Mecha10's own (same zenoh
/// configuration, same congestion control), given time for the subscriber's declaration to
/// arrive.
async fn raw_publisher(
    config: &NetworkConfig,
    key: &'static str,
) -> Result<(zenoh::Session, zenoh::pubsub::Publisher<'static>)> {
    let session = zenoh::open(config.zenoh_config()?)
        .await
        .map_err(anyhow::Error::msg)?;
    let publisher = session
        .declare_publisher(key)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
        .map_err(anyhow::Error::msg)?;
    tokio::time::sleep(Duration::from_millis(500)).await;
    Ok((session, publisher))
}

/// A fresh buffer for raw zenoh: from the session's shared-memory pool when it has one, as
/// Mecha10's `Publisher::buffer` does, else the heap.
fn zenoh_buffer(session: &zenoh::Session, size: usize, t0: u64, fill: u8) -> zenoh::bytes::ZBytes {
    use zenoh::shm::{BlockOn, GarbageCollect};
    use zenoh::Wait;
    if let Some(provider) = session.get_shm_provider().into_option() {
        if let Ok(mut shm) = provider
            .alloc(size)
            .with_policy::<BlockOn<GarbageCollect>>()
            .wait()
        {
            stamp(&mut shm, t0, fill);
            return shm.into();
        }
    }
    let mut v = vec![0u8; size];
    stamp(&mut v, t0, fill);
    v.into()
}

async fn throughput_case(transport: Transport) -> Result<Value> {
    const MESSAGES: usize = 200_000;
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let peer = PeerProcess::spawn(&[
        "throughput".into(),
        transport.name().into(),
        endpoint.clone(),
        MESSAGES.to_string(),
    ])?;
    let config = network(None, Some(&endpoint));
    let started;
    match transport {
        Transport::Mecha10 | Transport::Mecha10TwoWorkers => {
            let bus = Bus::connect(&config).await?;
            let publisher = bus
                .publisher(&TopicPath::new("/bench/throughput")?, "bench")
                .await?;
            tokio::time::sleep(Duration::from_millis(500)).await;
            started = Instant::now();
            for i in 0..MESSAGES as u64 {
                publisher.publish_raw(i.to_le_bytes().to_vec()).await?;
            }
        }
        Transport::Zenoh => {
            let (_session, publisher) = raw_publisher(&config, "bench/throughput").await?;
            started = Instant::now();
            for i in 0..MESSAGES as u64 {
                publisher
                    .put(i.to_le_bytes().to_vec())
                    .await
                    .map_err(anyhow::Error::msg)?;
            }
        }
    }
    let sent_in = started.elapsed();
    let mut result = tokio::task::spawn_blocking(move || peer.result()).await??;
    result["sent"] = json!(MESSAGES);
    result["publish_msgs_per_s"] = json!(MESSAGES as f64 / sent_in.as_secs_f64());
    Ok(result)
}

/// 200 000 × 8 B, reliable on both sides, as fast as possible: what arrives, in order, and
/// how fast.
async fn reliable_throughput_case() -> Result<Value> {
    const MESSAGES: usize = 200_000;
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let peer = PeerProcess::spawn(&[
        "reliable".into(),
        "mecha10".into(),
        endpoint.clone(),
        MESSAGES.to_string(),
    ])?;
    let config = network(None, Some(&endpoint));
    let bus = Bus::connect(&config).await?;
    let publisher = bus
        .publisher_with(
            &TopicPath::new("/bench/reliable")?,
            "bench",
            mecha10_messaging::Qos::reliable(),
        )
        .await?;
    if !publisher.wait_for_audience(Duration::from_secs(10)).await {
        bail!("the reliable subscriber was not matched within 10 s");
    }
    let started = Instant::now();
    for i in 0..MESSAGES as u64 {
        publisher.publish_raw(i.to_le_bytes().to_vec()).await?;
    }
    let sent_in = started.elapsed();
    let mut result = tokio::task::spawn_blocking(move || peer.result()).await??;
    result["sent"] = json!(MESSAGES);
    result["publish_msgs_per_s"] = json!(MESSAGES as f64 / sent_in.as_secs_f64());
    Ok(result)
}

async fn peer_reliable(config: &NetworkConfig, count: usize) -> Result<Value> {
    let bus = Bus::connect(config).await?;
    let sub = bus
        .subscribe(
            TopicPath::new("/bench/reliable")?,
            mecha10_messaging::Qos::reliable().depth(1024),
        )
        .await?;
    ready();
    let (mut received, mut out_of_order, mut next) = (0usize, 0usize, 0u64);
    let mut first = None;
    let mut last = Instant::now();
    while received < count {
        let Ok(Some(e)) = tokio::time::timeout(Duration::from_secs(5), sub.recv()).await else {
            break;
        };
        first.get_or_insert_with(Instant::now);
        let bytes = e.payload.bytes();
        let seq = <[u8; 8]>::try_from(&bytes[..])
            .map(u64::from_le_bytes)
            .unwrap_or(u64::MAX);
        if seq != next {
            out_of_order += 1;
        }
        next = seq.wrapping_add(1);
        received += 1;
        last = Instant::now();
    }
    let secs = first.map(|f| (last - f).as_secs_f64()).unwrap_or(f64::NAN);
    Ok(json!({
        "received": received,
        "lost": count - received,
        "out_of_order": out_of_order,
        "dropped_by_queue": sub.dropped(),
        "msgs_per_s": received as f64 / secs,
    }))
}

async fn in_process_latency() -> Result<Value> {
    let bus = Bus::in_process();
    let topic = TopicPath::new("/bench/local")?;
    let sub = bus
        .subscribe(topic.clone(), QueueOptions::default())
        .await?;
    let publisher = bus.publisher(&topic, "bench").await?;
    let (tx, rx) = tokio::sync::oneshot::channel();
    let receiver = tokio::spawn(async move {
        let mut samples = Vec::new();
        while let Some(e) = sub.recv().await {
            let bytes = e.payload.bytes();
            let t0 = u64::from_le_bytes(bytes[..8].try_into().unwrap_or([0; 8]));
            if t0 == u64::MAX {
                break;
            }
            samples.push(wall_clock_ns().saturating_sub(t0));
        }
        let _ = tx.send(samples);
    });
    for _ in 0..20_000 {
        publisher
            .publish_raw(wall_clock_ns().to_le_bytes().to_vec())
            .await?;
        // Let the receiver take each message before the next, as a periodic sensor would.
        tokio::task::yield_now().await;
        tokio::time::sleep(Duration::from_micros(20)).await;
    }
    publisher
        .publish_raw(u64::MAX.to_le_bytes().to_vec())
        .await?;
    let samples = rx.await?;
    receiver.await?;
    Ok(summarize(samples))
}

/// Count, p50/p90/p99, mean, min and max of nanosecond samples, in microseconds.
pub(crate) fn summarize(mut ns: Vec<u64>) -> Value {
    if ns.is_empty() {
        return json!({"count": 0});
    }
    ns.sort_unstable();
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] as f64 / 1000.0;
    let mean = ns.iter().sum::<u64>() as f64 / ns.len() as f64 / 1000.0;
    json!({"count": ns.len(), "p50_us": at(0.5), "p90_us": at(0.9), "p99_us": at(0.99), "mean_us": mean, "min_us": at(0.0), "max_us": at(1.0)})
}

/// The subscriber process: `__pubsub-peer <latency|throughput> <transport> <endpoint> <count>`.
///
/// For iceoryx2 the endpoint is the run's service name, and the subscriber is this process's
/// main thread, with no tokio runtime.
pub fn peer_main(args: &[String]) -> Result<()> {
    let [kind, transport, endpoint, count] = args else {
        bail!(
            "usage: __pubsub-peer <latency|throughput|reliable|burst> <mecha10|mecha10_two_workers|zenoh|iceoryx2> <endpoint> <count>"
        );
    };
    crate::peer_process::exit_with_parent();
    let count: usize = count.parse()?;
    let result = if transport == "iceoryx2" {
        match kind.as_str() {
            "latency" => crate::iceoryx2_pubsub::peer(endpoint, count)?,
            "burst" => crate::pubsub_burst::iceoryx2_peer(endpoint, count)?,
            other => bail!("unknown iceoryx2 peer kind `{other}`"),
        }
    } else {
        let transport = Transport::parse(transport)?;
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let config = network(Some(endpoint), None);
        if transport == Transport::Mecha10 && kind == "latency" {
            peer_latency_current_thread(&rt, &config, count)?
        } else {
            rt.block_on(async {
                match kind.as_str() {
                    "latency" => peer_latency(transport, &config, count).await,
                    "throughput" => peer_throughput(transport, &config, count).await,
                    "reliable" => peer_reliable(&config, count).await,
                    "burst" => crate::pubsub_burst::mecha10_peer(&config, count).await,
                    other => bail!("unknown peer kind `{other}`"),
                }
            })?
        }
    };
    let mut out = std::io::stdout();
    writeln!(out, "{result}")?;
    out.flush()?;
    Ok(())
}

/// Mecha10's latency peer as a node process runs (`mecha10_runtime::node_process_main`): its
/// subscriber's `recv` on a current-thread runtime in this thread, the bus on `rt`. The
/// subscription's shared-memory doorbell is registered with the runtime whose `recv` first
/// waits, so this thread sleeps in its own event loop until rung.
fn peer_latency_current_thread(
    rt: &tokio::runtime::Runtime,
    config: &NetworkConfig,
    count: usize,
) -> Result<Value> {
    let (bus, sub) = rt.block_on(async {
        let bus = Bus::connect(config).await?;
        let sub = latency_subscription(&bus).await?;
        anyhow::Ok((bus, sub))
    })?;
    let node = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let result = node.block_on(receive_latency(&sub, count));
    drop(sub);
    rt.block_on(bus.close());
    Ok(result)
}

async fn latency_subscription(bus: &Bus) -> Result<Subscription> {
    let topic = TopicPath::new("/bench/latency")?;
    Ok(bus
        .subscribe(topic, QueueOptions { capacity: 4096 })
        .await?)
}

/// Says it is ready, then records up to `count` arrivals on `sub`, for at most 30 s.
async fn receive_latency(sub: &Subscription, count: usize) -> Value {
    ready();
    let deadline = Duration::from_secs(30);
    let mut arrivals = Arrivals::with_capacity(count);
    let started = Instant::now();
    while arrivals.len() < count && started.elapsed() < deadline {
        let Ok(Some(e)) = tokio::time::timeout(Duration::from_secs(5), sub.recv()).await else {
            break;
        };
        let now = wall_clock_ns();
        arrivals.record(&e.payload.bytes(), now);
    }
    let mut result = arrivals.summary();
    result["dropped_by_queue"] = json!(sub.dropped());
    result
}

async fn peer_latency(transport: Transport, config: &NetworkConfig, count: usize) -> Result<Value> {
    match transport {
        Transport::Mecha10 | Transport::Mecha10TwoWorkers => {
            let bus = Bus::connect(config).await?;
            let sub = latency_subscription(&bus).await?;
            Ok(receive_latency(&sub, count).await)
        }
        Transport::Zenoh => {
            let mut arrivals = Arrivals::with_capacity(count);
            // The callback passes on each frame's header (its first 16 bytes) and arrival time.
            let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<(Vec<u8>, u64)>();
            let session = zenoh::open(config.zenoh_config()?)
                .await
                .map_err(anyhow::Error::msg)?;
            let _sub = session
                .declare_subscriber("bench/latency")
                .callback(move |sample| {
                    let now = wall_clock_ns();
                    let bytes = sample.payload().to_bytes();
                    let header = bytes[..bytes.len().min(16)].to_vec();
                    let _ = tx.send((header, now));
                })
                .await
                .map_err(anyhow::Error::msg)?;
            ready();
            while arrivals.len() < count {
                match tokio::time::timeout(Duration::from_secs(5), rx.recv()).await {
                    Ok(Some((header, now))) => arrivals.record(&header, now),
                    _ => break,
                }
            }
            Ok(arrivals.summary())
        }
    }
}

async fn peer_throughput(
    transport: Transport,
    config: &NetworkConfig,
    count: usize,
) -> Result<Value> {
    let mut received = 0usize;
    let mut first = None;
    let mut last = Instant::now();
    match transport {
        Transport::Mecha10 | Transport::Mecha10TwoWorkers => {
            let bus = Bus::connect(config).await?;
            let sub = bus
                .subscribe(
                    TopicPath::new("/bench/throughput")?,
                    QueueOptions { capacity: 65536 },
                )
                .await?;
            ready();
            while received < count {
                let Ok(Some(_)) = tokio::time::timeout(Duration::from_secs(2), sub.recv()).await
                else {
                    break;
                };
                first.get_or_insert_with(Instant::now);
                received += 1;
                last = Instant::now();
            }
            let secs = first.map(|f| (last - f).as_secs_f64()).unwrap_or(f64::NAN);
            Ok(
                json!({"received": received, "msgs_per_s": received as f64 / secs, "dropped_by_queue": sub.dropped()}),
            )
        }
        Transport::Zenoh => {
            let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<()>();
            let session = zenoh::open(config.zenoh_config()?)
                .await
                .map_err(anyhow::Error::msg)?;
            let _sub = session
                .declare_subscriber("bench/throughput")
                .callback(move |_| {
                    let _ = tx.send(());
                })
                .await
                .map_err(anyhow::Error::msg)?;
            ready();
            while received < count {
                let Ok(Some(())) = tokio::time::timeout(Duration::from_secs(2), rx.recv()).await
                else {
                    break;
                };
                first.get_or_insert_with(Instant::now);
                received += 1;
                last = Instant::now();
            }
            let secs = first.map(|f| (last - f).as_secs_f64()).unwrap_or(f64::NAN);
            Ok(json!({"received": received, "msgs_per_s": received as f64 / secs}))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parts of a report the ratios and targets read, with round numbers.
    fn report(redis: Value) -> Value {
        let p50 = |us: f64| json!({"p50_us": us});
        json!({
            "one_way_latency": {
                "mecha10": {"8B": p50(40.0), "4KB": p50(50.0), "4MB": {"p50_us": 400.0, "minus_fill": p50(130.0)}},
                "zenoh": {"8B": p50(80.0), "4KB": p50(100.0), "4MB": p50(500.0)},
                "iceoryx2": {"8B": p50(20.0), "4KB": p50(25.0), "4MB": {"p50_us": 300.0, "minus_fill": p50(100.0)}},
            },
            "wake_floor_8B": {"blocking_thread": p50(15.0), "tokio_task_2_workers": p50(40.0)},
            "redis_streams": redis,
        })
    }

    #[test]
    fn targets_state_each_ratio_its_bound_and_whether_it_was_met() {
        let redis = json!({"consumer_blocking_thread_8B": {"p50_us": 50.0}, "consumer_tokio_task_8B": {"p50_us": 100.0}});
        let t = targets(&report(redis));
        let iceoryx2 = &t["mecha10_8B_p50_over_iceoryx2_8B_p50"];
        assert_eq!(iceoryx2["value"], 2.0);
        assert_eq!(iceoryx2["at_most"], 2.0);
        assert_eq!(iceoryx2["met"], true);
        let floor = &t["mecha10_8B_p50_over_blocked_floor_plus_10us"];
        assert_eq!(floor["value"], 1.6);
        assert_eq!(floor["met"], false);
        let redis = &t["redis_tokio_task_p50_over_mecha10_8B_p50"];
        assert_eq!(redis["value"], 2.5);
        assert_eq!(redis["at_least"], 2.0);
        assert_eq!(redis["met"], true);
        let large = &t["mecha10_4MB_added_minus_iceoryx2_4MB_added_us"];
        assert_eq!(large["value"], 30.0);
        assert_eq!(large["met"], false);
    }

    #[test]
    fn a_target_whose_peer_was_skipped_is_neither_met_nor_missed() {
        let t = targets(&report(json!(REDIS_SKIPPED)));
        let redis = &t["redis_tokio_task_p50_over_mecha10_8B_p50"];
        assert_eq!(redis["value"], Value::Null);
        assert_eq!(redis["met"], Value::Null);
    }

    #[test]
    fn ratios_compare_mecha10_with_both_peers() {
        let r = ratios(&report(Value::Null));
        assert_eq!(r["mecha10_over_zenoh_p50_8B"], 0.5);
        assert_eq!(r["mecha10_over_iceoryx2_p50_4KB"], 2.0);
    }
}
