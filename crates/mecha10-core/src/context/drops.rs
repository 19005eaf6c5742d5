//! Telling the user what slow subscribers lose.
//!
//! A subscription's queue drops its oldest message when full, and a shared-memory reader that
//! its publisher laps loses what was overwritten; both are counted in the subscription
//! ([`Subscription::dropped`]). A count nobody reads is a loss nobody hears of, so the context
//! logs a warning from the receive paths when a count grows, and lists the totals in
//! [`Context::dropped`](crate::Context::dropped).

use std::sync::{Arc, Weak};
use std::time::{Duration, Instant};

use mecha10_messaging::{DropCounter, Subscription};
use parking_lot::Mutex;

/// How often, at most, one subscription's drops are logged.
pub(crate) const DEFAULT_WARNING_INTERVAL: Duration = Duration::from_secs(5);

/// Messages one subscription of a node has lost: see [`Context::dropped`](crate::Context::dropped).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct SubscriptionDrops {
    /// The topic (or pattern) subscribed to.
    pub topic: String,
    /// How many messages the subscription's queue holds at most.
    pub capacity: usize,
    /// Messages lost since the subscription was made.
    pub dropped: u64,
}

/// The node's subscriptions whose drops are reported.
pub(crate) struct DropMonitor {
    node: String,
    interval: Duration,
    tracked: Mutex<Vec<Weak<Tracked>>>,
}

/// One subscription's count and when it was last logged.
pub(crate) struct Tracked {
    node: String,
    topic: String,
    capacity: usize,
    counter: DropCounter,
    interval: Duration,
    last: Mutex<LastReport>,
}

#[derive(Default)]
struct LastReport {
    count: u64,
    at: Option<Instant>,
}

impl DropMonitor {
    pub(crate) fn new(node: &str, interval: Duration) -> DropMonitor {
        DropMonitor {
            node: node.to_string(),
            interval,
            tracked: Mutex::new(Vec::new()),
        }
    }

    /// Starts reporting `subscription`'s drops; they are listed while the returned handle
    /// lives.
    pub(crate) fn track(&self, subscription: &Subscription) -> Arc<Tracked> {
        let tracked = Arc::new(Tracked {
            node: self.node.clone(),
            topic: subscription.pattern().to_string(),
            capacity: subscription.capacity(),
            counter: subscription.drop_counter(),
            interval: self.interval,
            last: Mutex::new(LastReport::default()),
        });
        let mut all = self.tracked.lock();
        all.retain(|t| t.strong_count() > 0);
        all.push(Arc::downgrade(&tracked));
        tracked
    }

    /// Every tracked subscription's total, in the order they were made.
    pub(crate) fn totals(&self) -> Vec<SubscriptionDrops> {
        self.tracked
            .lock()
            .iter()
            .filter_map(Weak::upgrade)
            .map(|t| SubscriptionDrops {
                topic: t.topic.clone(),
                capacity: t.capacity,
                dropped: t.counter.get(),
            })
            .collect()
    }
}

impl Tracked {
    /// Logs a warning if the count grew since the last one and that was at least the
    /// interval ago. Called on every receive, so the common case is one atomic load.
    pub(crate) fn report(&self) {
        // A queue that keeps only the newest message (`QueueOptions::latest`) drops the
        // others by design: its count is in the status, but it is not a loss to warn of.
        if self.capacity <= 1 {
            return;
        }
        let total = self.counter.get();
        let mut last = self.last.lock();
        if total <= last.count {
            return;
        }
        // Wall time, not the node's clock: the limit is on log lines a person reads, and a
        // simulation running 100x fast must not log 100x as often.
        let now = Instant::now();
        if last
            .at
            .is_some_and(|at| now.duration_since(at) < self.interval)
        {
            return;
        }
        let lost = total - last.count;
        *last = LastReport {
            count: total,
            at: Some(now),
        };
        drop(last);
        tracing::warn!(
            node = %self.node,
            topic = %self.topic,
            lost,
            total,
            capacity = self.capacity,
            "`{}` fell behind on `{}`: {lost} messages lost since the last report, {total} in all (its queue holds {})",
            self.node,
            self.topic,
            self.capacity,
        );
    }
}

#[cfg(test)]
mod tests {
    use std::fmt::Write as _;

    use mecha10_messaging::{Bus, QueueOptions};
    use tracing::span;

    use super::*;
    use crate::Context;

    /// The warnings logged on this thread while it lives.
    #[derive(Clone, Default)]
    struct Warnings(Arc<Mutex<Vec<String>>>);

    impl Warnings {
        fn capture() -> (Warnings, tracing::subscriber::DefaultGuard) {
            let warnings = Warnings::default();
            let guard = tracing::subscriber::set_default(warnings.clone());
            (warnings, guard)
        }

        fn take(&self) -> Vec<String> {
            std::mem::take(&mut *self.0.lock())
        }
    }

    struct Message(String);

    impl tracing::field::Visit for Message {
        fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
            if field.name() == "message" {
                let _ = write!(self.0, "{value:?}");
            }
        }
    }

    impl tracing::Subscriber for Warnings {
        fn enabled(&self, metadata: &tracing::Metadata<'_>) -> bool {
            *metadata.level() == tracing::Level::WARN
        }
        fn new_span(&self, _: &span::Attributes<'_>) -> span::Id {
            span::Id::from_u64(1)
        }
        fn record(&self, _: &span::Id, _: &span::Record<'_>) {}
        fn record_follows_from(&self, _: &span::Id, _: &span::Id) {}
        fn event(&self, event: &tracing::Event<'_>) {
            let mut message = Message(String::new());
            event.record(&mut message);
            self.0.lock().push(message.0);
        }
        fn enter(&self, _: &span::Id) {}
        fn exit(&self, _: &span::Id) {}
    }

    async fn listener(bus: &Bus, interval: Duration) -> Context {
        Context::builder("listener")
            .bus(bus.clone())
            .topics(
                serde_json::from_value(serde_json::json!({"subscribes": [{"in": "/chatter"}]}))
                    .unwrap(),
            )
            .queue(QueueOptions { capacity: 4 })
            .drop_warning_interval(interval)
            .build()
            .await
            .unwrap()
    }

    async fn publish(bus: &Bus, n: u32) {
        let publisher = bus
            .publisher(&"/chatter".parse().unwrap(), "talker")
            .await
            .unwrap();
        for i in 0..n {
            publisher.publish_json(&i).await.unwrap();
        }
    }

    #[tokio::test(flavor = "current_thread")]
    async fn a_slow_subscriber_is_warned_of_with_the_topic_the_counts_and_the_capacity() {
        let (warnings, _guard) = Warnings::capture();
        let bus = Bus::in_process();
        let ctx = listener(&bus, Duration::ZERO).await;
        publish(&bus, 10).await;
        assert_eq!(ctx.try_recv::<u32>("in").unwrap(), Some(6));
        assert_eq!(
            warnings.take(),
            ["`listener` fell behind on `/chatter`: 6 messages lost since the last report, 6 in all (its queue holds 4)"]
        );
        // No growth, no warning.
        assert_eq!(ctx.try_recv::<u32>("in").unwrap(), Some(7));
        assert!(warnings.take().is_empty());
        // 2 waiting + 10 in a queue of 4: 8 more lost.
        publish(&bus, 10).await;
        assert!(ctx.recv::<u32>("in").await.unwrap().is_some());
        let logged = warnings.take();
        assert_eq!(logged.len(), 1);
        assert!(
            logged[0].contains("8 messages lost since the last report, 14 in all"),
            "{logged:?}"
        );
        assert_eq!(
            ctx.dropped(),
            [SubscriptionDrops {
                topic: "/chatter".into(),
                capacity: 4,
                dropped: 14
            }]
        );
    }

    #[tokio::test(flavor = "current_thread")]
    async fn a_latest_only_queue_is_counted_but_not_warned_of() {
        let (warnings, _guard) = Warnings::capture();
        let bus = Bus::in_process();
        let ctx = listener(&bus, Duration::ZERO).await;
        let mut newest = ctx
            .subscribe_with::<u32>("/chatter", QueueOptions::latest())
            .await
            .unwrap();
        publish(&bus, 10).await;
        assert_eq!(newest.try_recv().map(Result::unwrap), Some(9));
        assert_eq!(newest.dropped(), 9);
        let logged = warnings.take();
        assert!(
            logged.iter().all(|w| !w.contains("queue holds 1)")),
            "{logged:?}"
        );
    }

    #[tokio::test(flavor = "current_thread")]
    async fn drops_are_logged_at_most_once_per_interval_but_always_counted() {
        let (warnings, _guard) = Warnings::capture();
        let bus = Bus::in_process();
        let ctx = listener(&bus, Duration::from_secs(3600)).await;
        let mut typed = ctx
            .subscribe_with::<u32>("/chatter", QueueOptions { capacity: 2 })
            .await
            .unwrap();
        for _ in 0..3 {
            publish(&bus, 10).await;
            ctx.try_recv::<u32>("in").unwrap();
            typed.try_recv();
        }
        let logged = warnings.take();
        assert_eq!(logged.len(), 2, "one per subscription: {logged:?}");
        assert!(logged[1].contains("its queue holds 2"), "{logged:?}");
        let totals: Vec<(usize, u64)> = ctx
            .dropped()
            .iter()
            .map(|d| (d.capacity, d.dropped))
            .collect();
        // The input loses 6 and then 9 a round (3 left waiting); the receiver 8, then 9.
        assert_eq!(totals, [(4, 6 + 9 + 9), (2, 8 + 9 + 9)]);
        drop(typed);
        assert_eq!(
            ctx.dropped().len(),
            1,
            "a dropped receiver is no longer listed"
        );
    }
}
