//! The transports a publication leaves by, and the one step that decides which it takes.
//!
//! A publisher has one [`Outlet`] per transport, in a fixed order: the same-machine ring
//! (processes of this machine), zenoh (other machines, and programs that are not Mecha10),
//! then this process's own subscribers. For each message the [`Fanout`] first asks every
//! outlet whom it reaches ([`Outlet::reach`]), once, into a [`Plan`]; then it hands the message
//! to each outlet with that plan ([`Outlet::send`]), and no outlet looks again. An outlet
//! notes in the plan what it did, for the ones after it: zenoh sends the copy Mecha10
//! subscribers of this machine would have read from the ring when the ring could not carry
//! it; the in-process outlet lists the reliable subscribers with no room, which the publisher
//! then waits for.
//!
//! Following one message: `Publisher::publish` (`bus.rs`) → [`Fanout::send`] (here) → the
//! ring (`ring/publisher.rs`), zenoh (`zenoh_link.rs`) and this process's queues
//! (`router.rs`) → the subscriber's queue (`queue.rs`), or for the ring its reader
//! (`ring/reader.rs`) → `Subscription::recv` (`bus.rs`).

use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::envelope::{Envelope, PayloadBuf};
use crate::error::Result;
use crate::queue::BoundedQueue;

/// Payloads smaller than this get heap buffers: a ring copies them into its slot anyway (up
/// to 960 bytes), and shared memory would cost a chunk or zenoh's allocator per message. A
/// 64 KiB chunk per 8-byte message also ran the ring's pool dry in bursts.
pub(crate) const SHARED_MEMORY_MIN: usize = 1024;

/// A reliable subscriber in this process whose queue had no room: its queue and its owner.
pub(crate) type Waiting = (Arc<BoundedQueue<Envelope>>, Arc<str>);

/// Whom one message goes to, decided once by [`Fanout::plan`], and what each outlet did with
/// it.
#[derive(Default)]
pub(crate) struct Plan {
    /// Subscribers in this process match the topic.
    pub(crate) local: bool,
    /// The publisher keeps a `transient_local` history, which every message must reach.
    pub(crate) history: bool,
    /// Subscribers of other processes on this machine read the publisher's ring.
    pub(crate) same_machine: bool,
    /// Mecha10 subscribers need zenoh's copy on the bus key: on other machines, without
    /// shared memory, reliable ones, or matched by zenoh before their announcement came.
    pub(crate) bus: bool,
    /// Subscribers that are not Mecha10 listen on the topic's public key.
    pub(crate) public: bool,
    /// Set by the same-machine outlet: it carried the message to its readers.
    pub(crate) in_ring: bool,
    /// The origin zenoh's copies carry, so a ring reader can tell them apart.
    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) origin: u64,
    /// Set by the zenoh outlet: it sent a copy.
    pub(crate) networked: bool,
    /// Set by the in-process outlet: reliable subscribers with no room.
    pub(crate) full: Vec<Waiting>,
}

impl Plan {
    /// Whether nobody receives the message: then it need not even be encoded.
    pub(crate) fn is_empty(&self) -> bool {
        !(self.local || self.history || self.same_machine || self.bus || self.public)
    }

    /// Whether a subscriber could receive the message (a history is not one).
    pub(crate) fn has_audience(&self) -> bool {
        self.local || self.same_machine || self.bus || self.public
    }
}

/// A publisher's end of one transport.
pub(crate) trait Outlet: Send + Sync {
    /// Notes in `plan` whom this transport would carry a message to now.
    fn reach(&self, plan: &mut Plan);

    /// Carries `envelope` to this transport's part of `plan`, and notes what it did.
    fn send(&self, envelope: &Envelope, plan: &mut Plan) -> Result<()>;

    /// Whether a subscriber this transport knows of is matched on every path it reads, as a
    /// first message needs: `plan` is a fresh [`Fanout::plan`].
    fn matched(&self, plan: &Plan) -> bool {
        let _ = plan;
        false
    }

    /// A buffer of `len` bytes in this transport's shared memory, if it has some free.
    fn buffer(&self, len: usize) -> Option<PayloadBuf> {
        let _ = len;
        None
    }

    /// For a reliable publisher, before a send: when the transport cannot take a message
    /// now without losing one a reliable subscriber has yet to read, a wait (at most
    /// `max_block`) for room. `None` when it can.
    fn room(&self, max_block: Duration) -> Option<Pin<Box<dyn Future<Output = ()> + Send + '_>>> {
        let _ = max_block;
        None
    }
}

/// A publisher's outlets, in the order they send.
pub(crate) struct Fanout {
    outlets: Vec<Box<dyn Outlet>>,
    via_ring: AtomicU64,
    via_network: AtomicU64,
}

impl Fanout {
    /// `outlets` in sending order: the same-machine one before zenoh, which reads what it
    /// did; the in-process one last, as only it may leave the publisher something to await.
    pub(crate) fn new(outlets: Vec<Box<dyn Outlet>>) -> Fanout {
        Fanout {
            outlets,
            via_ring: AtomicU64::new(0),
            via_network: AtomicU64::new(0),
        }
    }

    /// Whom a message published now would reach.
    pub(crate) fn plan(&self) -> Plan {
        let mut plan = Plan::default();
        for outlet in &self.outlets {
            outlet.reach(&mut plan);
        }
        plan
    }

    /// Sends `envelope` by every outlet as `plan` (from [`plan`](Fanout::plan)) says; what is
    /// left to await is in `plan.full`.
    pub(crate) fn send(&self, envelope: &Envelope, plan: &mut Plan) -> Result<()> {
        for outlet in &self.outlets {
            outlet.send(envelope, plan)?;
        }
        if plan.in_ring {
            self.via_ring.fetch_add(1, Ordering::Relaxed);
        }
        if plan.networked {
            self.via_network.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    }

    /// Waits until every outlet has room for a reliable message, each at most `max_block`.
    pub(crate) async fn room(&self, max_block: Duration) {
        for outlet in &self.outlets {
            if let Some(wait) = outlet.room(max_block) {
                wait.await;
            }
        }
    }

    /// Whether a first message would reach a subscriber on every path it reads.
    pub(crate) fn matched(&self) -> bool {
        let plan = self.plan();
        plan.local || self.outlets.iter().any(|o| o.matched(&plan))
    }

    /// A buffer in the first outlet's shared memory that has one free; none for a payload
    /// under [`SHARED_MEMORY_MIN`].
    pub(crate) fn buffer(&self, len: usize) -> Option<PayloadBuf> {
        if len < SHARED_MEMORY_MIN {
            return None;
        }
        self.outlets.iter().find_map(|o| o.buffer(len))
    }

    /// Messages sent so far: (to readers of the ring, through zenoh).
    pub(crate) fn counts(&self) -> (u64, u64) {
        (
            self.via_ring.load(Ordering::Relaxed),
            self.via_network.load(Ordering::Relaxed),
        )
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;
    use crate::envelope::{Encoding, Payload};
    use crate::topic::TopicPath;

    /// An outlet that reaches what it is told and records what it saw.
    struct Probe {
        reaches: fn(&mut Plan),
        does: fn(&mut Plan),
        seen: Arc<Mutex<Vec<String>>>,
        name: &'static str,
    }

    impl Outlet for Probe {
        fn reach(&self, plan: &mut Plan) {
            self.seen
                .lock()
                .unwrap()
                .push(format!("reach {}", self.name));
            (self.reaches)(plan);
        }

        fn send(&self, _: &Envelope, plan: &mut Plan) -> Result<()> {
            self.seen.lock().unwrap().push(format!(
                "send {} in_ring={} bus={}",
                self.name, plan.in_ring, plan.bus
            ));
            (self.does)(plan);
            Ok(())
        }
    }

    fn envelope() -> Envelope {
        Envelope {
            topic: TopicPath::new("/t").unwrap(),
            publisher: Arc::from("p"),
            timestamp_ns: 0,
            seq: 0,
            encoding: Encoding::Raw,
            payload: Payload::from(vec![1u8]),
        }
    }

    #[test]
    fn the_audience_is_asked_once_and_each_outlet_sees_what_the_ones_before_did() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let probe = |name, reaches, does| -> Box<dyn Outlet> {
            Box::new(Probe {
                reaches,
                does,
                seen: seen.clone(),
                name,
            })
        };
        let fanout = Fanout::new(vec![
            probe("ring", |p| p.same_machine = true, |p| p.in_ring = true),
            probe("zenoh", |p| p.bus = true, |p| p.networked = true),
            probe("local", |_| {}, |_| {}),
        ]);
        let mut plan = fanout.plan();
        assert!(!plan.is_empty() && plan.has_audience());
        fanout.send(&envelope(), &mut plan).unwrap();
        assert_eq!(
            *seen.lock().unwrap(),
            [
                "reach ring",
                "reach zenoh",
                "reach local",
                "send ring in_ring=false bus=true",
                "send zenoh in_ring=true bus=true",
                "send local in_ring=true bus=true",
            ]
        );
        assert_eq!(fanout.counts(), (1, 1));
    }

    #[test]
    fn a_history_needs_the_message_though_nobody_receives_it() {
        let plan = Plan {
            history: true,
            ..Plan::default()
        };
        assert!(!plan.is_empty());
        assert!(!plan.has_audience());
        assert!(Plan::default().is_empty());
    }
}
