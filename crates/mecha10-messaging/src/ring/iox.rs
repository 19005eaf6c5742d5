//! iceoryx2 in the ring's place, for measuring the two through the same API (issue 12, item
//! 0): built with feature `iceoryx2`, chosen for a process with
//! `MECHA10_SAME_MACHINE=iceoryx2`, and then used by every best-effort publisher and
//! subscriber of the process (reliable ones go through zenoh, as they did before the ring
//! was reliable). Every process of a run must choose the same.
//!
//! Each publisher gets an iceoryx2 publish-subscribe service of `[u8]`, named like the ring
//! file it replaces and announced the same way ([`RingKey`](crate::announce::RingKey)), and an
//! event service of the same name, notified after each send. A sample is the zenoh header
//! (`Envelope::encode_header`, two length bytes first) followed by the payload. A subscriber
//! attaches one iceoryx2 subscriber and one listener per matching publisher; its `recv` waits on
//! the listeners' file descriptors in the tokio runtime, as the ring's `recv` waits on its
//! doorbell, so both are measured with the same wake-up path.
//!
//! Payloads of at least [`SHARED_MEMORY_MIN`] bytes cross without copies: a publisher's
//! [`buffer`](Outlet::buffer) is a loaned sample, sent as it is when no one in this process or
//! on zenoh needs its bytes after the send, and a subscriber lends its received samples
//! (at most [`BORROWED_PER_READER`] at a time, then it copies).

use std::any::Any;
use std::collections::HashMap;
use std::hash::Hasher;
use std::os::fd::{AsRawFd, RawFd};
use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};
use std::sync::Arc;
use std::task::Poll;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut::SampleMut;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use parking_lot::Mutex;
use tokio::io::unix::AsyncFd;

use crate::envelope::{Envelope, Payload, PayloadBuf, SharedBuf, SharedBytes, Wire};
use crate::error::{Error, Result};
use crate::queue::BoundedQueue;
use crate::topic::TopicPath;
use crate::transport::{Outlet, Plan, SHARED_MEMORY_MIN};

type Svc = ipc_threadsafe::Service;

/// The environment variable that chooses iceoryx2 for a process's same-machine transport.
pub(crate) const CHOICE_VAR: &str = "MECHA10_SAME_MACHINE";

/// Samples a subscriber's iceoryx2 queue holds between two drains, as many as a ring's slots;
/// the oldest is overwritten past that, and the loss is counted from the gap in sequence
/// numbers.
const BUFFER: usize = super::segment::SLOTS as usize;

/// Samples one subscriber may hold lent before it copies further ones out.
pub(crate) const BORROWED_PER_READER: usize = 4;

/// Readers one publisher's service admits, as many as a ring's reader slots.
const MAX_READERS: usize = super::segment::MAX_READERS;

/// 0: not decided yet, 1: the ring, 2: iceoryx2.
static CHOICE: AtomicU8 = AtomicU8::new(0);

/// Whether this process chose iceoryx2: by [`use_iceoryx2`], or else with
/// `MECHA10_SAME_MACHINE=iceoryx2`.
pub(crate) fn chosen() -> bool {
    if CHOICE.load(Ordering::Relaxed) == 0 {
        let iox = std::env::var(CHOICE_VAR).is_ok_and(|v| v == "iceoryx2");
        let _ = CHOICE.compare_exchange(0, 1 + u8::from(iox), Ordering::Relaxed, Ordering::Relaxed);
    }
    CHOICE.load(Ordering::Relaxed) == 2
}

/// Chooses iceoryx2 (`true`) or the ring for the buses this process opens from now on, over
/// what `MECHA10_SAME_MACHINE` says. For the benchmark, which measures both in one process.
#[doc(hidden)]
pub fn use_iceoryx2(on: bool) {
    CHOICE.store(1 + u8::from(on), Ordering::Relaxed);
}

/// A process's iceoryx2 node: the owner of its services and ports.
pub(crate) struct IoxNode {
    node: Node<Svc>,
}

fn iox_error(what: &str) -> impl Fn(&dyn std::fmt::Debug) -> Error + '_ {
    move |e| Error::Transport(format!("iceoryx2: {what}: {e:?}"))
}

/// The publisher's identity that zenoh copies carry, computed alike by both ends from the
/// service's name.
fn origin_of(file: &str) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    h.write(file.as_bytes());
    // 0 means "no origin" on the wire.
    h.finish() | 1
}

fn service_name(file: &str) -> Result<ServiceName> {
    ServiceName::new(file).map_err(|e| iox_error("service name")(&e))
}

impl IoxNode {
    pub(crate) fn create() -> Result<IoxNode> {
        let node = NodeBuilder::new()
            // Its defaults, without looking for a configuration file and warning of none.
            .config(&Config::default())
            // Ctrl-C is the node's to handle, not iceoryx2's.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .map_err(|e| iox_error("creating a node")(&e))?;
        Ok(IoxNode { node })
    }

    /// The publishing end for a publisher named `publisher`, as the service `file`; it is
    /// to be announced once made, so that readers find it.
    pub(crate) fn publisher(&self, file: &str, publisher: &str) -> Result<IoxPublisher> {
        let name = service_name(file)?;
        let data = self
            .node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .max_publishers(1)
            .max_subscribers(MAX_READERS)
            .history_size(0)
            .subscriber_max_buffer_size(BUFFER)
            .subscriber_max_borrowed_samples(BORROWED_PER_READER + 1)
            .enable_safe_overflow(true)
            .create()
            .map_err(|e| iox_error("creating a publish-subscribe service")(&e))?;
        let events = self
            .node
            .service_builder(&name)
            .event()
            .max_notifiers(1)
            .max_listeners(MAX_READERS)
            .create()
            .map_err(|e| iox_error("creating an event service")(&e))?;
        let port = data
            .publisher_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(4)
            .create()
            .map_err(|e| iox_error("creating a publisher")(&e))?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| iox_error("creating a notifier")(&e))?;
        Ok(IoxPublisher {
            header_len: Envelope::header_len(publisher),
            origin: origin_of(file),
            port: Mutex::new(port),
            notifier,
            data,
            _events: events,
            token: None,
        })
    }

    /// A subscriber's reading of the publisher whose service is `file`.
    pub(crate) fn attach(&self, file: &str, topic: &TopicPath) -> Result<IoxAttached> {
        let name = service_name(file)?;
        let data = self
            .node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .open()
            .map_err(|e| iox_error("opening a publish-subscribe service")(&e))?;
        let events = self
            .node
            .service_builder(&name)
            .event()
            .open()
            .map_err(|e| iox_error("opening an event service")(&e))?;
        let subscriber = data
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .map_err(|e| iox_error("creating a subscriber")(&e))?;
        let listener = events
            .listener_builder()
            .create()
            .map_err(|e| iox_error("creating a listener")(&e))?;
        // SAFETY: the descriptor stays open as long as the listener, which outlives the
        // registration (`ready` is dropped first, see the field order).
        let ready = unsafe {
            let fd = listener.file_descriptor().native_handle();
            AsyncFd::register_with_interest(Fd(fd), tokio::io::Interest::READABLE)
        }
        .map_err(|e| Error::Transport(e.to_string()))?;
        Ok(IoxAttached {
            ready,
            subscriber,
            listener,
            origin: origin_of(file),
            topic: topic.clone(),
            next_seq: None,
            delivered_up_to: None,
            borrowed: Arc::new(AtomicUsize::new(0)),
            _data: data,
            _events: events,
        })
    }
}

/// A publisher's iceoryx2 ports.
pub(crate) struct IoxPublisher {
    header_len: usize,
    origin: u64,
    port: Mutex<Publisher<Svc, [u8], ()>>,
    notifier: Notifier<Svc>,
    data: publish_subscribe::PortFactory<Svc, [u8], ()>,
    _events: event::PortFactory<Svc>,
    /// Its announcement, held for as long as it publishes.
    pub(super) token: Option<zenoh::liveliness::LivelinessToken>,
}

/// A loaned sample a publisher fills, the header's room first.
struct IoxBuf {
    sample: SampleMut<Svc, [u8], ()>,
    at: usize,
}

impl SharedBuf for IoxBuf {
    fn bytes(&self) -> &[u8] {
        &self.sample.payload()[self.at..]
    }

    fn bytes_mut(&mut self) -> &mut [u8] {
        let at = self.at;
        &mut self.sample.payload_mut()[at..]
    }

    fn into_shared(self: Box<Self>) -> Arc<dyn SharedBytes> {
        let bytes = self.bytes();
        let (ptr, len) = (bytes.as_ptr(), bytes.len());
        Arc::new(IoxLoan {
            sample: Mutex::new(Some(self.sample)),
            at: self.at,
            ptr,
            len,
        })
    }
}

/// A filled loaned sample, as a payload's bytes, until it is sent.
struct IoxLoan {
    sample: Mutex<Option<SampleMut<Svc, [u8], ()>>>,
    at: usize,
    ptr: *const u8,
    len: usize,
}

// SAFETY: `ptr` points into the publisher's data segment, mapped for the life of the
// publisher; the bytes are only read once filled.
unsafe impl Send for IoxLoan {}
unsafe impl Sync for IoxLoan {}

impl SharedBytes for IoxLoan {
    fn bytes(&self) -> &[u8] {
        // SAFETY: see the `Send` impl; the sample is sent (and its memory handed on) only when
        // nothing in this process reads these bytes after the send.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

impl IoxPublisher {
    fn write_header(&self, envelope: &Envelope, into: &mut [u8]) {
        let header = envelope.encode_header(Wire {
            origin: self.origin,
            flags: 0,
        });
        into[..2].copy_from_slice(&(header.len() as u16).to_le_bytes());
        into[2..2 + header.len()].copy_from_slice(&header);
    }

    fn loan(&self, len: usize) -> Result<SampleMut<Svc, [u8], ()>> {
        let sample = self
            .port
            .lock()
            .loan_slice_uninit(2 + self.header_len + len)
            .map_err(|e| iox_error("loaning a sample")(&e))?;
        // SAFETY: shared memory holds initialized bytes: zeros from the kernel when the
        // segment was made, or what an earlier sample left. All of them are overwritten
        // before the sample is sent.
        Ok(unsafe { sample.assume_init() })
    }

    fn send_sample(&self, sample: SampleMut<Svc, [u8], ()>) -> Result<()> {
        sample
            .send()
            .map_err(|e| iox_error("sending a sample")(&e))?;
        self.notifier
            .notify()
            .map_err(|e| iox_error("notifying")(&e))?;
        Ok(())
    }
}

impl Outlet for IoxPublisher {
    fn reach(&self, plan: &mut Plan) {
        plan.same_machine = self.data.dynamic_config().number_of_subscribers() > 0;
        plan.origin = self.origin;
    }

    fn send(&self, envelope: &Envelope, plan: &mut Plan) -> Result<()> {
        if !plan.same_machine {
            return Ok(());
        }
        let only_here = !(plan.local || plan.history || plan.bus || plan.public);
        let own = envelope
            .payload
            .shared()
            .and_then(|s| (s as &dyn Any).downcast_ref::<IoxLoan>());
        if let Some(loan) = own.filter(|_| only_here) {
            if let Some(mut sample) = loan.sample.lock().take() {
                let at = loan.at;
                self.write_header(envelope, &mut sample.payload_mut()[..at]);
                self.send_sample(sample)?;
                plan.in_ring = true;
                return Ok(());
            }
        }
        let payload = envelope.payload.bytes();
        let mut sample = self.loan(payload.len())?;
        let at = 2 + self.header_len;
        self.write_header(envelope, &mut sample.payload_mut()[..at]);
        sample.payload_mut()[at..].copy_from_slice(&payload);
        self.send_sample(sample)?;
        plan.in_ring = true;
        Ok(())
    }

    fn buffer(&self, len: usize) -> Option<PayloadBuf> {
        let sample = self.loan(len).ok()?;
        Some(PayloadBuf::shared(Box::new(IoxBuf {
            sample,
            at: 2 + self.header_len,
        })))
    }
}

/// A raw descriptor owned elsewhere (the listener's), for tokio's readiness.
struct Fd(RawFd);

impl AsRawFd for Fd {
    fn as_raw_fd(&self) -> RawFd {
        self.0
    }
}

/// A subscriber's reading of one publisher. Field order matters: the registration goes
/// before the listener that owns its descriptor.
pub(crate) struct IoxAttached {
    ready: AsyncFd<Fd>,
    subscriber: Subscriber<Svc, [u8], ()>,
    listener: Listener<Svc>,
    pub(super) origin: u64,
    topic: TopicPath,
    next_seq: Option<u64>,
    /// Entries up to this `seq` already came through zenoh.
    pub(super) delivered_up_to: Option<u64>,
    borrowed: Arc<AtomicUsize>,
    _data: publish_subscribe::PortFactory<Svc, [u8], ()>,
    _events: event::PortFactory<Svc>,
}

/// A received sample lent as a payload's bytes.
struct IoxSample {
    sample: Sample<Svc, [u8], ()>,
    at: usize,
    borrowed: Arc<AtomicUsize>,
}

// SAFETY: the thread-safe service's sample may be read from any thread; it is only read.
unsafe impl Send for IoxSample {}
unsafe impl Sync for IoxSample {}

impl SharedBytes for IoxSample {
    fn bytes(&self) -> &[u8] {
        &self.sample.payload()[self.at..]
    }
}

impl Drop for IoxSample {
    fn drop(&mut self) {
        self.borrowed.fetch_sub(1, Ordering::Relaxed);
    }
}

impl IoxAttached {
    /// Moves every received sample into `queue`; returns how many.
    pub(super) fn drain(&mut self, queue: &BoundedQueue<Envelope>) -> usize {
        let mut moved = 0;
        loop {
            let sample = match self.subscriber.receive() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(e) => {
                    tracing::warn!(topic = %self.topic, "iceoryx2 receive: {e:?}");
                    break;
                }
            };
            let Some(envelope) = self.envelope(sample) else {
                queue.count_dropped(1);
                continue;
            };
            if let Some(expected) = self.next_seq {
                // The subscriber's iceoryx2 queue overwrote what it could not hold.
                queue.count_dropped(envelope.seq.saturating_sub(expected));
            }
            self.next_seq = Some(envelope.seq + 1);
            if self
                .delivered_up_to
                .is_some_and(|up_to| envelope.seq <= up_to)
            {
                continue;
            }
            queue.push(envelope);
            moved += 1;
        }
        moved
    }

    fn envelope(&self, sample: Sample<Svc, [u8], ()>) -> Option<Envelope> {
        let bytes = sample.payload();
        let header_len = u16::from_le_bytes([*bytes.first()?, *bytes.get(1)?]) as usize;
        let at = 2 + header_len;
        let header = bytes.get(2..at)?.to_vec();
        let payload_len = bytes.len() - at;
        let payload = if payload_len >= SHARED_MEMORY_MIN
            && self.borrowed.load(Ordering::Relaxed) < BORROWED_PER_READER
        {
            self.borrowed.fetch_add(1, Ordering::Relaxed);
            Payload::from_shared(Arc::new(IoxSample {
                sample,
                at,
                borrowed: self.borrowed.clone(),
            }))
        } else {
            Payload::from(&bytes[at..])
        };
        let (envelope, _) = Envelope::decode_header(self.topic.clone(), &header, payload).ok()?;
        Some(envelope)
    }

    /// Ready when the publisher notified; consumes the notifications.
    pub(super) fn poll_notified(&self, cx: &mut std::task::Context<'_>) -> Poll<()> {
        match self.ready.poll_read_ready(cx) {
            Poll::Ready(Ok(mut guard)) => {
                let _ = self.listener.try_wait(|_| {});
                // Cleared only if nothing arrived since readiness was reported.
                guard.clear_ready();
                Poll::Ready(())
            }
            Poll::Ready(Err(_)) => Poll::Ready(()),
            Poll::Pending => Poll::Pending,
        }
    }
}

/// Waits until any of `attached` is notified.
pub(super) async fn any_notified(attached: &Mutex<HashMap<String, IoxAttached>>) {
    std::future::poll_fn(|cx| {
        let attached = attached.lock();
        let mut ready = false;
        for a in attached.values() {
            ready |= a.poll_notified(cx).is_ready();
        }
        if ready {
            Poll::Ready(())
        } else {
            Poll::Pending
        }
    })
    .await
}
