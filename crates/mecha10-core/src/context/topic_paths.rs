//! The context's topics as [`TopicPath`]s: a semantic name resolved through the node's topic
//! table once, then published on, subscribed to or watched without being parsed again.
//!
//! Framework nodes resolve every topic they use this way, so a `topics` entry in their config
//! moves any of them.

use std::marker::PhantomData;

use mecha10_messaging::{Qos, QueueOptions, Reliability, TopicPath};
use serde::de::DeserializeOwned;
use serde::Serialize;

use super::{Context, Receiver, Result, Watch, WatchInner};
use crate::error::Error;
use crate::topics::{default_qos, QosSide, TopicsConfig};

impl Context {
    /// The topic the published semantic name `semantic` goes to (`topics.publishes`, then the
    /// flat entries); an error naming what is configured when the table has no such name.
    pub fn published_topic(&self, semantic: &str) -> Result<&TopicPath> {
        let topics = &self.inner.topics;
        topics
            .publish_path(semantic)
            .ok_or_else(|| self.unknown(semantic, "publishes", &topics.publishes))
    }

    /// The topic the subscribed semantic name `semantic` comes from (`topics.subscribes`,
    /// then the flat entries); an error naming what is configured when the table has no
    /// such name.
    pub fn subscribed_topic(&self, semantic: &str) -> Result<&TopicPath> {
        let topics = &self.inner.topics;
        topics
            .subscribe_path(semantic)
            .ok_or_else(|| self.unknown(semantic, "subscribes", &topics.subscribes))
    }

    pub(super) fn unknown(
        &self,
        semantic: &str,
        direction: &'static str,
        configured: &[(String, TopicPath)],
    ) -> Error {
        Error::UnknownTopicName {
            node: self.inner.node.clone(),
            name: semantic.to_string(),
            direction,
            configured: TopicsConfig::names(configured),
        }
    }

    /// Publishes `msg` as JSON on `topic`.
    pub async fn publish_on<T: Serialize + ?Sized>(
        &self,
        topic: &TopicPath,
        msg: &T,
    ) -> Result<()> {
        self.publisher(topic).await?.publish_json(msg).await?;
        Ok(())
    }

    /// Subscribes to `topic` with a typed receiver of its own and the queue `queue`, with the
    /// QoS the topic table gives it (its entry's `depth` wins over `queue`).
    pub async fn subscribe_topic<T: DeserializeOwned>(
        &self,
        topic: &TopicPath,
        queue: QueueOptions,
    ) -> Result<Receiver<T>> {
        let qos = self
            .inner
            .topics
            .entry_qos_on(QosSide::Subscribes, topic)
            .apply(default_qos(topic).depth(queue.capacity));
        let subscription = self
            .inner
            .bus
            .subscribe_as(topic.clone(), qos, &self.inner.node)
            .await?;
        Ok(Receiver {
            drops: self.inner.drops.track(&subscription),
            subscription,
            shutdown: self.inner.shutdown.clone(),
            traffic: self.inner.traffic.clone(),
            _type: PhantomData,
        })
    }

    /// A handle on the latest message of `topic`; the first call for a topic subscribes to
    /// it, later calls return the same handle at the cost of one map look-up.
    ///
    /// A watch keeps one message and never holds a publisher back (best effort), whatever
    /// the topic's reliability; it takes the topic's durability, so a watch of a
    /// `transient_local` topic such as `/behavior/status` has its last message at once.
    pub async fn watch_topic(&self, topic: &TopicPath) -> Result<Watch> {
        if let Some(w) = self.inner.watches.read().get(topic) {
            return Ok(w.clone());
        }
        let qos = Qos {
            reliability: Reliability::BestEffort,
            depth: 1,
            ..self
                .inner
                .topics
                .entry_qos_on(QosSide::Subscribes, topic)
                .apply(default_qos(topic))
        };
        let subscription = self
            .inner
            .bus
            .subscribe_as(topic.clone(), qos, &self.inner.node)
            .await?;
        let created = Watch {
            inner: std::sync::Arc::new(WatchInner {
                subscription,
                last: parking_lot::Mutex::new(None),
                traffic: self.inner.traffic.clone(),
            }),
        };
        Ok(self
            .inner
            .watches
            .write()
            .entry(topic.clone())
            .or_insert(created)
            .clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::context::tests::ctx_with as ctx;
    use mecha10_messaging::Bus;

    #[tokio::test]
    async fn resolved_topics_carry_messages_like_semantic_names() {
        let bus = Bus::in_process();
        let node = ctx(
            &bus,
            serde_json::json!({"publishes": [{"out": "/a"}], "subscribes": [{"in": "/b"}]}),
        )
        .await;
        let out = node.published_topic("out").unwrap().clone();
        let input = node.subscribed_topic("in").unwrap().clone();
        assert_eq!((out.as_str(), input.as_str()), ("/a", "/b"));
        let mut rx = node
            .subscribe_topic::<u32>(&out, QueueOptions::default())
            .await
            .unwrap();
        let watch = node.watch_topic(&out).await.unwrap();
        node.publish_on(&out, &7u32).await.unwrap();
        assert_eq!(rx.try_recv().map(Result::unwrap), Some(7));
        assert_eq!(watch.latest().unwrap().decode::<u32>().unwrap(), 7);
        assert_eq!(
            node.watch_topic(&out)
                .await
                .unwrap()
                .latest()
                .map(|e| e.seq),
            watch.latest().map(|e| e.seq)
        );
    }

    #[tokio::test]
    async fn an_unknown_name_says_what_is_configured() {
        let bus = Bus::in_process();
        let node = ctx(&bus, serde_json::json!({"publishes": [{"out": "/a"}]})).await;
        let err = node.published_topic("cmd_vel").unwrap_err().to_string();
        assert!(
            err.contains("`cmd_vel`") && err.contains("`out` (/a)"),
            "{err}"
        );
        let err = node.subscribed_topic("out").unwrap_err().to_string();
        assert!(err.contains("subscribes") && err.contains("none"), "{err}");
    }
}
