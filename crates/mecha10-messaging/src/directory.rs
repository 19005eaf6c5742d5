//! Who listens on the network, from the announcements (liveliness tokens) of Mecha10
//! subscriptions and of the gateways: what a publisher needs to decide where its messages go.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicU64, Ordering};

use parking_lot::Mutex;

use crate::gateway::{ForeignListenerKey, GatewayKey};
use crate::topic::{TopicPath, TopicPattern};
use crate::zenoh_link::unhex;

/// Every Mecha10 subscription on the network, from their liveliness tokens
/// (`m10/@sub/<host>/<bus>/<flags>/<pattern hex>/<id>/<owner hex or ->`, [`SubscriberFlags`]), and the
/// gateways' word on foreign subscribers.
#[derive(Default)]
pub(crate) struct SubscriberDirectory {
    pub(crate) entries: Mutex<HashMap<String, SubscriberAd>>,
    /// Announcement key → the topic a gateway says a foreign subscriber listens to.
    pub(crate) foreign: Mutex<HashMap<String, TopicPath>>,
    /// The gateways' announcement keys.
    pub(crate) gateways: Mutex<HashSet<String>>,
    pub(crate) generation: AtomicU64,
}

pub(crate) struct SubscriberAd {
    pub(crate) host: String,
    pub(crate) bus: u64,
    pub(crate) reads_rings: bool,
    /// It asked for reliable delivery (its announcement's `<rings>` ends in `r`).
    pub(crate) reliable: bool,
    pub(crate) pattern: TopicPattern,
    /// Its node's name, for warnings.
    pub(crate) owner: Option<String>,
}

/// The `<rings>` segment of a subscription's announcement: `1` when it reads this machine's
/// rings, `0` when not, followed by `r` when it asked for reliable delivery. A build that
/// knows only `0`/`1` reads `0r` as "no rings", which holds: reliable subscribers read none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct SubscriberFlags {
    pub(crate) reads_rings: bool,
    pub(crate) reliable: bool,
}

impl SubscriberFlags {
    pub(crate) fn encode(self) -> String {
        format!(
            "{}{}",
            u8::from(self.reads_rings),
            if self.reliable { "r" } else { "" }
        )
    }

    pub(crate) fn decode(segment: &str) -> Self {
        Self {
            reads_rings: segment.starts_with('1'),
            reliable: segment.ends_with('r'),
        }
    }
}

impl SubscriberDirectory {
    pub(crate) fn on_token(&self, sample: &zenoh::sample::Sample) {
        let key = sample.key_expr().as_str().to_string();
        match sample.kind() {
            zenoh::sample::SampleKind::Put => {
                let parts: Vec<&str> = key.split('/').collect();
                let [_, _, host, bus, rings, pattern, _, ref rest @ ..] = parts[..] else {
                    return;
                };
                let (Ok(bus), Some(pattern)) = (
                    u64::from_str_radix(bus, 16),
                    unhex(pattern).and_then(|p| TopicPattern::new(&p).ok()),
                ) else {
                    return;
                };
                let ad = SubscriberAd {
                    host: host.to_string(),
                    bus,
                    reads_rings: SubscriberFlags::decode(rings).reads_rings,
                    reliable: SubscriberFlags::decode(rings).reliable,
                    pattern,
                    owner: rest.first().filter(|o| **o != "-").and_then(|o| unhex(o)),
                };
                self.entries.lock().insert(key, ad);
            }
            zenoh::sample::SampleKind::Delete => {
                self.entries.lock().remove(&key);
            }
        }
        self.generation.fetch_add(1, Ordering::Release);
    }

    pub(crate) fn on_foreign_token(&self, sample: &zenoh::sample::Sample) {
        let key = sample.key_expr().as_str();
        let Some(ad) = ForeignListenerKey::decode(key) else {
            return;
        };
        match sample.kind() {
            zenoh::sample::SampleKind::Put => self.foreign.lock().insert(key.to_owned(), ad.topic),
            zenoh::sample::SampleKind::Delete => self.foreign.lock().remove(key),
        };
        self.generation.fetch_add(1, Ordering::Release);
    }

    pub(crate) fn on_gateway_token(&self, sample: &zenoh::sample::Sample) {
        let key = sample.key_expr().as_str();
        if GatewayKey::decode(key).is_none() {
            return;
        }
        match sample.kind() {
            zenoh::sample::SampleKind::Put => self.gateways.lock().insert(key.to_owned()),
            zenoh::sample::SampleKind::Delete => self.gateways.lock().remove(key),
        };
        self.generation.fetch_add(1, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::SubscriberFlags;

    #[test]
    fn subscriber_flags_are_byte_exact_and_round_trip() {
        for (reads_rings, reliable, text) in [
            (false, false, "0"),
            (true, false, "1"),
            (false, true, "0r"),
            (true, true, "1r"),
        ] {
            let flags = SubscriberFlags {
                reads_rings,
                reliable,
            };
            assert_eq!(flags.encode(), text);
            assert_eq!(SubscriberFlags::decode(text), flags);
        }
    }
}
