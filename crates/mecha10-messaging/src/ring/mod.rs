//! The same-machine transport: messages between processes of one machine go through a
//! publisher's shared-memory ring instead of through zenoh.
//!
//! zenoh stays the control plane and the path to other machines. Each publisher announces its
//! ring with a liveliness token ([`RingKey`]); subscribers on the
//! same host attach to the rings of matching topics and read them when the subscriber asks
//! for its next message. Each subscription also announces itself
//! ([`SubscriptionKey`](crate::announce::SubscriptionKey)), so a publisher knows whether anyone needs
//! the zenoh copy of a message: a subscriber on another machine, one without shared memory, or
//! a zenoh subscriber that is not Mecha10's. When nobody does, a message costs one slot write
//! and, if a reader sleeps, one doorbell datagram.
//!
//! Subscribers that get a publisher's messages from its ring ignore that publisher's zenoh
//! copies (the envelope header names its origin), so nothing arrives twice.
//!
//! Where things are: `segment` lays out the shared memory (a ring of slots, pools of chunks);
//! `protocol` is the seqlock over the slots and the pin protocol over the chunks, both written
//! once and model-checked with `loom`; `publisher` and `reader` are the two ends of a ring;
//! `flow` is how a reliable writer waits for its reliable readers; `lease` is who holds a
//! chunk inside this process.

mod flow;
mod lease;
mod protocol;
mod publisher;
mod reader;
mod segment;
#[cfg(test)]
mod tests;
mod truncation;

use std::collections::HashMap;
use std::hash::Hasher;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Weak};

use parking_lot::Mutex;

use crate::announce::random_u64;
use crate::announce::RingKey;
use crate::envelope::Envelope;
use crate::error::{Error, Result};
use crate::queue::BoundedQueue;
use crate::topic::{TopicPath, TopicPattern};
use segment::Ring;

pub(crate) use publisher::RingPublisher;
pub(crate) use reader::RingReader;
pub(crate) use segment::remove_orphans;

/// What "the same machine" means for shared memory: the same kernel (boot id), the same
/// `/dev/shm` (containers with their own have a different device or inode), the same
/// network namespace, which scopes the abstract sockets readers sleep on, and the same pid
/// namespace: a ring's owner and readers are told alive from dead by pid, and a pid from
/// another namespace would look dead, its pins cleared and its files removed under it.
pub(crate) fn host_id() -> Option<String> {
    use std::os::unix::fs::MetadataExt;
    let boot = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").ok()?;
    let shm = std::fs::metadata(segment::shm_dir()).ok()?;
    let net = std::fs::metadata("/proc/self/ns/net").ok()?;
    let pids = std::fs::metadata("/proc/self/ns/pid").ok()?;
    let mut h = std::collections::hash_map::DefaultHasher::new();
    h.write(boot.trim().as_bytes());
    h.write_u64(shm.dev());
    h.write_u64(shm.ino());
    h.write_u64(net.dev());
    h.write_u64(net.ino());
    h.write_u64(pids.dev());
    h.write_u64(pids.ino());
    Some(format!("{:016x}", h.finish()))
}

/// This process's rings: the ones its publishers write and the ones its subscribers read.
pub(crate) struct LocalRings {
    host: String,
    bus: u64,
    session: zenoh::Session,
    files: AtomicU64,
    pool_bytes: usize,
    shared: Arc<Shared>,
    _announcements: zenoh::pubsub::Subscriber<()>,
}

#[derive(Default)]
struct Shared {
    bus: u64,
    /// Rings announced on this machine by other buses: file name to topic.
    rings: Mutex<HashMap<String, TopicPath>>,
    readers: Mutex<Vec<Weak<RingReader>>>,
}

impl LocalRings {
    /// Starts watching for the rings of `host` (this machine's [`host_id`]), announced on
    /// `session`.
    pub(crate) async fn start(
        session: &zenoh::Session,
        bus: u64,
        pool_bytes: usize,
        host: String,
    ) -> Result<LocalRings> {
        let removed = remove_orphans();
        if removed > 0 {
            tracing::debug!("removed {removed} shared-memory files of processes that died");
        }
        let shared = Arc::new(Shared {
            bus,
            ..Default::default()
        });
        let watcher = shared.clone();
        let announcements = session
            .liveliness()
            .declare_subscriber(RingKey::space(&host))
            .history(true)
            .callback(move |sample| watcher.on_announcement(&sample))
            .await
            .map_err(|e| Error::Transport(e.to_string()))?;
        Ok(LocalRings {
            host,
            bus,
            session: session.clone(),
            files: AtomicU64::new(0),
            pool_bytes,
            shared,
            _announcements: announcements,
        })
    }

    /// A ring for a publisher named `publisher` on `topic`, announced to the machine. A
    /// `reliable` one waits for its reliable readers rather than lap them.
    pub(crate) async fn publisher(
        &self,
        topic: &TopicPath,
        publisher: &str,
        reliable: bool,
    ) -> Result<RingPublisher> {
        let file = format!(
            "mecha10-{}-{:x}-{}",
            std::process::id(),
            self.bus,
            self.files.fetch_add(1, Ordering::Relaxed)
        );
        let origin = random_u64();
        let bell = random_u64();
        let ring = Ring::create(&file, origin, publisher, bell)?;
        let flow = reliable.then(|| flow::Flow::new(bell, topic, publisher));
        let token = self
            .session
            .liveliness()
            .declare_token(
                RingKey {
                    host: self.host.clone(),
                    bus: self.bus,
                    topic: topic.clone(),
                    file: file.clone(),
                }
                .encode(),
            )
            .await
            .map_err(|e| Error::Transport(e.to_string()))?;
        Ok(RingPublisher::new(
            ring,
            origin,
            self.pool_bytes,
            token,
            flow,
        ))
    }

    /// Feeds `queue` from every ring on this machine whose topic `pattern` matches, now and
    /// as they appear, until the returned reader is dropped; `None` when it has no doorbell.
    /// A `reliable` reader is waited for by reliable writers.
    pub(crate) fn reader(
        &self,
        pattern: &TopicPattern,
        queue: Arc<BoundedQueue<Envelope>>,
        reliable: bool,
    ) -> Option<Arc<RingReader>> {
        let reader = Arc::new(RingReader::new(pattern, queue, reliable)?);
        {
            let mut readers = self.shared.readers.lock();
            readers.retain(|r| r.strong_count() > 0);
            readers.push(Arc::downgrade(&reader));
        }
        let rings: Vec<(String, TopicPath)> = self
            .shared
            .rings
            .lock()
            .iter()
            .map(|(f, t)| (f.clone(), t.clone()))
            .collect();
        for (file, topic) in rings {
            if reader.pattern.matches(&topic) {
                reader.attach(&file, &topic);
            }
        }
        Some(reader)
    }
}

impl Shared {
    fn on_announcement(&self, sample: &zenoh::sample::Sample) {
        let Some(RingKey {
            bus, topic, file, ..
        }) = RingKey::decode(sample.key_expr().as_str())
        else {
            return;
        };
        if bus == self.bus {
            return;
        }
        let file = file.as_str();
        let readers: Vec<Arc<RingReader>> = self
            .readers
            .lock()
            .iter()
            .filter_map(Weak::upgrade)
            .collect();
        match sample.kind() {
            zenoh::sample::SampleKind::Put => {
                self.rings.lock().insert(file.to_string(), topic.clone());
                for reader in readers {
                    if reader.pattern.matches(&topic) {
                        reader.attach(file, &topic);
                    }
                }
            }
            zenoh::sample::SampleKind::Delete => {
                self.rings.lock().remove(file);
                for reader in readers {
                    reader.detach(file);
                }
            }
        }
    }
}
