//! `mecha10 replay`: a recording's payloads back onto the bus, byte for byte, at their
//! recorded times. A message in one of Foxglove's shapes gives back the payload it was made
//! from (`shape::payload`); the `/tf` written beside `/odom` is not replayed. `--remap`
//! publishes a recorded topic on another.
//!
//! Message k goes out at `t0 + (t_k - t_first) / rate`, every deadline computed from the one
//! start instant `t0`, so sleeps that wake late never add up.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Args;
use mecha10_messaging::{Payload, Publisher, TopicPath};

use super::format::{ChannelKey, Recorded};
use super::reader::{self, RecordedMessage};
use super::shape::{self, Unwrap};
use crate::introspect::{self, BusArgs};
use crate::report::UsageError;

/// The name replayed messages are published under: a replay does not impersonate the
/// recorded node, whose name stays in the file's channel metadata.
const REPLAYER: &str = "mecha10-replay";

/// How often a long wait for the next message checks for Ctrl-C.
const STOP_CHECK: Duration = Duration::from_millis(100);

/// `mecha10 replay`.
#[derive(Debug, Args)]
pub(crate) struct ReplayArgs {
    /// The MCAP file, as `mecha10 record` writes it.
    file: PathBuf,
    /// Speed: 2 replays twice as fast, 0.5 at half speed (0.001 to 1000).
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Start again from the beginning at the end, until Ctrl-C.
    #[arg(long = "loop")]
    repeat: bool,
    /// Skip the recording's first SECONDS.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    start: f64,
    /// Replay only these topics (default: all), by their recorded names.
    #[arg(long, value_name = "TOPIC", num_args = 1..)]
    topics: Vec<String>,
    /// Publish the recorded topic FROM on TO instead, e.g. `/chatter:=/chatter2` (ROS 2's
    /// syntax); repeat for several.
    #[arg(long, value_name = "FROM:=TO")]
    remap: Vec<String>,
    /// Also publish the recorded time on `/clock`, HZ times per recorded second (default
    /// 100), from the first message to the last: nodes of a `mecha10 dev --clock bus` session
    /// live by it, so a behavior executor replays in step at any `--rate`.
    #[arg(long, value_name = "HZ", num_args = 0..=1, default_missing_value = "100", conflicts_with = "repeat")]
    clock: Option<f64>,
    #[command(flatten)]
    bus: BusArgs,
}

pub(crate) fn run_replay(args: ReplayArgs) -> anyhow::Result<()> {
    if !(0.001..=1000.0).contains(&args.rate) {
        anyhow::bail!("--rate {} is out of range: 0.001 to 1000", args.rate);
    }
    if !(args.start >= 0.0 && args.start.is_finite()) {
        anyhow::bail!("--start {} must be 0 or more seconds", args.start);
    }
    if let Some(hz) = args.clock {
        if !(0.1..=10_000.0).contains(&hz) {
            anyhow::bail!("--clock {hz} is out of range: 0.1 to 10000 Hz");
        }
    }
    let remaps = parse_remaps(&args.remap)?;
    let Loaded {
        mut keys,
        mut messages,
        span,
    } = load(&args.file, &args.topics, &remaps)?;
    let (first, last) = span;
    let skip = (args.start * 1e9) as u64;
    messages.retain(|m| m.log_time - first >= skip);
    if let Some(hz) = args.clock {
        add_clock(&mut keys, &mut messages, first + skip, last, hz);
    }
    if messages.is_empty() {
        anyhow::bail!("{}: nothing to replay", args.file.display());
    }
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    replay(&runtime, &args, &keys, &messages)
}

/// A recording's replayable messages: the channels by id, with their keys (remapped), and
/// the messages that give back a payload, in time order.
pub(super) struct Loaded {
    pub(super) keys: HashMap<u16, ChannelKey>,
    pub(super) messages: Vec<RecordedMessage>,
    /// The time of the file's first and last message, of every topic (those left out too),
    /// ns since the UNIX epoch.
    pub(super) span: (u64, u64),
}

/// Reads `file`'s messages on `topics` (all when empty) as a replay publishes them: each
/// payload as it was published (`shape::payload`), `remaps` applied to the topics. Damage and
/// messages that give no payload are warned of; the valid prefix is kept.
pub(super) fn load(
    file: &Path,
    topics: &[String],
    remaps: &HashMap<String, String>,
) -> anyhow::Result<Loaded> {
    let bytes = std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
    let scan = reader::scan(&bytes);
    if let Some(damage) = &scan.damage {
        // The valid prefix still replays.
        eprintln!(
            "mecha10: warning: {}",
            super::damage_error(file, damage, scan.messages.len())
        );
    }
    let times = scan.messages.iter().map(|m| m.log_time);
    let span = (times.clone().min().unwrap_or(0), times.max().unwrap_or(0));
    let mut keys: HashMap<u16, ChannelKey> = HashMap::new();
    let mut unwraps = HashMap::new();
    for (id, channel) in &scan.channels {
        match ChannelKey::decode(channel) {
            Ok(Recorded::Replay { mut key, unwrap })
                if topics.is_empty() || topics.contains(&key.topic) =>
            {
                if let Some(to) = remaps.get(&key.topic) {
                    key.topic = to.clone();
                }
                keys.insert(*id, key);
                unwraps.insert(*id, unwrap);
            }
            Ok(_) => {}
            Err(e) => eprintln!("mecha10: warning: skipping {e}"),
        }
    }
    for from in remaps.keys() {
        let recorded = scan.channels.values().any(|c| &c.topic == from);
        if !recorded {
            eprintln!(
                "mecha10: warning: --remap {from}:=...: {} has no topic {from}",
                file.display()
            );
        }
    }
    // The payloads, got back before the first is published, so that the pacing does not
    // wait on decoding; per topic, the messages that give none and why the first did not.
    let mut unreadable: BTreeMap<&str, (u64, String)> = BTreeMap::new();
    let mut messages: Vec<RecordedMessage> = Vec::with_capacity(scan.messages.len());
    for mut m in scan.messages {
        let Some(unwrap) = unwraps.get(&m.channel_id) else {
            continue;
        };
        if *unwrap != Unwrap::Verbatim {
            match shape::payload(*unwrap, &m.data) {
                Ok(payload) => m.data = payload.into_owned(),
                Err(why) => {
                    let topic = keys[&m.channel_id].topic.as_str();
                    unreadable.entry(topic).or_insert((0, why)).0 += 1;
                    continue;
                }
            }
        }
        messages.push(m);
    }
    for (topic, (count, why)) in &unreadable {
        eprintln!(
            "mecha10: warning: {}: skipping {count} message(s) on {topic} that give no payload: {why}",
            file.display()
        );
    }
    // Arrival order across publishers is not quite publish order.
    messages.sort_by_key(|m| m.log_time);
    Ok(Loaded {
        keys,
        messages,
        span,
    })
}

/// The channel id the `--clock` messages are given: one past any the file can hold is not
/// possible in a `u16`, so the highest, which `mecha10 record` never reaches.
const CLOCK_CHANNEL: u16 = u16::MAX;

/// `--clock HZ`: a `/clock` message (`ClockTime`) every `1 / hz` recorded seconds from
/// `from` to `to`, both included, merged into `messages` in time order (a clock message
/// before the recorded messages of its instant, so that nodes see the time before what
/// happened at it).
fn add_clock(
    keys: &mut HashMap<u16, ChannelKey>,
    messages: &mut Vec<RecordedMessage>,
    from: u64,
    to: u64,
    hz: f64,
) {
    keys.insert(
        CLOCK_CHANNEL,
        ChannelKey {
            topic: mecha10_core::messages::topics::CLOCK.to_owned(),
            publisher: REPLAYER.to_owned(),
            encoding: mecha10_messaging::Encoding::Json,
        },
    );
    let step = (1e9 / hz).round().max(1.0) as u64;
    let mut ticks = Vec::new();
    let mut at = from;
    loop {
        let time = at.min(to);
        let data = serde_json::to_vec(&mecha10_core::messages::ClockTime { time_ns: time })
            .unwrap_or_default();
        ticks.push(RecordedMessage {
            channel_id: CLOCK_CHANNEL,
            log_time: time,
            publish_time: time,
            sequence: 0,
            data,
        });
        if time >= to {
            break;
        }
        at += step;
    }
    ticks.append(messages);
    // Stable: at one instant the clock's message, put first, stays first.
    ticks.sort_by_key(|m| m.log_time);
    *messages = ticks;
}

/// `--remap FROM:=TO`s: recorded topic → the topic it is published on. A remap that is not
/// two topic paths around `:=`, or a FROM given twice, is a usage error that names it.
fn parse_remaps(remaps: &[String]) -> anyhow::Result<HashMap<String, String>> {
    let mut map = HashMap::new();
    for remap in remaps {
        let bad = |why: String| {
            anyhow::Error::from(UsageError(format!(
                "--remap `{remap}`: {why}\n  = hint: --remap FROM:=TO, e.g. --remap /chatter:=/chatter2"
            )))
        };
        let Some((from, to)) = remap.split_once(":=") else {
            return Err(bad(
                "no `:=` between the recorded topic and the new one".into()
            ));
        };
        for topic in [from, to] {
            TopicPath::new(topic).map_err(|e| bad(format!("`{topic}` is not a topic: {e}")))?;
        }
        if map.insert(from.to_owned(), to.to_owned()).is_some() {
            return Err(bad(format!("{from} is remapped twice")));
        }
    }
    Ok(map)
}

/// Replays on this thread, which sleeps to each deadline with the OS's timer (tens of
/// microseconds late, where tokio's 1 ms ticks and a busy worker can be milliseconds late),
/// and hands each message to the runtime to publish.
fn replay(
    runtime: &tokio::runtime::Runtime,
    args: &ReplayArgs,
    keys: &HashMap<u16, ChannelKey>,
    messages: &[RecordedMessage],
) -> anyhow::Result<()> {
    let (bus, how) = runtime.block_on(introspect::join(&args.bus))?;
    let mut publishers: HashMap<u16, (Arc<Publisher>, mecha10_messaging::Encoding)> =
        HashMap::new();
    let mut by_topic: HashMap<String, Arc<Publisher>> = HashMap::new();
    for (id, key) in keys {
        if !messages.iter().any(|m| m.channel_id == *id) {
            continue;
        }
        let publisher = match by_topic.get(&key.topic) {
            Some(p) => p.clone(),
            None => {
                let path = TopicPath::new(&key.topic).map_err(|e| anyhow::anyhow!("{e}"))?;
                let p = Arc::new(runtime.block_on(bus.publisher_with(
                    &path,
                    REPLAYER,
                    mecha10_core::default_qos(&path),
                ))?);
                by_topic.insert(key.topic.clone(), p.clone());
                p
            }
        };
        publishers.insert(*id, (publisher, key.encoding));
    }
    // Right after a publisher is declared the network may not know its subscribers yet.
    runtime.block_on(async {
        let deadline = tokio::time::Instant::now() + Duration::from_secs(3);
        for publisher in by_topic.values() {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            publisher.wait_for_audience(left).await;
        }
    });
    let stop = Arc::new(AtomicBool::new(false));
    let stopper = stop.clone();
    runtime.spawn(async move {
        if tokio::signal::ctrl_c().await.is_ok() {
            stopper.store(true, Ordering::Relaxed);
        }
    });
    eprintln!(
        "mecha10: replaying {} message(s) on {} topic(s) into {how} (Ctrl-C to stop)",
        messages.len(),
        by_topic.len()
    );
    let first = messages[0].log_time;
    let span = messages[messages.len() - 1].log_time - first;
    let pass_length = Duration::from_secs_f64(span as f64 / 1e9 / args.rate);
    let t0 = Instant::now();
    let mut sent = 0u64;
    let mut late = Lateness::default();
    let mut pacer = Pacer::new();
    let mut pass = 0u32;
    'passes: loop {
        let pass_start = t0 + pass_length * pass;
        for m in messages {
            let at =
                pass_start + Duration::from_secs_f64((m.log_time - first) as f64 / 1e9 / args.rate);
            if !pacer.wait_until(at, &stop) {
                break 'passes;
            }
            let woke = Instant::now();
            late.add(woke.saturating_duration_since(at));
            let (publisher, encoding) = &publishers[&m.channel_id];
            runtime.block_on(publisher.publish(*encoding, Payload::from(m.data.clone())))?;
            late.publishing = late.publishing.max(woke.elapsed());
            sent += 1;
        }
        pass += 1;
        if !args.repeat {
            break;
        }
    }
    eprintln!(
        "mecha10: replayed {sent} message(s); late by at most {:.3} ms, {:.3} ms on average; a publication took at most {:.3} ms",
        late.max.as_secs_f64() * 1e3,
        late.mean().as_secs_f64() * 1e3,
        late.publishing.as_secs_f64() * 1e3
    );
    runtime.block_on(async {
        // zenoh sends from its own queue: give the last message time to leave before the
        // session closes.
        tokio::time::sleep(Duration::from_millis(200)).await;
        drop(publishers);
        drop(by_topic);
        bus.close().await;
    });
    Ok(())
}

/// Waits for deadlines: asleep until shortly before one, then spinning. How shortly is
/// learnt: a busy machine wakes sleepers a millisecond or more late (up to a scheduler tick,
/// 4 ms at 250 Hz), so the margin follows the worst recent oversleep, and is never under
/// [`Pacer::MIN_MARGIN`]. The spinning is what precision costs: at most the margin per
/// message. It cannot help when the scheduler holds the thread back at the deadline itself,
/// which on a busy machine (or a VM whose host takes its vCPU) happens to a message now and
/// then.
struct Pacer {
    margin: Duration,
}

impl Pacer {
    const MIN_MARGIN: Duration = Duration::from_micros(200);
    const MAX_MARGIN: Duration = Duration::from_millis(10);

    fn new() -> Self {
        Self {
            margin: Duration::from_millis(2),
        }
    }

    /// Waits until `at`; false when Ctrl-C was pressed.
    fn wait_until(&mut self, at: Instant, stop: &AtomicBool) -> bool {
        loop {
            if stop.load(Ordering::Relaxed) {
                return false;
            }
            let now = Instant::now();
            let left = at.saturating_duration_since(now);
            if left.is_zero() {
                return true;
            }
            if left <= self.margin {
                std::hint::spin_loop();
                continue;
            }
            let nap = (left - self.margin).min(STOP_CHECK);
            std::thread::sleep(nap);
            let overslept = Instant::now().saturating_duration_since(now + nap);
            // Up at once to a new worst, down slowly as wakeups stay prompt.
            self.margin = (self.margin.mul_f64(0.99))
                .max(overslept + Self::MIN_MARGIN)
                .clamp(Self::MIN_MARGIN, Self::MAX_MARGIN);
        }
    }
}

/// How late messages went out.
#[derive(Debug, Default)]
struct Lateness {
    max: Duration,
    /// The longest a publication took.
    publishing: Duration,
    total: Duration,
    count: u32,
}

impl Lateness {
    fn add(&mut self, late: Duration) {
        self.max = self.max.max(late);
        self.total += late;
        self.count += 1;
    }

    fn mean(&self) -> Duration {
        self.total.checked_div(self.count).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recorded(channel_id: u16, log_time: u64) -> RecordedMessage {
        RecordedMessage {
            channel_id,
            log_time,
            publish_time: log_time,
            sequence: 0,
            data: Vec::new(),
        }
    }

    #[test]
    fn the_clock_ticks_from_the_start_to_the_end_before_what_happened_at_each_instant() {
        let mut keys = HashMap::new();
        let mut messages = vec![recorded(1, 1_000), recorded(1, 21_000), recorded(1, 25_500)];
        // 100 kHz from 1 µs to 25.5 µs: every 10 µs, and the end itself.
        add_clock(&mut keys, &mut messages, 1_000, 25_500, 100_000.0);
        assert_eq!(keys[&CLOCK_CHANNEL].topic, "/clock");
        let order: Vec<(u16, u64)> = messages
            .iter()
            .map(|m| (m.channel_id, m.log_time))
            .collect();
        assert_eq!(
            order,
            [
                (CLOCK_CHANNEL, 1_000),
                (1, 1_000),
                (CLOCK_CHANNEL, 11_000),
                (CLOCK_CHANNEL, 21_000),
                (1, 21_000),
                (CLOCK_CHANNEL, 25_500),
                (1, 25_500),
            ]
        );
        let times: Vec<u64> = messages
            .iter()
            .filter(|m| m.channel_id == CLOCK_CHANNEL)
            .map(|m| {
                serde_json::from_slice::<mecha10_core::messages::ClockTime>(&m.data)
                    .expect("a ClockTime")
                    .time_ns
            })
            .collect();
        assert_eq!(times, [1_000, 11_000, 21_000, 25_500]);
    }

    fn remaps(args: &[&str]) -> Result<HashMap<String, String>, String> {
        let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
        parse_remaps(&args).map_err(|e| {
            assert!(
                e.downcast_ref::<UsageError>().is_some(),
                "{e}: a usage error"
            );
            e.to_string()
        })
    }

    #[test]
    fn a_remap_is_from_colon_equals_to() {
        let map = remaps(&["/chatter:=/chatter2", "/odom:=/replayed/odom"]).unwrap();
        assert_eq!(map["/chatter"], "/chatter2");
        assert_eq!(map["/odom"], "/replayed/odom");
    }

    #[test]
    fn a_bad_remap_is_a_usage_error_that_names_it() {
        let e = remaps(&["/chatter=/chatter2"]).unwrap_err();
        assert!(
            e.starts_with("--remap `/chatter=/chatter2`: no `:=`"),
            "{e}"
        );
        let e = remaps(&["chatter:=/chatter2"]).unwrap_err();
        assert!(
            e.starts_with("--remap `chatter:=/chatter2`: `chatter` is not a topic"),
            "{e}"
        );
        let e = remaps(&["/chatter:="]).unwrap_err();
        assert!(e.contains("`` is not a topic"), "{e}");
        let e = remaps(&["/a:=/b", "/a:=/c"]).unwrap_err();
        assert!(e.contains("/a is remapped twice"), "{e}");
    }
}
