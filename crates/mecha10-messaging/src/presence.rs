//! What the network says is there: Mecha10's publishers and subscriptions, from the liveliness
//! tokens each declares, for `mecha10 topics list` and viewers.

/// Whether a [`Presence`] publishes or subscribes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Direction {
    /// A publisher of one topic.
    Publishes,
    /// A subscription to a topic or a pattern.
    Subscribes,
}

/// A publisher or a subscription somewhere on the network, as its announcement says.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Presence {
    /// The topic, or a subscription's pattern.
    pub topic: String,
    /// Publishes or subscribes.
    pub direction: Direction,
    /// The node it belongs to; `None` when it was declared without one (a tool, a test).
    pub node: Option<String>,
    /// The machine's identity (`-` where shared memory is off).
    pub host: String,
    /// The bus (process) it belongs to.
    pub bus: u64,
    /// Whether it publishes or asked for delivery reliably.
    pub reliability: crate::Reliability,
    /// Whether it keeps a history for late subscribers, or asked for one.
    pub durability: crate::Durability,
}

#[cfg(feature = "zenoh")]
impl Presence {
    /// A publisher's ([`PublicationKey`](crate::announce::PublicationKey)) or a
    /// subscription's ([`SubscriptionKey`](crate::announce::SubscriptionKey)) announcement.
    pub(crate) fn parse(direction: Direction, key: &str) -> Option<Presence> {
        let (topic, node, host, bus, reliable, transient_local) = match direction {
            Direction::Publishes => {
                let k = crate::announce::PublicationKey::decode(key)?;
                let q = k.qos;
                let topic = k.topic.to_string();
                (topic, k.owner, k.host, k.bus, q.reliable, q.transient_local)
            }
            Direction::Subscribes => {
                let k = crate::announce::SubscriptionKey::decode(key)?;
                let f = k.flags;
                let pattern = k.pattern.to_string();
                (
                    pattern,
                    k.owner,
                    k.host,
                    k.bus,
                    f.reliable,
                    f.transient_local,
                )
            }
        };
        Some(Presence {
            topic,
            direction,
            node,
            host,
            bus,
            reliability: if reliable {
                crate::Reliability::Reliable
            } else {
                crate::Reliability::BestEffort
            },
            durability: if transient_local {
                crate::Durability::TransientLocal
            } else {
                crate::Durability::Volatile
            },
        })
    }
}
