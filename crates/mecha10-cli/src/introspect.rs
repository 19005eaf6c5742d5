//! Looking at a running robot: `mecha10 topics list | echo | hz | pub`, `mecha10 nodes list`
//! and `mecha10 status`.
//!
//! They find the bus through the project's running session (`.mecha10/session.json`, which
//! `mecha10 dev` and `mecha10 run` keep), else through `--connect` or the `connect` endpoints
//! of `mecha10.json` (a robot elsewhere), and join it as a zenoh client without shared
//! memory: every message reaches them through zenoh, which costs the publishers one copy
//! while a tool listens and nothing after.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use clap::{Args, Subcommand};
use mecha10_core::bounded::{Hz, Interval};
use mecha10_core::messages::Image;
use mecha10_messaging::{
    Bus, Direction, Encoding, Envelope, Presence, QueueOptions, TopicPath, TopicPattern,
};
use serde_json::{json, Value};

use crate::session::{self, Found, Session};

/// The name the tools publish and subscribe under.
pub(crate) const TOOL: &str = "mecha10-cli";

/// Where to find the bus.
#[derive(Debug, Args)]
pub(crate) struct BusArgs {
    /// A zenoh endpoint to join instead of this project's running session, e.g.
    /// `tcp/192.168.1.20:7447` (a robot that listens there).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Option<String>,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    project: Option<PathBuf>,
}

/// `mecha10 topics ...`.
#[derive(Debug, Subcommand)]
pub(crate) enum TopicsCommand {
    /// Every topic on the bus: rate, publishers and subscribers, and their QoS.
    List {
        /// Seconds to count messages for the rates, 0.001 to 604800.
        #[arg(long, value_name = "SECONDS", default_value = "2")]
        window: Interval,
        /// One JSON document instead of a table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        bus: BusArgs,
    },
    /// Print the messages of a topic (or a pattern such as `/sensors/*`) as they arrive.
    Echo {
        /// The topic or pattern.
        topic: String,
        /// Stop after this many messages.
        #[arg(long, short = 'n')]
        count: Option<u64>,
        /// One JSON object per message, with its topic, publisher, sequence number and time.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        bus: BusArgs,
    },
    /// Measure a topic's rate, printed every second: average, min and max period, std dev.
    Hz {
        /// The topic.
        topic: String,
        /// Stop after this many seconds, 0.001 to 604800 (default: until Ctrl-C).
        #[arg(long = "for", value_name = "SECONDS")]
        run_for: Option<Interval>,
        /// The most recent messages the figures are over.
        #[arg(long, default_value_t = 1000)]
        window: usize,
        #[command(flatten)]
        bus: BusArgs,
    },
    /// Publish a JSON message on a topic: once, or `--rate` times a second.
    Pub {
        /// The topic.
        topic: String,
        /// The message, as JSON (`'{"linear": 0.2, "angular": 0}'`, `'"text"'`).
        message: String,
        /// Publish this many times a second until Ctrl-C (or `--count`), 0.001 to 1000.
        #[arg(long)]
        rate: Option<Hz>,
        /// Stop after this many messages (default 1 without `--rate`).
        #[arg(long, short = 'n')]
        count: Option<u64>,
        #[command(flatten)]
        bus: BusArgs,
    },
}

/// `mecha10 nodes ...`.
#[derive(Debug, Subcommand)]
pub(crate) enum NodesCommand {
    /// The nodes of the running session, with their state, pid, restarts and last error;
    /// on a robot reached with `--connect`, the nodes its bus announces.
    List {
        /// One JSON document instead of a table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        bus: BusArgs,
    },
}

/// `mecha10 status`.
#[derive(Debug, Args)]
pub(crate) struct StatusArgs {
    /// The session file as it is, in JSON.
    #[arg(long)]
    json: bool,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    project: Option<PathBuf>,
}

pub(crate) fn run_topics(command: TopicsCommand) -> anyhow::Result<()> {
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(async move {
        match command {
            TopicsCommand::List { window, json, bus } => list(&bus, window.duration(), json).await,
            TopicsCommand::Echo {
                topic,
                count,
                json,
                bus,
            } => echo(&bus, &topic, count, json).await,
            TopicsCommand::Hz {
                topic,
                run_for,
                window,
                bus,
            } => hz(&bus, &topic, run_for.map(Interval::duration), window.max(2)).await,
            TopicsCommand::Pub {
                topic,
                message,
                rate,
                count,
                bus,
            } => publish(&bus, &topic, &message, rate, count).await,
        }
    })
}

pub(crate) fn run_nodes(command: NodesCommand) -> anyhow::Result<()> {
    let NodesCommand::List { json, bus } = command;
    let project = crate::project::load_project(bus.project.clone())?;
    if bus.connect.is_none() {
        if let Found::Live(session) = session::read(&project.root)? {
            let blocked = blocked_counts(&bus);
            return print_nodes(&session, &blocked, json);
        }
    }
    // No session here: what the bus says.
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(async move {
        let (bus_handle, _) = join(&bus).await?;
        let presence = bus_handle.presence(Duration::from_secs(2)).await?;
        bus_handle.close().await;
        let mut nodes: BTreeMap<String, (BTreeSet<String>, BTreeSet<String>)> = BTreeMap::new();
        for p in presence {
            let Some(node) = p.node.filter(|n| n != TOOL) else {
                continue;
            };
            let entry = nodes.entry(node).or_default();
            match p.direction {
                Direction::Publishes => entry.0.insert(p.topic),
                Direction::Subscribes => entry.1.insert(p.topic),
            };
        }
        if json {
            let list: Vec<Value> = nodes
                .iter()
                .map(|(n, (p, s))| json!({"node": n, "publishes": p, "subscribes": s}))
                .collect();
            println!("{}", serde_json::to_string_pretty(&list)?);
            return Ok(());
        }
        if nodes.is_empty() {
            println!("no node announces itself on the bus");
        }
        for (node, (publishes, subscribes)) in &nodes {
            println!("{node}");
            println!("  publishes:  {}", join_or_none(publishes));
            println!("  subscribes: {}", join_or_none(subscribes));
        }
        Ok(())
    })
}

pub(crate) fn run_status(args: StatusArgs) -> anyhow::Result<()> {
    let project = crate::project::load_project(args.project)?;
    let session = session::live(&project.root, "start one with `mecha10 dev`")?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&session)?);
        return Ok(());
    }
    let running = session
        .nodes
        .values()
        .filter(|n| n.state == "running")
        .count();
    let restarts: u32 = session.nodes.values().map(|n| n.restarts).sum();
    println!(
        "mecha10 {} (pid {}): mode `{}`, environment {}, up {}",
        session.command,
        session.pid,
        session.mode,
        session.environment,
        uptime(session.started_unix_ms)
    );
    println!(
        "bus router: {}",
        session.router.as_deref().unwrap_or("not up yet")
    );
    println!(
        "nodes: {running} of {} running, {restarts} restart(s)",
        session.nodes.len()
    );
    for (name, node) in &session.nodes {
        if node.state != "running" {
            println!(
                "  {name}: {}{}",
                node.state,
                node.last_error
                    .as_deref()
                    .map(|e| format!(" ({e})"))
                    .unwrap_or_default()
            );
        }
    }
    Ok(())
}

/// What the watchdogs of the session's nodes counted: each node's blocks of its thread and
/// the longest (ms), by name; empty when the bus cannot be asked.
fn blocked_counts(bus: &BusArgs) -> HashMap<String, (u64, u64)> {
    let Ok(runtime) = tokio::runtime::Runtime::new() else {
        return HashMap::new();
    };
    runtime.block_on(async {
        let Ok((handle, _)) = join(bus).await else {
            return HashMap::new();
        };
        let answers = crate::traffic::query(&handle, crate::traffic::QUERY_TIMEOUT).await;
        handle.close().await;
        answers
            .into_iter()
            .map(|t| (t.node, (t.blocked, t.blocked_longest_ms)))
            .collect()
    })
}

fn print_nodes(
    session: &Session,
    blocked: &HashMap<String, (u64, u64)>,
    json: bool,
) -> anyhow::Result<()> {
    let blocks = |name: &str| crate::traffic::for_node(blocked, name).copied();
    if json {
        let mut nodes = serde_json::to_value(&session.nodes)?;
        if let Value::Object(map) = &mut nodes {
            for (name, node) in map.iter_mut() {
                if let (Some((count, longest)), Value::Object(node)) = (blocks(name), node) {
                    node.insert("blocked".into(), json!(count));
                    node.insert("blocked_longest_ms".into(), json!(longest));
                }
            }
        }
        println!("{}", serde_json::to_string_pretty(&nodes)?);
        return Ok(());
    }
    let width = session
        .nodes
        .keys()
        .map(String::len)
        .max()
        .unwrap_or(4)
        .max(4);
    println!(
        "{:<width$}  {:<13}  {:>7}  {:>8}  {:>7}  LAST ERROR",
        "NODE", "STATE", "PID", "RESTARTS", "BLOCKED"
    );
    for (name, node) in &session.nodes {
        // `3 (412ms)`: blocked 3 times, the longest 412 ms; `-` when it did not answer.
        let blocked = match blocks(name) {
            Some((0, _)) => "0".to_owned(),
            Some((count, longest)) => format!("{count} ({longest}ms)"),
            None => "-".to_owned(),
        };
        println!(
            "{name:<width$}  {:<13}  {:>7}  {:>8}  {:>7}  {}",
            node.state,
            node.pid.map_or("-".to_owned(), |p| p.to_string()),
            node.restarts,
            blocked,
            node.last_error.as_deref().unwrap_or("-")
        );
    }
    Ok(())
}

/// Joins the bus the arguments name; says how it found it.
pub(crate) async fn join(args: &BusArgs) -> anyhow::Result<(Bus, String)> {
    let project = crate::project::load_project(args.project.clone())?;
    let (endpoints, how) = match &args.connect {
        Some(endpoint) => {
            mecha10_messaging::check_endpoint(endpoint).map_err(anyhow::Error::msg)?;
            (vec![endpoint.clone()], format!("--connect {endpoint}"))
        }
        None => match session::read(&project.root)? {
            Found::Live(Session {
                router: Some(router),
                command,
                pid,
                ..
            }) => (
                vec![router.clone()],
                format!("`mecha10 {command}` (pid {pid}) at {router}"),
            ),
            found => {
                let connect = project.config.network.connect.clone();
                if connect.is_empty() {
                    let why = match found {
                        Found::Stale(s) => format!(
                            "{} was left by `mecha10 {}` (pid {}), which is gone",
                            session::SESSION_FILE,
                            s.command,
                            s.pid
                        ),
                        Found::Live(_) => "the session's bus router is not up yet".to_owned(),
                        Found::None => "no `mecha10 dev` or `mecha10 run` runs here".to_owned(),
                    };
                    anyhow::bail!(
                        "no bus to join in {}: {why}\n  = hint: start `mecha10 dev`, or join a robot with `--connect tcp/<address>:7447` (or `network.connect` in mecha10.json)",
                        project.root.display()
                    );
                }
                let how = format!("network.connect {}", connect.join(", "));
                (connect, how)
            }
        },
    };
    let bus = session::join_as_tool(&project.config.network, endpoints)
        .await
        .with_context(|| format!("cannot join the bus of {how}"))?;
    Ok((bus, how))
}

/// A presence's QoS as `topics list` names it: (`reliable`|`best_effort`,
/// `transient_local`|`volatile`).
fn qos_of(p: &Presence) -> (&'static str, &'static str) {
    (
        match p.reliability {
            mecha10_messaging::Reliability::Reliable => "reliable",
            _ => "best_effort",
        },
        match p.durability {
            mecha10_messaging::Durability::TransientLocal => "transient_local",
            _ => "volatile",
        },
    )
}

/// `node`, or `node [reliable, transient_local]` when its QoS is not the default.
fn endpoint_label(entry: &Value) -> String {
    let node = entry["node"].as_str().unwrap_or_default();
    let marks: Vec<&str> = [
        entry["reliability"]
            .as_str()
            .filter(|r| *r != "best_effort"),
        entry["durability"].as_str().filter(|d| *d != "volatile"),
    ]
    .into_iter()
    .flatten()
    .collect();
    if marks.is_empty() {
        node.to_owned()
    } else {
        format!("{node} [{}]", marks.join(", "))
    }
}

fn pattern(text: &str) -> anyhow::Result<TopicPattern> {
    TopicPattern::new(text).map_err(|e| anyhow::anyhow!("{e}"))
}

async fn list(args: &BusArgs, window: Duration, json: bool) -> anyhow::Result<()> {
    let (bus, _) = join(args).await?;
    let all = bus
        .subscribe_as(pattern("/**")?, QueueOptions { capacity: 1 << 16 }, TOOL)
        .await?;
    let mut counts: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    let deadline = tokio::time::Instant::now() + window;
    while let Ok(Some(envelope)) = tokio::time::timeout_at(deadline, all.recv()).await {
        let entry = counts
            .entry(envelope.topic.as_str().to_owned())
            .or_default();
        entry.0 += 1;
        entry.1 += envelope.payload.len() as u64;
    }
    let presence: Vec<Presence> = bus
        .presence(Duration::from_secs(2))
        .await?
        .into_iter()
        .filter(|p| p.node.as_deref() != Some(TOOL))
        .collect();
    drop(all);
    bus.close().await;

    let mut topics: BTreeSet<String> = counts.keys().cloned().collect();
    for p in &presence {
        // A wildcard subscription is not a topic of its own.
        if p.direction == Direction::Publishes || !p.topic.contains('*') {
            topics.insert(p.topic.clone());
        }
    }
    let rows: Vec<Value> = topics
        .iter()
        .map(|topic| {
            let (messages, bytes) = counts.get(topic).copied().unwrap_or_default();
            let path = TopicPath::new(topic).ok();
            // Each endpoint: its name (with a wildcard's pattern), and its QoS.
            let by = |direction: Direction| -> Vec<(String, &Presence)> {
                let mut found: Vec<(String, &Presence)> = presence
                    .iter()
                    .filter(|p| p.direction == direction)
                    .filter(|p| match &path {
                        Some(path) if direction == Direction::Subscribes => {
                            TopicPattern::new(&p.topic).is_ok_and(|pat| pat.matches(path))
                        }
                        _ => &p.topic == topic,
                    })
                    .map(|p| {
                        let node = p.node.clone().unwrap_or_else(|| "(unnamed)".into());
                        if p.topic.contains('*') {
                            (format!("{node} ({})", p.topic), p)
                        } else {
                            (node, p)
                        }
                    })
                    .collect();
                found.sort_by(|a, b| (&a.0, a.1.reliability, a.1.durability).cmp(&(&b.0, b.1.reliability, b.1.durability)));
                found.dedup_by(|a, b| a.0 == b.0 && qos_of(a.1) == qos_of(b.1));
                found
            };
            let names = |found: &[(String, &Presence)]| -> Vec<String> {
                let mut names: Vec<String> = found.iter().map(|(n, _)| n.clone()).collect();
                names.dedup();
                names
            };
            let qos = |found: &[(String, &Presence)]| -> Vec<Value> {
                found
                    .iter()
                    .map(|(name, p)| {
                        let (reliability, durability) = qos_of(p);
                        json!({ "node": name, "reliability": reliability, "durability": durability })
                    })
                    .collect()
            };
            let (publishers, subscribers) = (by(Direction::Publishes), by(Direction::Subscribes));
            json!({
                "topic": topic,
                "rate_hz": messages as f64 / window.as_secs_f64(),
                "messages": messages,
                "bytes": bytes,
                "publishers": names(&publishers),
                "subscribers": names(&subscribers),
                "publisher_qos": qos(&publishers),
                "subscriber_qos": qos(&subscribers),
            })
        })
        .collect();
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    if rows.is_empty() {
        println!("no topics on the bus");
        return Ok(());
    }
    let width = topics.iter().map(String::len).max().unwrap_or(5).max(5);
    println!(
        "{:<width$}  {:>9}  PUBLISHERS -> SUBSCRIBERS",
        "TOPIC", "RATE"
    );
    for row in &rows {
        // A name with the QoS it differs from the default by: `motor [reliable]`.
        let names = |key: &str| -> String {
            let list: Vec<String> = row[key]
                .as_array()
                .map(|a| a.iter().map(endpoint_label).collect())
                .unwrap_or_default();
            if list.is_empty() {
                "-".into()
            } else {
                list.join(", ")
            }
        };
        println!(
            "{:<width$}  {:>6.1} Hz  {} -> {}",
            row["topic"].as_str().unwrap_or_default(),
            row["rate_hz"].as_f64().unwrap_or_default(),
            names("publisher_qos"),
            names("subscriber_qos")
        );
    }
    if rows.iter().any(|row| {
        ["publisher_qos", "subscriber_qos"].iter().any(|key| {
            row[key]
                .as_array()
                .is_some_and(|a| a.iter().any(|e| endpoint_label(e).contains('[')))
        })
    }) {
        println!("[...]: the endpoint's QoS where it is not best_effort, volatile (see docs/architecture/CONFIGURATION.md)");
    }
    Ok(())
}

/// One message as `echo` shows it: JSON as it is, raw bytes summarised.
fn shown(envelope: &Envelope) -> Value {
    let bytes = envelope.payload.bytes();
    match envelope.encoding {
        Encoding::Json => serde_json::from_slice(&bytes)
            .unwrap_or_else(|_| json!({ "invalid_json_bytes": bytes.len() })),
        _ => match Image::from_bytes(&bytes) {
            Ok(image) => json!({
                "raw_bytes": bytes.len(),
                "image": { "width": image.width, "height": image.height, "encoding": image.encoding.name() },
            }),
            Err(_) => json!({ "raw_bytes": bytes.len() }),
        },
    }
}

async fn echo(args: &BusArgs, topic: &str, count: Option<u64>, json: bool) -> anyhow::Result<()> {
    let (bus, how) = join(args).await?;
    let sub = bus
        .subscribe_as(pattern(topic)?, QueueOptions { capacity: 4096 }, TOOL)
        .await?;
    eprintln!("mecha10: echoing {topic} from {how} (Ctrl-C to stop)");
    let mut interrupt = interrupts()?;
    let mut out = std::io::stdout().lock();
    let mut seen = 0u64;
    while count.is_none_or(|n| seen < n) {
        let envelope = tokio::select! {
            e = sub.recv() => match e { Some(e) => e, None => break },
            _ = interrupt.recv() => break,
        };
        seen += 1;
        let data = shown(&envelope);
        let line = if json {
            json!({
                "topic": envelope.topic.as_str(),
                "seq": envelope.seq,
                "publisher": &*envelope.publisher,
                "timestamp_ns": envelope.timestamp_ns,
                "data": data,
            })
            .to_string()
        } else {
            format!("{}: {data}", envelope.topic)
        };
        if writeln!(out, "{line}").is_err() {
            break; // a closed pipe (`| head`)
        }
    }
    drop(sub);
    bus.close().await;
    Ok(())
}

/// Periods between arrivals, over the last `window` of them.
fn rate_line(arrivals: &std::collections::VecDeque<Instant>) -> Option<String> {
    if arrivals.len() < 2 {
        return None;
    }
    let periods: Vec<f64> = arrivals
        .iter()
        .zip(arrivals.iter().skip(1))
        .map(|(a, b)| (*b - *a).as_secs_f64())
        .collect();
    let n = periods.len() as f64;
    let mean = periods.iter().sum::<f64>() / n;
    let variance = periods.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / n;
    let min = periods.iter().copied().fold(f64::INFINITY, f64::min);
    let max = periods.iter().copied().fold(0.0, f64::max);
    Some(format!(
        "average rate: {:.3} Hz  min {min:.4} s  max {max:.4} s  std dev {:.5} s  window {}",
        if mean > 0.0 { 1.0 / mean } else { 0.0 },
        variance.sqrt(),
        arrivals.len()
    ))
}

/// SIGINT (Ctrl-C), listened for from now on. A `tokio::signal::ctrl_c()` made afresh on each
/// turn of a loop would miss one that comes while the loop body runs (`topics echo` missed
/// 3 of 30 that way).
pub(crate) fn interrupts() -> anyhow::Result<tokio::signal::unix::Signal> {
    tokio::signal::unix::signal(tokio::signal::unix::SignalKind::interrupt())
        .context("cannot listen for Ctrl-C")
}

/// Resolves at `end`, or never without one: the stop of a tool that runs until Ctrl-C or,
/// with a duration, until then.
pub(crate) async fn until(end: Option<tokio::time::Instant>) {
    match end {
        Some(end) => tokio::time::sleep_until(end).await,
        None => std::future::pending().await,
    }
}

async fn hz(
    args: &BusArgs,
    topic: &str,
    run_for: Option<Duration>,
    window: usize,
) -> anyhow::Result<()> {
    let (bus, how) = join(args).await?;
    let path = TopicPath::new(topic).map_err(|e| anyhow::anyhow!("{e}"))?;
    let sub = bus
        .subscribe_as(path, QueueOptions { capacity: 4096 }, TOOL)
        .await?;
    eprintln!("mecha10: measuring {topic} from {how} (Ctrl-C to stop)");
    let end = run_for.map(|d| tokio::time::Instant::now() + d);
    let mut arrivals = std::collections::VecDeque::with_capacity(window);
    let mut interrupt = interrupts()?;
    let mut tick = tokio::time::interval(Duration::from_secs(1));
    tick.tick().await;
    loop {
        let stop = until(end);
        tokio::select! {
            e = sub.recv() => {
                if e.is_none() { break }
                if arrivals.len() == window { arrivals.pop_front(); }
                arrivals.push_back(Instant::now());
            }
            _ = tick.tick() => match (rate_line(&arrivals), arrivals.len()) {
                (Some(line), _) => println!("{line}"),
                (None, 0) => println!("no messages on {topic} yet"),
                (None, _) => println!("1 message on {topic} so far; a rate needs two"),
            },
            _ = stop => break,
            _ = interrupt.recv() => break,
        }
    }
    if let Some(line) = rate_line(&arrivals) {
        println!("{line}");
    }
    drop(sub);
    bus.close().await;
    Ok(())
}

async fn publish(
    args: &BusArgs,
    topic: &str,
    message: &str,
    rate: Option<Hz>,
    count: Option<u64>,
) -> anyhow::Result<()> {
    let path = TopicPath::new(topic).map_err(|e| anyhow::anyhow!("{e}"))?;
    let value: Value = serde_json::from_str(message).map_err(|e| {
        anyhow::anyhow!("the message is not JSON: {e}\n  = hint: quote it for the shell, e.g. '{{\"linear\": 0.2}}' or '\"text\"'")
    })?;
    let (bus, how) = join(args).await?;
    // With the topic's default QoS, as a node publishing it would have (reliable on
    // `/behavior/control`, `/teleop/estop`, `/ai/command` and status topics).
    let publisher = bus
        .publisher_with(&path, TOOL, mecha10_core::default_qos(&path))
        .await?;
    if !publisher.wait_for_audience(Duration::from_secs(3)).await {
        eprintln!("mecha10: nobody subscribes to {topic} on {how}; publishing anyway");
    }
    let count = count.unwrap_or(if rate.is_some() { u64::MAX } else { 1 });
    let mut every = rate.map(|r| tokio::time::interval(r.period()));
    let mut interrupt = interrupts()?;
    let mut sent = 0u64;
    while sent < count {
        if let Some(every) = every.as_mut() {
            tokio::select! {
                _ = every.tick() => {}
                _ = interrupt.recv() => break,
            }
        }
        publisher.publish_json(&value).await?;
        sent += 1;
    }
    eprintln!("mecha10: published {sent} message(s) on {topic}");
    // zenoh sends from its own queue: give the last message time to leave before the
    // session closes.
    tokio::time::sleep(Duration::from_millis(200)).await;
    drop(publisher);
    bus.close().await;
    Ok(())
}

fn join_or_none(set: &BTreeSet<String>) -> String {
    if set.is_empty() {
        "-".into()
    } else {
        set.iter().cloned().collect::<Vec<_>>().join(", ")
    }
}

fn uptime(started_unix_ms: u64) -> String {
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64);
    let secs = now.saturating_sub(started_unix_ms) / 1000;
    match secs {
        0..=59 => format!("{secs}s"),
        60..=3599 => format!("{}m {}s", secs / 60, secs % 60),
        _ => format!("{}h {}m", secs / 3600, (secs % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_come_from_the_periods_between_arrivals() {
        let start = Instant::now();
        let arrivals: std::collections::VecDeque<Instant> = (0..11)
            .map(|i| start + Duration::from_millis(100 * i))
            .collect();
        let line = rate_line(&arrivals).unwrap();
        assert!(
            line.starts_with("average rate: 10.000 Hz  min 0.1000 s  max 0.1000 s"),
            "{line}"
        );
        assert!(line.ends_with("window 11"), "{line}");
        assert_eq!(rate_line(&arrivals.iter().take(1).copied().collect()), None);
    }

    #[test]
    fn raw_frames_are_summarised_not_dumped() {
        let image = Image {
            width: 2,
            height: 1,
            timestamp_ns: 0,
            encoding: mecha10_core::messages::ImageEncoding::Rgb8,
            data: vec![0; 6],
        };
        let envelope = Envelope {
            topic: TopicPath::new("/camera/rgb").unwrap(),
            publisher: "camera".into(),
            timestamp_ns: 0,
            seq: 0,
            encoding: Encoding::Raw,
            payload: image.to_bytes().into(),
        };
        assert_eq!(
            shown(&envelope),
            json!({"raw_bytes": 30, "image": {"width": 2, "height": 1, "encoding": "rgb8"}})
        );
    }
}
