//! `pubsub`: one-way latency and throughput between two processes, Mecha10's bus against raw
//! zenoh on the same payloads and the same zenoh configuration (and Redis Streams when a
//! `redis-server` is installed), plus in-process delivery.
//!
//! The subscriber is a child process (this binary, `__pubsub-peer`). Every measured message
//! carries, in its first 8 bytes, the publisher's wall-clock time taken *before* the buffer was
//! allocated and filled; the subscriber subtracts it from its own wall clock on arrival. Both
//! processes read the same kernel clock, so this is one-way latency, filling included.
//! Warm-up messages carry 0 and are not counted.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use mecha10_messaging::{wall_clock_ns, Bus, NetworkConfig, NetworkMode, QueueOptions, TopicPath};
use serde_json::{json, Value};

/// Payload sizes measured.
const SIZES: [usize; 3] = [8, 4096, 4 * 1024 * 1024];
const WARMUP: usize = 50;

fn messages_for(size: usize) -> (usize, Duration) {
    if size >= 1024 * 1024 {
        (200, Duration::from_millis(20))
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
    for transport in [Transport::Mecha10, Transport::Zenoh] {
        let mut per_size = serde_json::Map::new();
        for size in SIZES {
            let stats = rt.block_on(latency_case(transport, size))?;
            per_size.insert(size_name(size), stats);
        }
        latency.insert(transport.name().into(), Value::Object(per_size));
    }
    let mut throughput = serde_json::Map::new();
    for transport in [Transport::Mecha10, Transport::Zenoh] {
        throughput.insert(
            transport.name().into(),
            rt.block_on(throughput_case(transport))?,
        );
    }
    let redis = match crate::redis_streams::find_server() {
        Some(server) => rt.block_on(crate::redis_streams::latency(&server))?,
        None => json!("skipped: redis-server is not installed"),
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
    let p50 = |t: &str, s: usize| {
        latency[t][size_name(s)]["p50_us"]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    let ratios = json!({
        "mecha10_over_zenoh_p50_8B": p50("mecha10", 8) / p50("zenoh", 8),
        "mecha10_over_zenoh_p50_4KB": p50("mecha10", 4096) / p50("zenoh", 4096),
        "mecha10_4MB_p50_us": p50("mecha10", 4 * 1024 * 1024),
    });
    Ok(json!({
        "suite": "pubsub",
        "method": "two processes on one machine over zenoh (loopback TCP, shared memory on), one-way latency from the publisher's clock before filling to the subscriber's wall clock on arrival",
        "one_way_latency": latency,
        "throughput_8B": throughput,
        "redis_streams": redis,
        "in_process_8B": in_process,
        "in_process_method": "publish on an in-process bus to a subscriber task waiting in recv(); same_thread: a current-thread runtime (the receiver runs when the publisher yields), cross_thread: a 2-worker runtime (the receiver is woken on the other worker)",
        "ratios": ratios,
        "wake_floor_8B": wake_floor,
        "wake_floor_method": "one datagram over a Unix socket from a thread to a receiver that sleeps until it arrives, every 1 ms; the receiver is a plain thread blocked in recv, or a task on a 2-worker tokio runtime (as a node process runs) awaiting it: the least a wake-up across threads costs on this machine",
    }))
}

#[derive(Clone, Copy)]
enum WakeReceiver {
    Thread,
    Tokio,
}

/// One-way wake-up latency across threads through a Unix datagram socket: the floor under
/// any transport that wakes a sleeping subscriber.
fn wake_floor(receiver: WakeReceiver) -> Result<Value> {
    use std::os::unix::net::UnixDatagram;
    const SAMPLES: usize = 1000;
    let (tx, rx) = UnixDatagram::pair()?;
    let sender = std::thread::spawn(move || -> Result<()> {
        std::thread::sleep(Duration::from_millis(100));
        for _ in 0..SAMPLES + 20 {
            tx.send(&wall_clock_ns().to_le_bytes())?;
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    });
    let mut samples = Vec::with_capacity(SAMPLES + 20);
    let mut buf = [0u8; 8];
    match receiver {
        WakeReceiver::Thread => {
            while samples.len() < SAMPLES + 20 {
                rx.recv(&mut buf)?;
                samples.push(wall_clock_ns().saturating_sub(u64::from_le_bytes(buf)));
            }
        }
        WakeReceiver::Tokio => {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()?;
            samples = rt.block_on(async move {
                rx.set_nonblocking(true)?;
                let rx = tokio::net::UnixDatagram::from_std(rx)?;
                let mut samples = Vec::with_capacity(SAMPLES + 20);
                while samples.len() < SAMPLES + 20 {
                    rx.recv(&mut buf).await?;
                    samples.push(wall_clock_ns().saturating_sub(u64::from_le_bytes(buf)));
                }
                Ok::<_, anyhow::Error>(samples)
            })?;
        }
    }
    sender
        .join()
        .map_err(|_| anyhow::anyhow!("sender panicked"))??;
    Ok(summarize(samples.split_off(20)))
}

fn size_name(size: usize) -> String {
    match size {
        8 => "8B".into(),
        4096 => "4KB".into(),
        s if s == 4 * 1024 * 1024 => "4MB".into(),
        s => format!("{s}B"),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Transport {
    Mecha10,
    Zenoh,
}

impl Transport {
    fn name(self) -> &'static str {
        match self {
            Transport::Mecha10 => "mecha10",
            Transport::Zenoh => "zenoh",
        }
    }

    fn parse(s: &str) -> Result<Self> {
        match s {
            "mecha10" => Ok(Transport::Mecha10),
            "zenoh" => Ok(Transport::Zenoh),
            other => bail!("unknown transport `{other}`"),
        }
    }
}

fn free_port() -> Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

fn network(listen: Option<&str>, connect: Option<&str>) -> NetworkConfig {
    NetworkConfig {
        mode: NetworkMode::Peer,
        listen: listen.into_iter().map(String::from).collect(),
        connect: connect.into_iter().map(String::from).collect(),
        ..Default::default()
    }
}

/// Starts the subscriber process and waits for it to be subscribed.
fn spawn_peer(args: &[String]) -> Result<(Child, BufReader<std::process::ChildStdout>)> {
    let mut child = Command::new(std::env::current_exe()?)
        .arg("__pubsub-peer")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .context("starting the subscriber process")?;
    let mut out = BufReader::new(child.stdout.take().context("peer stdout")?);
    let mut line = String::new();
    out.read_line(&mut line)?;
    if line.trim() != "READY" {
        bail!("subscriber process said {line:?} instead of READY");
    }
    Ok((child, out))
}

fn read_result(mut child: Child, mut out: BufReader<std::process::ChildStdout>) -> Result<Value> {
    let mut line = String::new();
    out.read_line(&mut line)?;
    let _ = child.wait();
    serde_json::from_str(&line).with_context(|| format!("subscriber's result {line:?}"))
}

fn stamp(buf: &mut [u8], t0: u64, fill: u8) {
    // Touch every byte, as a producer writing a fresh frame would.
    buf.fill(fill);
    buf[..8].copy_from_slice(&t0.to_le_bytes());
}

async fn latency_case(transport: Transport, size: usize) -> Result<Value> {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let (count, interval) = messages_for(size);
    let (child, out) = spawn_peer(&[
        "latency".into(),
        transport.name().into(),
        endpoint.clone(),
        count.to_string(),
    ])?;
    let config = network(None, Some(&endpoint));
    match transport {
        Transport::Mecha10 => {
            let bus = Bus::connect(&config).await?;
            let publisher = bus
                .publisher(&TopicPath::new("/bench/latency")?, "bench")
                .await?;
            tokio::time::sleep(Duration::from_millis(500)).await;
            // The publisher's two steps of every measured message, timed apart.
            let (mut fills, mut publishes) = (Vec::new(), Vec::new());
            for i in 0..WARMUP + count {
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
                tokio::time::sleep(interval).await;
            }
            let mut result = tokio::task::spawn_blocking(move || read_result(child, out)).await??;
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
            Ok(result)
        }
        Transport::Zenoh => {
            let (session, publisher) = raw_publisher(&config, "bench/latency").await?;
            for i in 0..WARMUP + count {
                let t0 = if i < WARMUP { 0 } else { wall_clock_ns() };
                let payload = zenoh_buffer(&session, size, t0, i as u8);
                publisher.put(payload).await.map_err(anyhow::Error::msg)?;
                tokio::time::sleep(interval).await;
            }
            let result = tokio::task::spawn_blocking(move || read_result(child, out)).await??;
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
    let (child, out) = spawn_peer(&[
        "throughput".into(),
        transport.name().into(),
        endpoint.clone(),
        MESSAGES.to_string(),
    ])?;
    let config = network(None, Some(&endpoint));
    let started;
    match transport {
        Transport::Mecha10 => {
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
    let mut result = tokio::task::spawn_blocking(move || read_result(child, out)).await??;
    result["sent"] = json!(MESSAGES);
    result["publish_msgs_per_s"] = json!(MESSAGES as f64 / sent_in.as_secs_f64());
    Ok(result)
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

/// p50/p99/mean in microseconds.
pub(crate) fn summarize(mut ns: Vec<u64>) -> Value {
    if ns.is_empty() {
        return json!({"count": 0});
    }
    ns.sort_unstable();
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] as f64 / 1000.0;
    let mean = ns.iter().sum::<u64>() as f64 / ns.len() as f64 / 1000.0;
    json!({"count": ns.len(), "p50_us": at(0.5), "p99_us": at(0.99), "mean_us": mean, "min_us": at(0.0), "max_us": at(1.0)})
}

/// The subscriber process: `__pubsub-peer <latency|throughput> <transport> <endpoint> <count>`.
pub fn peer_main(args: &[String]) -> Result<()> {
    let [kind, transport, endpoint, count] = args else {
        bail!("usage: __pubsub-peer <latency|throughput> <mecha10|zenoh> <endpoint> <count>");
    };
    let transport = Transport::parse(transport)?;
    let count: usize = count.parse()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let result = rt.block_on(async {
        let config = network(Some(endpoint), None);
        match kind.as_str() {
            "latency" => peer_latency(transport, &config, count).await,
            "throughput" => peer_throughput(transport, &config, count).await,
            other => bail!("unknown peer kind `{other}`"),
        }
    })?;
    let mut out = std::io::stdout();
    writeln!(out, "{result}")?;
    out.flush()?;
    Ok(())
}

fn ready() {
    println!("READY");
    let _ = std::io::stdout().flush();
}

async fn peer_latency(transport: Transport, config: &NetworkConfig, count: usize) -> Result<Value> {
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<u64>();
    let deadline = Duration::from_secs(30);
    match transport {
        Transport::Mecha10 => {
            let bus = Bus::connect(config).await?;
            let sub = bus
                .subscribe(
                    TopicPath::new("/bench/latency")?,
                    QueueOptions { capacity: 4096 },
                )
                .await?;
            ready();
            let mut samples = Vec::with_capacity(count);
            let started = Instant::now();
            while samples.len() < count && started.elapsed() < deadline {
                let Ok(Some(e)) = tokio::time::timeout(Duration::from_secs(5), sub.recv()).await
                else {
                    break;
                };
                let now = wall_clock_ns();
                let bytes = e.payload.bytes();
                let t0 = u64::from_le_bytes(bytes[..8].try_into()?);
                if t0 != 0 {
                    samples.push(now.saturating_sub(t0));
                }
            }
            let mut result = summarize(samples);
            result["dropped_by_queue"] = json!(sub.dropped());
            Ok(result)
        }
        Transport::Zenoh => {
            let session = zenoh::open(config.zenoh_config()?)
                .await
                .map_err(anyhow::Error::msg)?;
            let _sub = session
                .declare_subscriber("bench/latency")
                .callback(move |sample| {
                    let now = wall_clock_ns();
                    let bytes = sample.payload().to_bytes();
                    let t0 = bytes
                        .get(..8)
                        .and_then(|b| b.try_into().ok())
                        .map(u64::from_le_bytes)
                        .unwrap_or(0);
                    if t0 != 0 {
                        let _ = tx.send(now.saturating_sub(t0));
                    }
                })
                .await
                .map_err(anyhow::Error::msg)?;
            ready();
            let mut samples = Vec::with_capacity(count);
            while samples.len() < count {
                match tokio::time::timeout(Duration::from_secs(5), rx.recv()).await {
                    Ok(Some(ns)) => samples.push(ns),
                    _ => break,
                }
            }
            Ok(summarize(samples))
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
        Transport::Mecha10 => {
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
