//! The liveliness keys Mecha10 processes announce themselves with, one type each, encoded and
//! decoded in one place (the byte-exact tests below fix them).
//!
//! | key | who |
//! |---|---|
//! | `m10/@pub/<host>/<bus>/<topic hex>/<owner>/<id>/<qos>` | a publisher ([`PublicationKey`]) |
//! | `m10/@sub/<host>/<bus>/<flags>/<pattern hex>/<id>/<owner>` | a subscription ([`SubscriptionKey`]) |
//! | `m10/@ring/<host>/<bus>/<topic hex>/<file>` | a publisher's shared-memory ring ([`RingKey`]) |
//!
//! `<bus>` and `<id>` are lowercase hex; `<owner>` is the node's name in hex, or `-` for none.
//! Topics and patterns are hex so that each is one chunk of the key expression. A gateway's
//! keys are in `gateway.rs`, beside the gateway.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::topic::{TopicPath, TopicPattern};

/// A random 64-bit number, different in every call: the ids in announcements and the origin
/// in envelope headers.
pub(crate) fn random_u64() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    h.write_u32(std::process::id());
    h.finish()
}

/// Hex of `s`: topic names and patterns as single key-expression chunks.
pub(crate) fn hex(s: &str) -> String {
    s.bytes().map(|b| format!("{b:02x}")).collect()
}

pub(crate) fn unhex(s: &str) -> Option<String> {
    if s.len() % 2 != 0 {
        return None;
    }
    let bytes: Option<Vec<u8>> = (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok())
        .collect();
    String::from_utf8(bytes?).ok()
}

fn owner_chunk(owner: Option<&str>) -> String {
    match owner {
        Some(o) if !o.is_empty() => hex(o),
        _ => "-".to_owned(),
    }
}

fn owner_of(chunk: &str) -> Option<Option<String>> {
    match chunk {
        "-" => Some(None),
        other => unhex(other).map(Some),
    }
}

fn bus_of(chunk: &str) -> Option<u64> {
    u64::from_str_radix(chunk, 16).ok()
}

/// A publisher's quality of service, the `<qos>` chunk of its announcement: `b` (best effort)
/// or `r` (reliable), then `v` (volatile) or `t` (transient local). For `mecha10 topics list`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct QosFlags {
    pub(crate) reliable: bool,
    pub(crate) transient_local: bool,
}

impl QosFlags {
    fn encode(self) -> String {
        format!(
            "{}{}",
            if self.reliable { 'r' } else { 'b' },
            if self.transient_local { 't' } else { 'v' }
        )
    }

    fn decode(chunk: &str) -> Option<Self> {
        let mut chars = chunk.chars();
        let reliable = match chars.next()? {
            'b' => false,
            'r' => true,
            _ => return None,
        };
        let transient_local = match chars.next()? {
            'v' => false,
            't' => true,
            _ => return None,
        };
        chars.next().is_none().then_some(Self {
            reliable,
            transient_local,
        })
    }
}

/// A publisher's announcement.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct PublicationKey {
    pub(crate) host: String,
    pub(crate) bus: u64,
    pub(crate) topic: TopicPath,
    pub(crate) owner: Option<String>,
    pub(crate) id: u64,
    pub(crate) qos: QosFlags,
}

impl PublicationKey {
    pub(crate) const SPACE: &'static str = "m10/@pub/**";

    pub(crate) fn encode(&self) -> String {
        format!(
            "m10/@pub/{}/{:x}/{}/{}/{:x}/{}",
            self.host,
            self.bus,
            hex(self.topic.as_str()),
            owner_chunk(self.owner.as_deref()),
            self.id,
            self.qos.encode()
        )
    }

    /// Also reads an announcement without the QoS chunk (older builds): best effort,
    /// volatile.
    pub(crate) fn decode(key: &str) -> Option<Self> {
        let parts: Vec<&str> = key.strip_prefix("m10/@pub/")?.split('/').collect();
        let (host, bus, topic, owner, id, qos) = match parts[..] {
            [host, bus, topic, owner, id] => (host, bus, topic, owner, id, QosFlags::default()),
            [host, bus, topic, owner, id, qos] => {
                (host, bus, topic, owner, id, QosFlags::decode(qos)?)
            }
            _ => return None,
        };
        Some(Self {
            host: host.to_owned(),
            bus: bus_of(bus)?,
            topic: TopicPath::new(&unhex(topic)?).ok()?,
            owner: owner_of(owner)?,
            id: bus_of(id)?,
            qos,
        })
    }
}

/// The `<flags>` chunk of a subscription's announcement: `1` when it reads this machine's
/// rings, `0` when not, then `r` when it asked for reliable delivery and `t` when it asked
/// for the publishers' histories (`transient_local`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct SubscriberFlags {
    pub(crate) reads_rings: bool,
    pub(crate) reliable: bool,
    pub(crate) transient_local: bool,
}

impl SubscriberFlags {
    pub(crate) fn encode(self) -> String {
        format!(
            "{}{}{}",
            u8::from(self.reads_rings),
            if self.reliable { "r" } else { "" },
            if self.transient_local { "t" } else { "" }
        )
    }

    pub(crate) fn decode(chunk: &str) -> Self {
        let rest = chunk.get(1..).unwrap_or_default();
        Self {
            reads_rings: chunk.starts_with('1'),
            reliable: rest.contains('r'),
            transient_local: rest.contains('t'),
        }
    }
}

/// A subscription's announcement.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct SubscriptionKey {
    pub(crate) host: String,
    pub(crate) bus: u64,
    pub(crate) flags: SubscriberFlags,
    pub(crate) pattern: TopicPattern,
    pub(crate) id: u64,
    pub(crate) owner: Option<String>,
}

impl SubscriptionKey {
    pub(crate) const SPACE: &'static str = "m10/@sub/**";

    pub(crate) fn encode(&self) -> String {
        format!(
            "m10/@sub/{}/{:x}/{}/{}/{:x}/{}",
            self.host,
            self.bus,
            self.flags.encode(),
            hex(self.pattern.as_str()),
            self.id,
            owner_chunk(self.owner.as_deref())
        )
    }

    /// Also reads an announcement without the owner chunk (older builds).
    pub(crate) fn decode(key: &str) -> Option<Self> {
        let parts: Vec<&str> = key.strip_prefix("m10/@sub/")?.split('/').collect();
        let (host, bus, flags, pattern, id, owner) = match parts[..] {
            [host, bus, flags, pattern, id] => (host, bus, flags, pattern, id, "-"),
            [host, bus, flags, pattern, id, owner] => (host, bus, flags, pattern, id, owner),
            _ => return None,
        };
        Some(Self {
            host: host.to_owned(),
            bus: bus_of(bus)?,
            flags: SubscriberFlags::decode(flags),
            pattern: TopicPattern::new(&unhex(pattern)?).ok()?,
            id: bus_of(id)?,
            owner: owner_of(owner)?,
        })
    }
}

/// A publisher's shared-memory ring, announced to the processes of its machine.
#[derive(Debug, Clone, PartialEq, Eq)]
#[cfg_attr(not(m10_shm), allow(dead_code))]
pub(crate) struct RingKey {
    pub(crate) host: String,
    pub(crate) bus: u64,
    pub(crate) topic: TopicPath,
    /// The ring's file name under `/dev/shm`.
    pub(crate) file: String,
}

#[cfg_attr(not(m10_shm), allow(dead_code))]
impl RingKey {
    /// Every ring on the machine `host`.
    pub(crate) fn space(host: &str) -> String {
        format!("m10/@ring/{host}/**")
    }

    pub(crate) fn encode(&self) -> String {
        format!(
            "m10/@ring/{}/{:x}/{}/{}",
            self.host,
            self.bus,
            hex(self.topic.as_str()),
            self.file
        )
    }

    pub(crate) fn decode(key: &str) -> Option<Self> {
        let parts: Vec<&str> = key.strip_prefix("m10/@ring/")?.split('/').collect();
        let [host, bus, topic, file] = parts[..] else {
            return None;
        };
        Some(Self {
            host: host.to_owned(),
            bus: bus_of(bus)?,
            topic: TopicPath::new(&unhex(topic)?).ok()?,
            file: file.to_owned(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn publication_keys_are_byte_exact_and_round_trip() {
        let key = PublicationKey {
            host: "00ff".into(),
            bus: 0x1f,
            topic: TopicPath::new("/chatter").unwrap(),
            owner: Some("speaker".into()),
            id: 0x9,
            qos: QosFlags {
                reliable: true,
                transient_local: true,
            },
        };
        let text = "m10/@pub/00ff/1f/2f63686174746572/737065616b6572/9/rt";
        assert_eq!(key.encode(), text);
        assert_eq!(PublicationKey::decode(text), Some(key.clone()));
        let anonymous = PublicationKey {
            owner: None,
            qos: QosFlags::default(),
            ..key
        };
        assert_eq!(
            anonymous.encode(),
            "m10/@pub/00ff/1f/2f63686174746572/-/9/bv"
        );
        assert_eq!(
            PublicationKey::decode(&anonymous.encode()),
            Some(anonymous.clone())
        );
        let older = "m10/@pub/00ff/1f/2f63686174746572/-/9";
        assert_eq!(
            PublicationKey::decode(older),
            Some(anonymous),
            "best effort, volatile"
        );
        for bad in [
            "m10/@pub/00ff/1f/2f63",
            "m10/@pub/00ff/zz/2f63686174746572/-/9",
            "m10/@sub/00ff/1f/0/2f63686174746572/9/-",
            "m10/@pub/00ff/1f/6e6f2d736c617368/-/9",
            "m10/@pub/00ff/1f/2f63686174746572/-/9/rx",
            "m10/@pub/00ff/1f/2f63686174746572/-/9/rtt",
        ] {
            assert_eq!(PublicationKey::decode(bad), None, "{bad}");
        }
    }

    #[test]
    fn subscription_keys_are_byte_exact_and_round_trip() {
        let key = SubscriptionKey {
            host: "-".into(),
            bus: 0xab,
            flags: SubscriberFlags {
                reads_rings: false,
                reliable: true,
                transient_local: false,
            },
            pattern: TopicPattern::new("/sensors/*").unwrap(),
            id: 0x10,
            owner: Some("motor".into()),
        };
        let text = "m10/@sub/-/ab/0r/2f73656e736f72732f2a/10/6d6f746f72";
        assert_eq!(key.encode(), text);
        assert_eq!(SubscriptionKey::decode(text), Some(key.clone()));
        let older = "m10/@sub/-/ab/1/2f73656e736f72732f2a/10";
        let read = SubscriptionKey::decode(older).unwrap();
        assert_eq!(
            (read.flags.reads_rings, read.flags.reliable, read.owner),
            (true, false, None)
        );
        assert_eq!(SubscriptionKey::decode("m10/@sub/-/ab/1"), None);
    }

    #[test]
    fn subscriber_flags_are_byte_exact_and_round_trip() {
        for (reads_rings, reliable, transient_local, text) in [
            (false, false, false, "0"),
            (true, false, false, "1"),
            (false, true, false, "0r"),
            (true, true, false, "1r"),
            (false, true, true, "0rt"),
            (false, false, true, "0t"),
        ] {
            let flags = SubscriberFlags {
                reads_rings,
                reliable,
                transient_local,
            };
            assert_eq!(flags.encode(), text);
            assert_eq!(SubscriberFlags::decode(text), flags);
        }
    }

    #[test]
    fn ring_keys_are_byte_exact_and_round_trip() {
        let key = RingKey {
            host: "c0ffee".into(),
            bus: 0x2,
            topic: TopicPath::new("/odom").unwrap(),
            file: "mecha10-41-2-0".into(),
        };
        let text = "m10/@ring/c0ffee/2/2f6f646f6d/mecha10-41-2-0";
        assert_eq!(key.encode(), text);
        assert_eq!(RingKey::decode(text), Some(key));
        assert_eq!(RingKey::space("c0ffee"), "m10/@ring/c0ffee/**");
        assert_eq!(RingKey::decode("m10/@ring/c0ffee/2/2f6f646f6d"), None);
    }
}
