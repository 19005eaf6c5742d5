//! The channel from the supervisor to whoever shows its events (a console printer, a dashboard).
//!
//! Events about nodes' lives (started, exited, restarting) are few and always delivered. A
//! node's output lines can come faster than any console shows them, so each node may have only
//! [`OUTPUT_BUDGET`] bytes of them waiting; past that, new lines are dropped and counted, and
//! the receiver reports each node's count as [`SupervisorEvent::OutputDropped`] at most once
//! per [`DROP_REPORT_EVERY`]. Sending never waits, so neither the node nor the supervisor is
//! ever held up by a slow reader.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::mpsc;
use tokio::time::Instant;

use super::SupervisorEvent;

/// Bytes of output lines one node may have waiting for the receiver.
pub(crate) const OUTPUT_BUDGET: usize = 256 * 1024;

/// The shortest time between two drop reports for the same node.
pub(crate) const DROP_REPORT_EVERY: Duration = Duration::from_secs(1);

/// What a queued line costs beyond its text (the event, the node's name, the queue's node).
const LINE_OVERHEAD: usize = 96;

/// A channel for [`SupervisorEvent`]s with bounded room for output lines.
///
/// ```
/// # #[tokio::main(flavor = "current_thread")]
/// # async fn main() {
/// let (events, mut receiver) = mecha10_runtime::event_channel();
/// drop(events); // normally handed to `supervise`
/// assert!(receiver.recv().await.is_none());
/// # }
/// ```
pub fn event_channel() -> (EventSender, EventReceiver) {
    let (tx, rx) = mpsc::unbounded_channel();
    let shared = Arc::new(Shared::default());
    (
        EventSender {
            tx,
            shared: shared.clone(),
        },
        EventReceiver {
            rx,
            shared,
            last_report: BTreeMap::new(),
            reports: Vec::new(),
        },
    )
}

/// The supervisor's end of [`event_channel`].
#[derive(Debug, Clone)]
pub struct EventSender {
    tx: mpsc::UnboundedSender<Queued>,
    shared: Arc<Shared>,
}

/// The showing end of [`event_channel`].
#[derive(Debug)]
pub struct EventReceiver {
    rx: mpsc::UnboundedReceiver<Queued>,
    shared: Arc<Shared>,
    last_report: BTreeMap<String, Instant>,
    reports: Vec<SupervisorEvent>,
}

#[derive(Debug, Default)]
struct Shared {
    /// Set whenever a line is dropped, so the receiver looks at the counts only then.
    any_dropped: AtomicBool,
    nodes: Mutex<BTreeMap<String, Arc<NodeQueue>>>,
}

/// One node's share of the channel.
#[derive(Debug, Default)]
struct NodeQueue {
    queued_bytes: AtomicUsize,
    dropped: AtomicU64,
}

#[derive(Debug)]
enum Queued {
    Event(SupervisorEvent),
    Line {
        queue: Arc<NodeQueue>,
        cost: usize,
        event: SupervisorEvent,
    },
}

impl EventSender {
    /// Sends an event that must arrive.
    pub(crate) fn send(&self, event: SupervisorEvent) {
        // The receiver gone means nobody is watching: nothing to do.
        let _ = self.tx.send(Queued::Event(event));
    }

    /// A sender that does not keep the channel open: for a thread that may outlive the
    /// session (a log writer stuck on a disk that does not answer), whose receiver must
    /// still see the channel close when the supervisor is done.
    pub(crate) fn downgrade(&self) -> WeakEventSender {
        WeakEventSender {
            tx: self.tx.downgrade(),
        }
    }

    /// The sender of node `node`'s output lines.
    pub(crate) fn output(&self, node: &str) -> OutputSender {
        let queue = self
            .shared
            .nodes
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .entry(node.to_string())
            .or_default()
            .clone();
        OutputSender {
            events: self.clone(),
            node: node.to_string(),
            queue,
        }
    }
}

/// See [`EventSender::downgrade`].
#[derive(Debug, Clone)]
pub(crate) struct WeakEventSender {
    tx: mpsc::WeakUnboundedSender<Queued>,
}

impl WeakEventSender {
    /// Sends an event if the channel is still open.
    pub(crate) fn send(&self, event: SupervisorEvent) {
        if let Some(tx) = self.tx.upgrade() {
            let _ = tx.send(Queued::Event(event));
        }
    }
}

/// Sends one node's output lines, dropping (and counting) those that find no room.
#[derive(Debug, Clone)]
pub(crate) struct OutputSender {
    events: EventSender,
    node: String,
    queue: Arc<NodeQueue>,
}

impl OutputSender {
    /// Queues `line` if the node's budget has room; drops it otherwise. Never waits.
    pub(crate) fn send(&self, line: String) {
        let cost = line.len() + LINE_OVERHEAD;
        let queued = self.queue.queued_bytes.fetch_add(cost, Ordering::AcqRel);
        if queued + cost > OUTPUT_BUDGET && queued > 0 {
            self.queue.queued_bytes.fetch_sub(cost, Ordering::AcqRel);
            self.queue.dropped.fetch_add(1, Ordering::Relaxed);
            self.events
                .shared
                .any_dropped
                .store(true, Ordering::Release);
            return;
        }
        let event = SupervisorEvent::Output {
            node: self.node.clone(),
            line,
        };
        let sent = self.events.tx.send(Queued::Line {
            queue: self.queue.clone(),
            cost,
            event,
        });
        if sent.is_err() {
            self.queue.queued_bytes.fetch_sub(cost, Ordering::AcqRel);
        }
    }
}

impl EventReceiver {
    /// The next event; `None` once the supervisor is done and every event has been received.
    pub async fn recv(&mut self) -> Option<SupervisorEvent> {
        loop {
            if let Some(report) = self.reports.pop() {
                return Some(report);
            }
            let now = Instant::now();
            let next_report = self.collect_reports(now, false);
            if !self.reports.is_empty() {
                continue;
            }
            let wait = async {
                match next_report {
                    Some(at) => tokio::time::sleep_until(at).await,
                    None => std::future::pending().await,
                }
            };
            tokio::select! {
                queued = self.rx.recv() => match queued {
                    Some(Queued::Event(event)) => return Some(event),
                    Some(Queued::Line { queue, cost, event }) => {
                        queue.queued_bytes.fetch_sub(cost, Ordering::AcqRel);
                        return Some(event);
                    }
                    None => {
                        // The last counts are reported however recent the one before.
                        self.collect_reports(now, true);
                        return self.reports.pop();
                    }
                },
                _ = wait => {}
            }
        }
    }

    /// Moves the drop counts that are due into `reports`; returns when the next one falls due,
    /// if one is waiting.
    fn collect_reports(&mut self, now: Instant, all: bool) -> Option<Instant> {
        if !self.shared.any_dropped.swap(false, Ordering::AcqRel) && !all {
            return None;
        }
        let nodes = self
            .shared
            .nodes
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        let mut next = None::<Instant>;
        for (node, queue) in nodes.iter() {
            let due = self
                .last_report
                .get(node)
                .map_or(now, |last| *last + DROP_REPORT_EVERY);
            if queue.dropped.load(Ordering::Relaxed) == 0 {
                continue;
            }
            if due <= now || all {
                let lines = queue.dropped.swap(0, Ordering::Relaxed);
                self.last_report.insert(node.clone(), now);
                self.reports.push(SupervisorEvent::OutputDropped {
                    node: node.clone(),
                    lines,
                });
            } else {
                next = Some(next.map_or(due, |n| n.min(due)));
            }
        }
        if next.is_some() {
            // Still owed a report: look again when it falls due.
            self.shared.any_dropped.store(true, Ordering::Release);
        }
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output_lines(events: &[SupervisorEvent]) -> usize {
        events
            .iter()
            .filter(|e| matches!(e, SupervisorEvent::Output { .. }))
            .count()
    }

    #[tokio::test]
    async fn lines_past_the_budget_are_dropped_counted_and_reported_once_a_second() {
        let (events, mut receiver) = event_channel();
        let speaker = events.output("speaker");
        let line = "x".repeat(1000);
        let sent = 10 * OUTPUT_BUDGET / line.len();
        for _ in 0..sent {
            speaker.send(line.clone());
        }
        events.send(SupervisorEvent::ModeActive {
            mode: "dev".into(),
            nodes: Vec::new(),
        });
        let start = Instant::now();
        let mut got = Vec::new();
        // What fitted, the mode, and at once the first report (none was made before).
        let fits = OUTPUT_BUDGET / (line.len() + LINE_OVERHEAD);
        for _ in 0..fits + 2 {
            got.push(receiver.recv().await.expect("event"));
        }
        assert_eq!(output_lines(&got), fits);
        assert!(got
            .iter()
            .any(|e| matches!(e, SupervisorEvent::ModeActive { .. })));
        let reports: Vec<_> = got
            .iter()
            .filter_map(|e| match e {
                SupervisorEvent::OutputDropped { node, lines } => Some((node.as_str(), *lines)),
                _ => None,
            })
            .collect();
        assert_eq!(reports, [("speaker", (sent - fits) as u64)]);
        // More drops within the second are held back until it is over.
        for _ in 0..sent {
            speaker.send(line.clone());
        }
        let mut reported = None;
        while reported.is_none() {
            if let Some(SupervisorEvent::OutputDropped { lines, .. }) = receiver.recv().await {
                reported = Some(lines);
            }
        }
        assert!(Instant::now() - start >= DROP_REPORT_EVERY);
        assert_eq!(reported, Some((sent - fits) as u64));
    }

    #[tokio::test]
    async fn the_last_drops_are_reported_when_the_channel_closes() {
        let (events, mut receiver) = event_channel();
        let node = events.output("flooder");
        for _ in 0..OUTPUT_BUDGET {
            node.send("flood".into());
        }
        drop((events, node));
        let mut dropped = 0;
        while let Some(event) = receiver.recv().await {
            if let SupervisorEvent::OutputDropped { lines, .. } = event {
                dropped += lines;
            }
        }
        assert_eq!(
            dropped as usize,
            OUTPUT_BUDGET - OUTPUT_BUDGET / ("flood".len() + LINE_OVERHEAD)
        );
    }
}
