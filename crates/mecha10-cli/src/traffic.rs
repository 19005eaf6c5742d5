//! Messages per second in and out of each node, from the counts the node processes answer
//! with (see `mecha10_runtime`'s traffic queryable): one query to every process at once, rates
//! from the difference between two answers.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use mecha10_core::traffic::ALL_TRAFFIC;
use mecha10_core::TrafficSnapshot;
use mecha10_messaging::Bus;

/// How long a query waits for the node processes' answers.
pub(crate) const QUERY_TIMEOUT: Duration = Duration::from_millis(500);

/// The counts of every node that answered within `timeout`. A process that does not answer
/// (an older node host, one starting) is simply missing.
pub(crate) async fn query(bus: &Bus, timeout: Duration) -> Vec<TrafficSnapshot> {
    let Some(zenoh) = bus.zenoh_session() else {
        return Vec::new();
    };
    let replies = match zenoh
        .get(ALL_TRAFFIC)
        .consolidation(zenoh::query::ConsolidationMode::None)
        .timeout(timeout)
        .await
    {
        Ok(replies) => replies,
        Err(e) => {
            tracing::debug!("asking for the nodes' traffic: {e}");
            return Vec::new();
        }
    };
    let mut out = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        let Ok(sample) = reply.result() else { continue };
        let text = sample.payload().try_to_string().unwrap_or_default();
        match serde_json::from_str::<Vec<TrafficSnapshot>>(&text) {
            Ok(nodes) => out.extend(nodes),
            Err(e) => tracing::debug!("a traffic answer that is not ours: {e}"),
        }
    }
    out
}

/// Messages a second, in (taken by the node's code) and out (published).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Rates {
    pub(crate) received: f64,
    pub(crate) published: f64,
    /// Times the node's watchdog saw it block its thread (a count, not a rate).
    pub(crate) blocked: u64,
}

/// Turns successive answers into rates, node by node.
#[derive(Debug, Default)]
pub(crate) struct RateMeter {
    last: HashMap<String, (Instant, TrafficSnapshot)>,
}

impl RateMeter {
    /// Rates since the previous answer of each node in `snapshots`, taken at `now`. A node
    /// seen for the first time has none yet; one whose counts went down was restarted, and
    /// its rate is measured from its restart on.
    pub(crate) fn update(
        &mut self,
        now: Instant,
        snapshots: Vec<TrafficSnapshot>,
    ) -> HashMap<String, Rates> {
        // One query can reach a process's answer by more than one route: keep one answer a
        // node, else the second would be measured against the first.
        let mut latest: HashMap<String, TrafficSnapshot> = HashMap::new();
        for snapshot in snapshots {
            match latest.get(&snapshot.node) {
                Some(seen)
                    if seen.published + seen.received >= snapshot.published + snapshot.received => {
                }
                _ => {
                    latest.insert(snapshot.node.clone(), snapshot);
                }
            }
        }
        let mut rates = HashMap::new();
        for snapshot in latest.into_values() {
            if let Some((then, before)) = self.last.get(&snapshot.node) {
                let secs = now.duration_since(*then).as_secs_f64();
                if secs > 0.0 {
                    let per_second = |new: u64, old: u64| {
                        let delta = if new >= old { new - old } else { new };
                        delta as f64 / secs
                    };
                    rates.insert(
                        snapshot.node.clone(),
                        Rates {
                            received: per_second(snapshot.received, before.received),
                            published: per_second(snapshot.published, before.published),
                            blocked: snapshot.blocked,
                        },
                    );
                }
            }
            self.last.insert(snapshot.node.clone(), (now, snapshot));
        }
        rates
    }
}

/// What `by_node` holds for the session's node `name`: under that name, or else under the
/// node's own name without its scope (a node answers as `speaker`, where the session lists
/// `@mecha10/speaker`).
pub(crate) fn for_node<'a, T>(by_node: &'a HashMap<String, T>, name: &str) -> Option<&'a T> {
    let short = name.rsplit('/').next().unwrap_or(name);
    by_node.get(name).or_else(|| by_node.get(short))
}

/// A rate as the node table shows it: `-` for none yet, else at most 4 significant places.
pub(crate) fn show(rate: Option<f64>) -> String {
    match rate {
        None => "-".into(),
        Some(r) if r < 10.0 && r.fract() != 0.0 => format!("{r:.1}"),
        Some(r) => format!("{r:.0}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(node: &str, published: u64, received: u64) -> TrafficSnapshot {
        TrafficSnapshot {
            node: node.into(),
            published,
            received,
            dropped: 0,
            blocked: 0,
            blocked_longest_ms: 0,
        }
    }

    #[test]
    fn rates_come_from_the_difference_between_answers() {
        let mut meter = RateMeter::default();
        let t0 = Instant::now();
        assert!(meter.update(t0, vec![counts("a", 10, 0)]).is_empty());
        let rates = meter.update(t0 + Duration::from_secs(2), vec![counts("a", 30, 4)]);
        assert_eq!(
            rates["a"],
            Rates {
                received: 2.0,
                published: 10.0,
                blocked: 0,
            }
        );
        // The same answer twice in one reply counts once.
        let rates = meter.update(
            t0 + Duration::from_secs(4),
            vec![counts("a", 50, 4), counts("a", 50, 4)],
        );
        assert_eq!(rates["a"].published, 10.0);
        // A restart starts the counts again.
        let rates = meter.update(t0 + Duration::from_secs(5), vec![counts("a", 5, 1)]);
        assert_eq!(rates["a"].published, 5.0);
    }

    #[test]
    fn rates_show_briefly() {
        assert_eq!(show(None), "-");
        assert_eq!(show(Some(0.0)), "0");
        assert_eq!(show(Some(0.5)), "0.5");
        assert_eq!(show(Some(1000.4)), "1000");
    }
}
