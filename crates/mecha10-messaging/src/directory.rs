//! Who listens on the network, from the announcements (liveliness tokens) of Mecha10
//! subscriptions and of the gateways: what a publisher needs to decide where its messages go.

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicU64, Ordering};

use parking_lot::Mutex;

use crate::announce::SubscriptionKey;
use crate::gateway::{ForeignListenerKey, GatewayKey};
use crate::topic::{TopicPath, TopicPattern};

/// Every Mecha10 subscription on the network, from their liveliness tokens
/// ([`SubscriptionKey`]), and the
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

impl SubscriberDirectory {
    pub(crate) fn on_token(&self, sample: &zenoh::sample::Sample) {
        let key = sample.key_expr().as_str().to_string();
        match sample.kind() {
            zenoh::sample::SampleKind::Put => {
                let Some(announced) = SubscriptionKey::decode(&key) else {
                    return;
                };
                let ad = SubscriberAd {
                    host: announced.host,
                    bus: announced.bus,
                    reads_rings: announced.flags.reads_rings,
                    reliable: announced.flags.reliable,
                    pattern: announced.pattern,
                    owner: announced.owner,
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
