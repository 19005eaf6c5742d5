//! The session's log on the bus: every line a node of `mecha10 dev` or `mecha10 run` prints,
//! published on `/log` as a `LogLine` (node, level, time, message), as ROS 2 nodes publish
//! `/rosout`. So `mecha10 record`, `topics echo /log` and Foxglove's Log panel see what the
//! dashboard shows.
//!
//! The supervisor's printer hands each line over without waiting ([`LogFeed::offer`]); a
//! task joins the session's bus once its router is up and publishes a line only while
//! something subscribes to `/log`, so a session nobody watches encodes nothing. Lines that
//! find the hand-over queue full are dropped and counted; the count goes out as a line of
//! its own.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use mecha10_core::messages::{topics, LogLevel, LogLine};
use mecha10_messaging::{wall_clock_ns, NetworkConfig, TopicPath};
use tokio::sync::{mpsc, watch};

/// Lines that may wait for the bus: a burst of output, or the time before the router is up.
const QUEUE: usize = 1024;

/// The name the lines are published under: the supervisor's, for every node's line.
const PUBLISHER: &str = "mecha10";

/// Where the printer hands the session's lines over.
pub(crate) struct LogFeed {
    lines: mpsc::Sender<LogLine>,
    dropped: Arc<AtomicU64>,
}

impl LogFeed {
    /// Starts the publisher on the current runtime: it joins the bus at the endpoint `router`
    /// gives, with `network`'s settings, and ends with the session (the router gone, or
    /// every [`LogFeed`] dropped).
    pub(crate) fn start(
        network: NetworkConfig,
        mut router: watch::Receiver<Option<String>>,
    ) -> LogFeed {
        let (tx, mut rx) = mpsc::channel::<LogLine>(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let lost = dropped.clone();
        tokio::spawn(async move {
            let Some(endpoint) = router
                .wait_for(Option::is_some)
                .await
                .ok()
                .and_then(|e| e.clone())
            else {
                return;
            };
            let bus = match crate::session::join_as_tool(&network, vec![endpoint]).await {
                Ok(bus) => bus,
                Err(e) => {
                    tracing::warn!("the session's log is not on the bus: {e}");
                    return;
                }
            };
            let published = async {
                let path = TopicPath::new(topics::LOG).map_err(|e| anyhow::anyhow!("{e}"))?;
                let publisher = bus
                    .publisher_with(&path, PUBLISHER, mecha10_core::default_qos(&path))
                    .await?;
                let mut reported = 0;
                while let Some(line) = rx.recv().await {
                    if !publisher.has_audience() {
                        continue;
                    }
                    let lost = lost.load(Ordering::Relaxed);
                    if lost > reported {
                        let note = LogLine {
                            timestamp_ns: line.timestamp_ns,
                            node: PUBLISHER.to_owned(),
                            level: LogLevel::Warn,
                            message: format!(
                                "{} line(s) of the session's log did not reach /log (its queue was full)",
                                lost - reported
                            ),
                        };
                        publisher.publish_json(&note).await?;
                        reported = lost;
                    }
                    publisher.publish_json(&line).await?;
                }
                anyhow::Ok(())
            };
            if let Err(e) = published.await {
                tracing::warn!("the session's log stopped going to /log: {e:#}");
            }
            bus.close().await;
        });
        LogFeed { lines: tx, dropped }
    }

    /// Hands over the line `text` that `node` printed, now; a line that finds the queue full
    /// is counted instead.
    pub(crate) fn offer(&self, node: &str, text: &str) {
        let line = LogLine::parse(node, text, wall_clock_ns());
        if self.lines.try_send(line).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}
