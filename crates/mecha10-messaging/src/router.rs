//! Delivery inside one process: which subscriber queues a publication goes to, what a
//! reliable publisher must wait for, and the histories `transient_local` publishers keep for
//! late subscribers.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use parking_lot::{Mutex, RwLock};

use crate::envelope::Envelope;
use crate::error::Result;
use crate::qos::Qos;
use crate::queue::BoundedQueue;
use crate::topic::{TopicPath, TopicPattern};
use crate::transport::{Outlet, Plan, Waiting};

#[derive(Default)]
pub(crate) struct LocalRouter {
    routes: RwLock<Routes>,
    next_id: AtomicU64,
}

#[derive(Default)]
struct Routes {
    exact: HashMap<TopicPath, Vec<Route>>,
    wildcard: Vec<(TopicPattern, Route)>,
    /// Every publisher of this process: for QoS warnings and `transient_local` histories.
    publishers: Vec<Arc<PublisherEntry>>,
}

struct Route {
    id: u64,
    queue: Arc<BoundedQueue<Envelope>>,
    owner: Arc<str>,
}

/// One publisher, as the router knows it.
pub(crate) struct PublisherEntry {
    id: u64,
    topic: TopicPath,
    name: Arc<str>,
    reliable: bool,
    /// The last messages of a `transient_local` publisher.
    history: Option<Arc<History>>,
}

/// The last `depth` messages of a `transient_local` publisher.
pub(crate) struct History {
    depth: usize,
    items: Mutex<VecDeque<Envelope>>,
}

impl History {
    fn new(depth: usize) -> Self {
        let depth = depth.max(1);
        Self {
            depth,
            items: Mutex::new(VecDeque::with_capacity(depth.min(1024))),
        }
    }

    fn push(&self, envelope: &Envelope) {
        let mut items = self.items.lock();
        if items.len() >= self.depth {
            items.pop_front();
        }
        items.push_back(envelope.clone());
    }

    /// The kept messages, oldest first.
    pub(crate) fn snapshot(&self) -> Vec<Envelope> {
        self.items.lock().iter().cloned().collect()
    }
}

/// How warnings and errors name a subscriber.
pub(crate) fn subscriber_name(owner: &str) -> String {
    if owner.is_empty() {
        "a subscriber".to_string()
    } else {
        format!("subscriber `{owner}`")
    }
}

fn warn_mismatch(owner: &str, pattern: &TopicPattern, publisher: &PublisherEntry) {
    tracing::warn!(
        "{} of {pattern} asks for reliable delivery, but publisher `{}` of {} is best_effort: it gets best effort (messages may be dropped)",
        subscriber_name(owner),
        publisher.name,
        publisher.topic
    );
}

impl PublisherEntry {
    /// Whether it keeps a history, which every message must reach, audience or not.
    pub(crate) fn keeps_history(&self) -> bool {
        self.history.is_some()
    }

    /// Its history, if it keeps one (for the zenoh link to serve).
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn history(&self) -> Option<Arc<History>> {
        self.history.clone()
    }
}

/// A publisher's outlet to the subscribers of its own process: hands each of them the
/// envelope itself, with no encoding. Dropping it removes the publisher from the router.
pub(crate) struct LocalOutlet {
    router: Arc<LocalRouter>,
    entry: Arc<PublisherEntry>,
}

impl LocalOutlet {
    pub(crate) fn new(router: Arc<LocalRouter>, entry: Arc<PublisherEntry>) -> Self {
        Self { router, entry }
    }
}

impl Drop for LocalOutlet {
    fn drop(&mut self) {
        self.router.remove_publisher(&self.entry);
    }
}

impl Outlet for LocalOutlet {
    fn reach(&self, plan: &mut Plan) {
        plan.local = self.router.has_route(&self.entry.topic);
        plan.history = self.entry.keeps_history();
    }

    fn send(&self, envelope: &Envelope, plan: &mut Plan) -> Result<()> {
        // Not skipped when the plan saw no route: the router's lookup is the check, and a
        // subscriber that came since gets the message.
        plan.full = self.router.deliver(envelope, &self.entry);
        Ok(())
    }
}

impl Routes {
    fn matching<'a>(&'a self, topic: &'a TopicPath) -> impl Iterator<Item = &'a Route> + 'a {
        self.exact.get(topic).into_iter().flatten().chain(
            self.wildcard
                .iter()
                .filter(move |(p, _)| p.matches(topic))
                .map(|(_, r)| r),
        )
    }
}

impl LocalRouter {
    /// Adds a subscriber's queue. A `transient_local` subscriber first gets the histories of
    /// the matching publishers, under the same lock that publications take, so it sees each
    /// message exactly once.
    pub(crate) fn add(
        &self,
        pattern: &TopicPattern,
        queue: Arc<BoundedQueue<Envelope>>,
        owner: &str,
        qos: &Qos,
    ) -> u64 {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let mut routes = self.routes.write();
        for publisher in routes
            .publishers
            .iter()
            .filter(|p| pattern.matches(&p.topic))
        {
            if qos.is_reliable() && !publisher.reliable {
                warn_mismatch(owner, pattern, publisher);
            }
            if let (true, Some(history)) = (qos.keeps_history(), &publisher.history) {
                for envelope in history.snapshot() {
                    queue.push(envelope);
                }
            }
        }
        let route = Route {
            id,
            queue,
            owner: Arc::from(owner),
        };
        match pattern.exact() {
            Some(topic) => routes.exact.entry(topic).or_default().push(route),
            None => routes.wildcard.push((pattern.clone(), route)),
        }
        id
    }

    pub(crate) fn remove(&self, id: u64) {
        let mut routes = self.routes.write();
        routes.exact.retain(|_, list| {
            list.retain(|r| r.id != id);
            !list.is_empty()
        });
        routes.wildcard.retain(|(_, r)| r.id != id);
    }

    /// Registers a publisher; a best-effort one is warned about to the reliable subscribers
    /// it will reach.
    pub(crate) fn add_publisher(
        &self,
        topic: &TopicPath,
        name: &str,
        qos: &Qos,
    ) -> Arc<PublisherEntry> {
        let entry = Arc::new(PublisherEntry {
            id: self.next_id.fetch_add(1, Ordering::Relaxed),
            topic: topic.clone(),
            name: Arc::from(name),
            reliable: qos.is_reliable(),
            history: qos
                .keeps_history()
                .then(|| Arc::new(History::new(qos.depth))),
        });
        let mut routes = self.routes.write();
        if !entry.reliable {
            for (pattern, route) in routes
                .exact
                .get(topic)
                .into_iter()
                .flatten()
                .map(|r| (TopicPattern::from(topic.clone()), r))
                .chain(
                    routes
                        .wildcard
                        .iter()
                        .filter(|(p, _)| p.matches(topic))
                        .map(|(p, r)| (p.clone(), r)),
                )
                .filter(|(_, r)| r.queue.is_reliable())
            {
                warn_mismatch(&route.owner, &pattern, &entry);
            }
        }
        routes.publishers.push(entry.clone());
        entry
    }

    fn remove_publisher(&self, entry: &PublisherEntry) {
        self.routes.write().publishers.retain(|p| p.id != entry.id);
    }

    pub(crate) fn has_route(&self, topic: &TopicPath) -> bool {
        let routes = self.routes.read();
        routes.exact.contains_key(topic) || routes.wildcard.iter().any(|(p, _)| p.matches(topic))
    }

    /// Hands `envelope` to every matching queue and to its publisher's history. Returns the
    /// reliable queues that had no room, when the publisher is reliable too: the publisher
    /// waits for those ([`BoundedQueue::push_within`]).
    fn deliver(&self, envelope: &Envelope, publisher: &PublisherEntry) -> Vec<Waiting> {
        let routes = self.routes.read();
        if let Some(history) = &publisher.history {
            history.push(envelope);
        }
        let mut full = Vec::new();
        for route in routes.matching(&envelope.topic) {
            if publisher.reliable && route.queue.is_reliable() {
                if route.queue.try_push(envelope.clone()).is_err() {
                    full.push((route.queue.clone(), route.owner.clone()));
                }
            } else {
                route.queue.push(envelope.clone());
            }
        }
        full
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use crate::{Bus, Error, Qos, QueueOptions, TopicPath, TopicPattern};

    fn topic(s: &str) -> TopicPath {
        TopicPath::new(s).unwrap()
    }

    #[tokio::test]
    async fn a_reliable_publisher_waits_for_a_slow_reliable_subscriber_and_loses_nothing() {
        let bus = Bus::in_process();
        let sub = bus
            .subscribe_as(topic("/cmd"), Qos::reliable().depth(4), "motor")
            .await
            .unwrap();
        let publisher = bus
            .publisher_with(&topic("/cmd"), "planner", Qos::reliable())
            .await
            .unwrap();
        const BURST: u32 = 200_000;
        let sending = tokio::spawn(async move {
            for i in 0..BURST {
                publisher.publish_json(&i).await.unwrap();
            }
        });
        for i in 0..BURST {
            let e = sub.recv().await.unwrap();
            assert_eq!(e.decode::<u32>().unwrap(), i);
            if i % 10_000 == 0 {
                // Slower than the publisher: its queue of 4 is full meanwhile.
                tokio::time::sleep(std::time::Duration::from_millis(1)).await;
            }
        }
        sending.await.unwrap();
        assert_eq!(sub.dropped(), 0);
    }

    #[tokio::test]
    async fn a_reliable_publisher_reports_a_subscriber_that_takes_nothing_within_max_block() {
        let bus = Bus::in_process();
        let _sub = bus
            .subscribe_as(topic("/cmd"), Qos::reliable().depth(2), "motor")
            .await
            .unwrap();
        let qos = Qos {
            max_block: Duration::from_millis(50),
            ..Qos::reliable()
        };
        let publisher = bus
            .publisher_with(&topic("/cmd"), "planner", qos)
            .await
            .unwrap();
        publisher.publish_json(&1).await.unwrap();
        publisher.publish_json(&2).await.unwrap();
        let before = std::time::Instant::now();
        let err = publisher.publish_json(&3).await.unwrap_err();
        assert!(before.elapsed() >= Duration::from_millis(50));
        // It stopped reading: the next publication fails without waiting again.
        let before = std::time::Instant::now();
        assert!(publisher.publish_json(&4).await.is_err());
        assert!(before.elapsed() < Duration::from_millis(50));
        assert!(matches!(err, Error::Blocked { .. }), "{err}");
        let text = err.to_string();
        assert!(text.contains("/cmd") && text.contains("`motor`"), "{text}");
    }

    #[tokio::test]
    async fn best_effort_on_either_side_drops_the_oldest_as_before() {
        let bus = Bus::in_process();
        let reliable_sub = bus
            .subscribe(topic("/scan"), Qos::reliable().depth(2))
            .await
            .unwrap();
        let lossy_sub = bus
            .subscribe(topic("/scan"), QueueOptions { capacity: 2 })
            .await
            .unwrap();
        let best_effort = bus.publisher(&topic("/scan"), "lidar").await.unwrap();
        for i in 0..5 {
            best_effort.publish_json(&i).await.unwrap();
        }
        assert_eq!((reliable_sub.dropped(), lossy_sub.dropped()), (3, 3));
        let reliable = bus
            .publisher_with(&topic("/scan"), "lidar2", Qos::reliable())
            .await
            .unwrap();
        // Into a best-effort queue, a reliable publisher never waits: it drops the oldest.
        while reliable_sub.try_recv().is_some() {}
        for i in 0..2 {
            reliable.publish_json(&i).await.unwrap();
        }
        assert_eq!((reliable_sub.dropped(), lossy_sub.dropped()), (3, 5));
    }

    #[tokio::test]
    async fn a_dropped_subscriber_does_not_hold_a_reliable_publisher_back() {
        let bus = Bus::in_process();
        let sub = bus
            .subscribe(topic("/cmd"), Qos::reliable().depth(1))
            .await
            .unwrap();
        let publisher = bus
            .publisher_with(&topic("/cmd"), "p", Qos::reliable())
            .await
            .unwrap();
        publisher.publish_json(&1).await.unwrap();
        drop(sub);
        publisher.publish_json(&2).await.unwrap();
    }

    #[tokio::test]
    async fn a_late_transient_local_subscriber_gets_the_last_depth_messages_once() {
        let bus = Bus::in_process();
        let publisher = bus
            .publisher_with(
                &topic("/behavior/status"),
                "executor",
                Qos::reliable().transient_local(3),
            )
            .await
            .unwrap();
        for i in 0..10u32 {
            publisher.publish_json(&i).await.unwrap();
        }
        let late = bus
            .subscribe(
                TopicPattern::new("/behavior/*").unwrap(),
                Qos::reliable().transient_local(10),
            )
            .await
            .unwrap();
        let volatile = bus
            .subscribe(topic("/behavior/status"), Qos::reliable())
            .await
            .unwrap();
        publisher.publish_json(&10u32).await.unwrap();
        let got: Vec<u32> = std::iter::from_fn(|| late.try_recv())
            .map(|e| e.decode().unwrap())
            .collect();
        assert_eq!(got, [7, 8, 9, 10]);
        let got: Vec<u32> = std::iter::from_fn(|| volatile.try_recv())
            .map(|e| e.decode().unwrap())
            .collect();
        assert_eq!(got, [10]);
        drop(publisher);
        let after = bus
            .subscribe(topic("/behavior/status"), Qos::default().transient_local(5))
            .await
            .unwrap();
        assert!(
            after.try_recv().is_none(),
            "a dropped publisher's history goes with it"
        );
    }
}
