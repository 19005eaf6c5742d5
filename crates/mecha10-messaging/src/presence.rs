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
}

#[cfg(feature = "zenoh")]
impl Presence {
    /// `m10/@pub/<host>/<bus>/<topic hex>/<owner>/<id>` or
    /// `m10/@sub/<host>/<bus>/<rings>/<pattern hex>/<id>/<owner>`.
    pub(crate) fn parse(direction: Direction, key: &str) -> Option<Presence> {
        let parts: Vec<&str> = key.split('/').collect();
        let (host, bus, topic, owner) = match (direction, &parts[..]) {
            (Direction::Publishes, [_, _, host, bus, topic, owner, _]) => {
                (host, bus, topic, Some(*owner))
            }
            (Direction::Subscribes, [_, _, host, bus, _, pattern, _, rest @ ..]) => {
                (host, bus, pattern, rest.first().copied())
            }
            _ => return None,
        };
        Some(Presence {
            topic: crate::zenoh_link::unhex(topic)?,
            direction,
            node: owner
                .filter(|o| *o != "-")
                .and_then(crate::zenoh_link::unhex),
            host: (*host).to_owned(),
            bus: u64::from_str_radix(bus, 16).ok()?,
        })
    }
}
