//! `mecha10-bench record`: what recording costs (issue 21).
//!
//! - `writer_8b`: 200 000 messages of 8 B written into an MCAP file by the recorder's own
//!   writer (`mecha10_cli::record::bench::write_messages`: the channel bookkeeping, the
//!   shape, the drop count, zstd chunks), against the same messages written with the `mcap`
//!   crate directly (one channel, the same chunking and compression), alternately, five runs
//!   each. Target: ours at most 1.2× the direct write's time.
//! - `session`: a recorder process (`__record`, the recorder's own code joined to the bus as
//!   `mecha10 record --all --connect` joins it) records a robot's typical sensors for 10 s:
//!   a 320×240 camera at 30 Hz (raw RGB frames), a 360-ray lidar at 10 Hz and odometry at
//!   50 Hz, published by this process. Its CPU time over the window, from `/proc`, as a share
//!   of one core. Target: under 15 %.
//! - `bus_8b_latency`: the pubsub suite's 8 B latency between two processes (`mecha10`
//!   transport, 2 000 messages at 2 kHz), without and with a recorder process joined to the
//!   subscriber's endpoint recording every topic, alternately, three runs each. Target: the
//!   p50 with it at most 1.1× the p50 without.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use mecha10_core::messages::{Image, LaserScan, Odometry};
use mecha10_messaging::{Bus, Encoding, TopicPath};
use serde_json::{json, Value};

use crate::peer_process::{ready, PeerProcess};
use crate::pubsub::{free_port, network};

const WRITER_MESSAGES: u64 = 200_000;
const WRITER_RUNS: usize = 5;
const SESSION_SECS: u64 = 10;

/// Runs the suite and returns its JSON.
pub fn run() -> Result<Value> {
    let dir = tempfile::tempdir()?;
    let writer = writer_case(dir.path())?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    let session = rt.block_on(session_case(dir.path()))?;
    let latency = rt.block_on(latency_beside_recorder(dir.path()))?;
    let ratio = writer["ratio_median"].as_f64().unwrap_or(f64::NAN);
    let p50_ratio = latency["p50_ratio"].as_f64().unwrap_or(f64::NAN);
    let cpu = session["recorder_cpu_percent_of_one_core"]
        .as_f64()
        .unwrap_or(f64::NAN);
    Ok(json!({
        "writer_8b": writer,
        "session": session,
        "bus_8b_latency": latency,
        "targets": {
            "writer_at_most_1_2x_mcap": ratio <= 1.2,
            "session_under_15_percent_of_a_core": cpu < 15.0,
            "p50_with_recorder_at_most_1_1x": p50_ratio <= 1.1,
        },
    }))
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn writer_case(dir: &Path) -> Result<Value> {
    let payload = [7u8; 8];
    let (mut ours, mut direct) = (Vec::new(), Vec::new());
    for run in 0..WRITER_RUNS {
        let ours_file = dir.join(format!("ours-{run}.mcap"));
        let direct_file = dir.join(format!("direct-{run}.mcap"));
        let t = mecha10_cli::record::bench::write_messages(
            &ours_file,
            "/bench/record",
            Encoding::Raw,
            &payload,
            WRITER_MESSAGES,
        )?;
        ours.push(t.as_nanos() as f64 / WRITER_MESSAGES as f64);
        let t = write_direct(&direct_file, &payload, WRITER_MESSAGES)?;
        direct.push(t.as_nanos() as f64 / WRITER_MESSAGES as f64);
        let _ = std::fs::remove_file(ours_file);
        let _ = std::fs::remove_file(direct_file);
    }
    let ratios: Vec<f64> = ours.iter().zip(&direct).map(|(o, d)| o / d).collect();
    Ok(json!({
        "messages": WRITER_MESSAGES,
        "ours_ns_per_message": ours,
        "mcap_direct_ns_per_message": direct,
        "ours_median_ns": median(ours.clone()),
        "mcap_direct_median_ns": median(direct.clone()),
        "ratio_median": median(ratios),
    }))
}

/// The same messages with the `mcap` crate alone: one channel without a schema, zstd chunks
/// of the default size, written as the recorder writes (no seeking, a buffered file).
fn write_direct(path: &Path, payload: &[u8], count: u64) -> Result<Duration> {
    let started = Instant::now();
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut writer = mcap::WriteOptions::new()
        .profile("mecha10")
        .compression(Some(mcap::Compression::Zstd))
        .disable_seeking(true)
        .create(file)?;
    let channel = writer.add_channel(
        0,
        "/bench/record",
        "mecha10.raw",
        &std::collections::BTreeMap::new(),
    )?;
    for seq in 0..count {
        let time = 1_000_000_000 + seq * 1000;
        writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: seq as u32,
                log_time: time,
                publish_time: time,
            },
            payload,
        )?;
    }
    writer.finish()?;
    let mut file = writer.into_inner();
    std::io::Write::flush(&mut file)?;
    Ok(started.elapsed())
}

async fn latency_beside_recorder(dir: &Path) -> Result<Value> {
    use crate::pubsub::{latency_case, Transport};
    let p50 = |v: &Value| v["p50_us"].as_f64().unwrap_or(f64::NAN);
    let (mut without, mut with, mut recorded) = (Vec::new(), Vec::new(), Vec::new());
    for run in 0..3 {
        without.push(p50(&latency_case(Transport::Mecha10, 8, None).await?));
        let file = dir.join(format!("latency-{run}.mcap"));
        let result = latency_case(Transport::Mecha10, 8, Some(&file)).await?;
        with.push(p50(&result));
        recorded.push(result["recorder"]["messages"].clone());
        let _ = std::fs::remove_file(file);
    }
    let (a, b) = (median(without.clone()), median(with.clone()));
    Ok(json!({
        "p50_us_without": without,
        "p50_us_with_recorder": with,
        "recorder_recorded": recorded,
        "p50_median_without_us": a,
        "p50_median_with_us": b,
        "p50_ratio": b / a,
    }))
}

/// The process's user and system CPU time so far, from `/proc/<pid>/stat`.
fn cpu_time(pid: u32) -> Result<Duration> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // The fields after the command name, which is in parentheses and may hold spaces.
    let rest = stat
        .rsplit_once(')')
        .map(|(_, rest)| rest)
        .context("a /proc stat line")?;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = fields[11].parse::<u64>()? + fields[12].parse::<u64>()?;
    // SAFETY: sysconf only reads a system constant.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as u64;
    Ok(Duration::from_nanos(ticks * 1_000_000_000 / hz))
}

async fn session_case(dir: &Path) -> Result<Value> {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let bus = Bus::connect(&network(Some(&endpoint), None)).await?;
    let file = dir.join("session.mcap");
    let recorder = PeerProcess::spawn_as(
        "__record",
        &[
            endpoint.clone(),
            file.display().to_string(),
            (SESSION_SECS + 3).to_string(),
        ],
    )?;
    // Time for its subscription to reach the publishers.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let camera = bus
        .publisher(&TopicPath::new("/camera/rgb")?, "camera")
        .await?;
    let lidar = bus.publisher(&TopicPath::new("/scan")?, "lidar").await?;
    let odom = bus.publisher(&TopicPath::new("/odom")?, "odom").await?;
    let frame = Image::new(320, 240);
    let scan = LaserScan {
        timestamp: 0.0,
        angle_min: -std::f64::consts::PI,
        angle_max: std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 360.0,
        range_min: 0.1,
        range_max: 12.0,
        ranges: (0..360).map(|i| 1.0 + (i % 50) as f32 * 0.1).collect(),
    };
    let started = Instant::now();
    let cpu_before = cpu_time(recorder.id())?;
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    let mut published = 0u64;
    let mut n = 0u64;
    while started.elapsed() < Duration::from_secs(SESSION_SECS) {
        tick.tick().await;
        let t = started.elapsed().as_secs_f64();
        // 100 Hz ticks: odometry every 2nd, the camera every 3rd (33.3 Hz, near 30), the
        // lidar every 10th.
        if n % 2 == 0 {
            let o = Odometry {
                timestamp: t,
                x: t.cos(),
                y: t.sin(),
                theta: t,
                linear_vel: 0.3,
                angular_vel: 0.1,
            };
            odom.publish_json(&o).await?;
            published += 1;
        }
        if n % 3 == 0 {
            let mut image = frame.clone();
            image.timestamp_ns = (t * 1e9) as u64;
            camera.publish_raw(image.to_bytes()).await?;
            published += 1;
        }
        if n % 10 == 0 {
            let mut s = scan.clone();
            s.timestamp = t;
            lidar.publish_json(&s).await?;
            published += 1;
        }
        n += 1;
    }
    let window = started.elapsed();
    let cpu = cpu_time(recorder.id())?.saturating_sub(cpu_before);
    let result = tokio::task::spawn_blocking(move || recorder.result()).await??;
    bus.close().await;
    let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
    Ok(json!({
        "window_secs": window.as_secs_f64(),
        "published": published,
        "recorded": result["messages"],
        "missed": result["drops"],
        "file_bytes": size,
        "recorder_cpu_secs": cpu.as_secs_f64(),
        "recorder_cpu_percent_of_one_core": 100.0 * cpu.as_secs_f64() / window.as_secs_f64(),
    }))
}

/// The recorder process: `__record <endpoint> <file> <seconds>`; prints `READY` once it has
/// joined, then the messages it recorded and missed as JSON when the time is up.
pub fn recorder_main(args: &[String]) -> Result<()> {
    let [endpoint, file, secs] = args else {
        anyhow::bail!("usage: __record <endpoint> <file> <seconds>");
    };
    let secs: u64 = secs.parse()?;
    crate::peer_process::exit_with_parent();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    ready();
    let (messages, drops) = rt.block_on(mecha10_cli::record::bench::record_endpoint(
        endpoint,
        Path::new(file),
        Duration::from_secs(secs),
    ))?;
    println!("{}", json!({"messages": messages, "drops": drops}));
    Ok(())
}
