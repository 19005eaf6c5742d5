//! `transient_local` between processes: a publisher that keeps a history answers zenoh
//! queries for it, and a subscriber that asks for history queries when it joins.
//!
//! A history is served on `m10/@hist/<bus>/<publisher id><topic>` (the topic's path as its
//! last segments, so one `get` on `m10/@hist/*/*<pattern>` reaches every matching publisher),
//! each message as a reply with the usual envelope header as its attachment.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use parking_lot::Mutex;
use zenoh::sample::Locality;
use zenoh::Wait;

use crate::envelope::{Envelope, Payload, Wire};
use crate::error::{Error, Result};
use crate::queue::BoundedQueue;
use crate::router::History;
use crate::topic::{TopicPath, TopicPattern};

const PREFIX: &str = "m10/@hist/";

/// How long a joining subscriber waits for the histories of publishers the network knows.
const FETCH_TIMEOUT: Duration = Duration::from_secs(2);

/// The key a publisher's history answers on.
pub(crate) fn key(bus: u64, id: u64, topic: &TopicPath) -> String {
    format!("{PREFIX}{bus:x}/{id:x}{topic}")
}

/// The key a subscriber of `pattern` asks.
pub(crate) fn query(pattern: &TopicPattern) -> String {
    format!("{PREFIX}*/*{}", pattern.as_str())
}

/// The topic a history key names.
pub(crate) fn topic_of(key: &str) -> Option<TopicPath> {
    let mut parts = key.strip_prefix(PREFIX)?.splitn(3, '/');
    let (_bus, _id, path) = (parts.next()?, parts.next()?, parts.next()?);
    TopicPath::new(&format!("/{path}")).ok()
}

/// Answers queries for `history` on `key`.
pub(crate) async fn serve(
    session: &zenoh::Session,
    key: String,
    history: Arc<History>,
) -> Result<zenoh::query::Queryable<()>> {
    let reply_key = key.clone();
    session
        .declare_queryable(key)
        .allowed_origin(Locality::Remote)
        .callback(move |query| {
            for e in history.snapshot() {
                let header = e.encode_header(Wire {
                    origin: 0,
                    flags: Wire::NOT_IN_RING,
                });
                let sent = query
                    .reply(reply_key.as_str(), e.payload.to_zbytes())
                    .attachment(header)
                    .wait();
                if let Err(e) = sent {
                    tracing::debug!("answering a history query: {e}");
                    return;
                }
            }
        })
        .await
        .map_err(|e| Error::Transport(e.to_string()))
}

/// The kept messages of every publisher in another process matching `pattern`.
pub(crate) async fn fetch(session: &zenoh::Session, pattern: &TopicPattern) -> Vec<Envelope> {
    let replies = match session
        .get(query(pattern))
        .allowed_destination(Locality::Remote)
        .consolidation(zenoh::query::ConsolidationMode::None)
        .timeout(FETCH_TIMEOUT)
        .await
    {
        Ok(replies) => replies,
        Err(e) => {
            tracing::warn!("no history for {pattern}: {e}");
            return Vec::new();
        }
    };
    let mut found = Vec::new();
    while let Ok(reply) = replies.recv_async().await {
        let Ok(sample) = reply.result() else { continue };
        let (Some(topic), Some(header)) =
            (topic_of(sample.key_expr().as_str()), sample.attachment())
        else {
            continue;
        };
        let payload = Payload::from_zbytes(sample.payload().clone());
        match Envelope::decode_header(topic, &header.to_bytes(), payload) {
            Ok((envelope, _)) => found.push(envelope),
            Err(e) => tracing::warn!("a history message dropped: {e}"),
        }
    }
    found
}

/// A joining subscriber's live messages, held back while its history loads so that the
/// queue gets the history first and nothing twice.
#[derive(Default)]
pub(crate) struct Fence(Mutex<Option<Vec<Envelope>>>);

impl Fence {
    /// A fence that holds live messages back until [`open`](Self::open).
    pub(crate) fn closed() -> Arc<Self> {
        Arc::new(Self(Mutex::new(Some(Vec::new()))))
    }

    /// Keeps `envelope` back if the history is still loading; else gives it back.
    pub(crate) fn hold(&self, envelope: Envelope) -> Option<Envelope> {
        match self.0.lock().as_mut() {
            Some(held) => {
                held.push(envelope);
                None
            }
            None => Some(envelope),
        }
    }

    /// Queues `history`, then the live messages held meanwhile that it does not already
    /// hold (a publisher's messages up to the last sequence number its history gave), and
    /// lets live messages through from now on.
    pub(crate) fn open(&self, history: Vec<Envelope>, queue: &BoundedQueue<Envelope>) {
        let mut held = self.0.lock();
        let mut last: HashMap<(TopicPath, Arc<str>), u64> = HashMap::new();
        for e in history {
            let seen = last
                .entry((e.topic.clone(), e.publisher.clone()))
                .or_insert(0);
            *seen = (*seen).max(e.seq);
            queue.push(e);
        }
        for e in held.take().unwrap_or_default() {
            let known = last.get(&(e.topic.clone(), e.publisher.clone()));
            if known.is_none_or(|&seq| e.seq > seq) {
                queue.push(e);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_byte_exact_and_name_their_topic() {
        let topic = TopicPath::new("/behavior/status").unwrap();
        let k = key(0xab, 0x12, &topic);
        assert_eq!(k, "m10/@hist/ab/12/behavior/status");
        assert_eq!(topic_of(&k), Some(topic));
        let all = TopicPattern::new("/behavior/**").unwrap();
        assert_eq!(query(&all), "m10/@hist/*/*/behavior/**");
        assert_eq!(topic_of("m10/@hist/ab/12"), None);
        assert_eq!(topic_of("m10/@data/ab/12/x"), None);
    }

    fn envelope(publisher: &str, seq: u64) -> Envelope {
        Envelope {
            topic: TopicPath::new("/s").unwrap(),
            publisher: Arc::from(publisher),
            timestamp_ns: 0,
            seq,
            encoding: crate::Encoding::Raw,
            payload: Payload::from(vec![]),
        }
    }

    #[test]
    fn a_fence_queues_the_history_first_and_nothing_twice() {
        let fence = Fence::closed();
        let queue = BoundedQueue::new(crate::QueueOptions::default());
        // Live messages come while the history loads: one it also holds, and newer ones.
        for e in [envelope("a", 4), envelope("a", 5), envelope("b", 0)] {
            assert!(fence.hold(e).is_none());
        }
        fence.open(vec![envelope("a", 3), envelope("a", 4)], &queue);
        let got: Vec<(String, u64)> = std::iter::from_fn(|| queue.try_pop())
            .map(|e| (e.publisher.to_string(), e.seq))
            .collect();
        let expected = [("a", 3), ("a", 4), ("a", 5), ("b", 0)].map(|(p, s)| (p.to_string(), s));
        assert_eq!(got, expected);
        assert!(
            fence.hold(envelope("a", 6)).is_some(),
            "open: live messages pass"
        );
    }
}
