//! `pubsub`'s burst case: 10 000 messages sent from one process to another as fast as the
//! publisher can, over each same-machine transport, 8 B and 4 KB; what arrives, in what
//! order, and how fast (issue 12, item 0).
//!
//! Both transports get a subscriber queue of 64, dropping its oldest message when full:
//! Mecha10's default (`QueueOptions::default()`, best effort, so the messages go over its
//! shared-memory ring), and for iceoryx2 `subscriber_max_buffer_size(64)` with its default
//! safe overflow, which also replaces the oldest sample. Every message carries its sequence
//! number in its first 8 bytes; a 4 KB one is filled in full as a producer would.

use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use iceoryx2::prelude::*;
use mecha10_messaging::{Bus, NetworkConfig, QueueOptions, TopicPath};
use serde_json::{json, Value};

use crate::iceoryx2_pubsub::Domain;
use crate::peer_process::{ready, PeerProcess};
use crate::pubsub::{free_port, network};

/// Messages per burst.
pub(crate) const BURST: usize = 10_000;
/// Payload sizes of a burst.
const SIZES: [(usize, &str); 2] = [(8, "8B"), (4096, "4KB")];
/// The subscriber's queue, for both transports: Mecha10's default.
const QUEUE: usize = 64;
/// How long a subscriber waits for a burst to begin.
const FIRST_WAIT: Duration = Duration::from_secs(15);
/// How long a subscriber waits after a message before it takes the burst as over.
const IDLE_END: Duration = Duration::from_secs(1);
const TOPIC: &str = "/bench/burst";

/// What `burst_method` says in the report.
pub(crate) const METHOD: &str = "10000 messages per size, published from this process as fast as the publisher can (no pacing) to a subscriber in a second process, which stops 1 s after its last arrival. Both subscribers have a queue of 64 that replaces its oldest message when full: Mecha10's default best-effort QueueOptions (its ring, sent_over_shared_memory says how many went that way), iceoryx2's subscriber_max_buffer_size(64) with its default safe overflow, history 0, one notify per sample, the subscriber a thread blocked in Listener::timed_wait draining receive(). received counts distinct sequence numbers, lost = sent - received, out_of_order the arrivals below the highest sequence already seen; msgs_per_s_received is received over the subscriber's span from first to last arrival; burst_ms is the publisher's time from its first publish to its last";

/// Runs both transports' bursts at every size: `{"8B": {"mecha10": .., "iceoryx2": ..}, ..}`.
pub(crate) fn run(rt: &tokio::runtime::Runtime) -> Result<Value> {
    let mut per_size = serde_json::Map::new();
    for (size, name) in SIZES {
        let mecha10 = rt.block_on(mecha10_burst(size))?;
        let iceoryx2 = iceoryx2_burst(size)?;
        per_size.insert(
            name.into(),
            json!({"mecha10": mecha10, "iceoryx2": iceoryx2}),
        );
    }
    Ok(Value::Object(per_size))
}

/// The sequence numbers of one burst as a subscriber saw them.
pub(crate) struct BurstTally {
    seen: Vec<bool>,
    received: usize,
    duplicates: usize,
    out_of_order: usize,
    unexpected: usize,
    highest: Option<u64>,
    first: Option<Instant>,
    last: Option<Instant>,
}

impl BurstTally {
    /// A tally of a burst of `sent` messages numbered 0 to `sent - 1`.
    pub(crate) fn new(sent: usize) -> Self {
        Self {
            seen: vec![false; sent],
            received: 0,
            duplicates: 0,
            out_of_order: 0,
            unexpected: 0,
            highest: None,
            first: None,
            last: None,
        }
    }

    /// Counts one arrival, at `at`, of the message whose payload starts `payload`.
    pub(crate) fn record(&mut self, payload: &[u8], at: Instant) {
        self.first.get_or_insert(at);
        self.last = Some(at);
        let Some(seq) = payload
            .get(..8)
            .and_then(|b| <[u8; 8]>::try_from(b).ok())
            .map(u64::from_le_bytes)
        else {
            self.unexpected += 1;
            return;
        };
        let Some(seen) = usize::try_from(seq).ok().and_then(|i| self.seen.get_mut(i)) else {
            self.unexpected += 1;
            return;
        };
        if *seen {
            self.duplicates += 1;
            return;
        }
        *seen = true;
        self.received += 1;
        if self.highest.is_some_and(|h| seq < h) {
            self.out_of_order += 1;
        }
        self.highest = Some(self.highest.map_or(seq, |h| h.max(seq)));
    }

    /// Whether every message has arrived.
    pub(crate) fn complete(&self) -> bool {
        self.received == self.seen.len()
    }

    /// Whether anything has arrived yet.
    pub(crate) fn started(&self) -> bool {
        self.first.is_some()
    }

    /// Received, lost, out of order, duplicates, and the rate over the arrivals' span.
    pub(crate) fn summary(&self) -> Value {
        let span = match (self.first, self.last) {
            (Some(first), Some(last)) => (last - first).as_secs_f64(),
            _ => 0.0,
        };
        let rate = if span > 0.0 {
            json!(self.received as f64 / span)
        } else {
            Value::Null
        };
        json!({
            "received": self.received,
            "lost": self.seen.len() - self.received,
            "out_of_order": self.out_of_order,
            "duplicates": self.duplicates,
            "unexpected": self.unexpected,
            "receive_span_ms": span * 1e3,
            "msgs_per_s_received": rate,
        })
    }
}

/// How long a subscriber still waits for the next message of a burst.
fn wait_budget(tally: &BurstTally) -> Duration {
    if tally.started() {
        IDLE_END
    } else {
        FIRST_WAIT
    }
}

/// A payload of `size` bytes, filled, whose first 8 bytes are `seq`.
fn write_message(buf: &mut [u8], seq: u64) {
    buf.fill(seq as u8);
    if let Some(head) = buf.get_mut(..8) {
        head.copy_from_slice(&seq.to_le_bytes());
    }
}

async fn mecha10_burst(size: usize) -> Result<Value> {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port()?);
    let peer = PeerProcess::spawn(&[
        "burst".into(),
        "mecha10".into(),
        endpoint.clone(),
        BURST.to_string(),
    ])?;
    let bus = Bus::connect(&network(None, Some(&endpoint))).await?;
    let publisher = bus.publisher(&TopicPath::new(TOPIC)?, "bench").await?;
    if !publisher.wait_for_audience(Duration::from_secs(10)).await {
        bail!("the burst subscriber was not matched within 10 s");
    }
    // As the throughput case: time for the subscriber to attach to the publisher's ring.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let started = Instant::now();
    for seq in 0..BURST as u64 {
        let mut buf = publisher.buffer(size);
        write_message(&mut buf, seq);
        publisher.publish_buffer(buf).await?;
    }
    let burst = started.elapsed();
    let stats = publisher.stats();
    let mut result = tokio::task::spawn_blocking(move || peer.result()).await??;
    result["sent"] = json!(BURST);
    result["burst_ms"] = json!(burst.as_secs_f64() * 1e3);
    result["publish_msgs_per_s"] = json!(BURST as f64 / burst.as_secs_f64());
    result["sent_over_shared_memory"] = json!(stats.shared_memory);
    result["sent_over_network"] = json!(stats.network);
    result["subscriber_queue"] = json!(QUEUE);
    bus.close().await;
    Ok(result)
}

/// The subscriber process of Mecha10's burst: `__pubsub-peer burst mecha10 <endpoint> <count>`.
pub(crate) async fn mecha10_peer(config: &NetworkConfig, count: usize) -> Result<Value> {
    let bus = Bus::connect(config).await?;
    let sub = bus
        .subscribe(TopicPath::new(TOPIC)?, QueueOptions { capacity: QUEUE })
        .await?;
    ready();
    let mut tally = BurstTally::new(count);
    while !tally.complete() {
        let Ok(Some(e)) = tokio::time::timeout(wait_budget(&tally), sub.recv()).await else {
            break;
        };
        tally.record(&e.payload.bytes(), Instant::now());
    }
    let mut result = tally.summary();
    result["dropped_by_queue"] = json!(sub.dropped());
    bus.close().await;
    Ok(result)
}

fn iceoryx2_burst(size: usize) -> Result<Value> {
    let domain = Domain::for_tagged_case("burst", size);
    let config = domain.config()?;
    let node = domain.node(&config)?;
    let measured = iceoryx2_publish_burst(&domain, &node, size);
    let left = domain.remove(node)?;
    let mut result = measured?;
    result["dev_shm_files_left_by_iceoryx2"] = json!(left.len());
    Ok(result)
}

fn iceoryx2_publish_burst(
    domain: &Domain,
    node: &Node<ipc::Service>,
    size: usize,
) -> Result<Value> {
    let services = crate::iceoryx2_pubsub::create_services(node, QUEUE)?;
    let peer = PeerProcess::spawn(&[
        "burst".into(),
        "iceoryx2".into(),
        domain.name().into(),
        BURST.to_string(),
    ])?;
    let (publisher, notifier) = crate::iceoryx2_pubsub::sender(&services, size)?;
    let started = Instant::now();
    for seq in 0..BURST as u64 {
        let loaned = publisher
            .loan_slice_uninit(size)
            .context("loaning an iceoryx2 sample")?;
        let mut sample = loaned.write_from_fn(|_| seq as u8);
        write_message(sample.payload_mut(), seq);
        sample.send().context("sending an iceoryx2 sample")?;
        notifier
            .notify()
            .context("notifying the iceoryx2 listener")?;
    }
    let burst = started.elapsed();
    let mut result = peer.result()?;
    result["sent"] = json!(BURST);
    result["burst_ms"] = json!(burst.as_secs_f64() * 1e3);
    result["publish_msgs_per_s"] = json!(BURST as f64 / burst.as_secs_f64());
    result["subscriber_queue"] = json!(QUEUE);
    Ok(result)
}

/// The subscriber process of iceoryx2's burst: `__pubsub-peer burst iceoryx2 <domain> <count>`.
pub(crate) fn iceoryx2_peer(endpoint: &str, count: usize) -> Result<Value> {
    let domain = Domain::parse(endpoint)?;
    let node = domain.node(&domain.config()?)?;
    let services = crate::iceoryx2_pubsub::open_services(&node)?;
    let (subscriber, listener) = crate::iceoryx2_pubsub::receiver(&services)?;
    ready();
    let mut tally = BurstTally::new(count);
    let mut last = Instant::now();
    while !tally.complete() && last.elapsed() < wait_budget(&tally) {
        listener
            .timed_wait(|_| {}, wait_budget(&tally))
            .context("waiting in the iceoryx2 listener")?;
        while let Some(sample) = subscriber.receive().context("iceoryx2 receive")? {
            last = Instant::now();
            tally.record(sample.payload(), last);
        }
    }
    Ok(tally.summary())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(seq: u64) -> Vec<u8> {
        let mut buf = vec![0u8; 16];
        write_message(&mut buf, seq);
        buf
    }

    #[test]
    fn a_whole_burst_in_order_has_nothing_lost_and_its_rate() {
        let mut tally = BurstTally::new(3);
        let t0 = Instant::now();
        for seq in 0..3 {
            tally.record(&message(seq), t0 + Duration::from_millis(seq * 500));
        }
        assert!(tally.complete());
        let s = tally.summary();
        assert_eq!(s["received"], 3);
        assert_eq!(s["lost"], 0);
        assert_eq!(s["out_of_order"], 0);
        assert_eq!(s["receive_span_ms"], 1000.0);
        assert_eq!(s["msgs_per_s_received"], 3.0);
    }

    #[test]
    fn a_gap_is_lost_not_out_of_order() {
        let mut tally = BurstTally::new(5);
        let t0 = Instant::now();
        for seq in [0, 3, 4] {
            tally.record(&message(seq), t0);
        }
        let s = tally.summary();
        assert_eq!(
            (s["received"].clone(), s["lost"].clone()),
            (json!(3), json!(2))
        );
        assert_eq!(s["out_of_order"], 0);
        assert_eq!(s["msgs_per_s_received"], Value::Null);
    }

    #[test]
    fn a_late_arrival_is_out_of_order_and_a_repeat_a_duplicate() {
        let mut tally = BurstTally::new(4);
        let t0 = Instant::now();
        for seq in [0, 2, 1, 2, 3] {
            tally.record(&message(seq), t0);
        }
        let s = tally.summary();
        assert_eq!(s["received"], 4);
        assert_eq!(s["out_of_order"], 1);
        assert_eq!(s["duplicates"], 1);
    }

    #[test]
    fn a_short_or_foreign_message_is_unexpected() {
        let mut tally = BurstTally::new(2);
        tally.record(&[1, 2, 3], Instant::now());
        tally.record(&message(7), Instant::now());
        let s = tally.summary();
        assert_eq!(s["unexpected"], 2);
        assert_eq!(s["received"], 0);
        assert_eq!(s["lost"], 2);
    }

    #[test]
    fn an_8_byte_message_is_its_sequence_number() {
        let mut buf = [0u8; 8];
        write_message(&mut buf, 0x0102);
        assert_eq!(buf, 0x0102u64.to_le_bytes());
    }
}
