//! iceoryx2, the peer for the same-machine transport (issue 12, item 0), used as its
//! event-driven examples use it: a publish-subscribe service of `[u8]` carries the data, and an
//! event service of the same name wakes the subscriber. The subscriber (the peer process) is a
//! thread blocked in `Listener::timed_wait`; the publisher (this process, a plain thread) loans
//! each message from its shared-memory data segment, fills it in place, sends it and notifies.
//!
//! Every case runs in an iceoryx2 domain of its own ([`Domain`]: its own file prefix in
//! `/dev/shm` and its own root directory), so runs cannot meet and the case can remove all of
//! it afterwards: the publisher creates both services and the peer opens them; the last node to
//! drop a service removes its files; dead nodes' files (a peer its guard killed) go with
//! `Node::try_cleanup_dead_nodes`; and what is left after that (the domain's node counter, the
//! one file iceoryx2 keeps on purpose) is removed by this module, once no process of the
//! domain runs, and reported.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use iceoryx2::prelude::*;
use mecha10_messaging::wall_clock_ns;
use serde_json::{json, Value};

use crate::peer_process::{ready, PeerProcess};
use crate::timestamped_frame::{stamp_header, Arrivals};

/// The peer gives up after this long without a sample.
const IDLE_LIMIT: Duration = Duration::from_secs(5);

/// Where iceoryx2 keeps its shared memory.
const SHM_DIR: &str = "/dev/shm";

/// Every case's one service name; its [`Domain`] keeps it apart from other cases' and runs'.
pub(crate) const SERVICE: &str = "mecha10-bench/pubsub";

/// An iceoryx2 domain of this benchmark: one case of one run, named by the publisher's pid and
/// the payload size, passed to the peer as its endpoint.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Domain(String);

impl Domain {
    fn for_case(size: usize) -> Self {
        Self(format!("m10b-{}-{size}", std::process::id()))
    }

    /// The domain of another case of this run, e.g. `burst` of 4096-byte messages.
    pub(crate) fn for_tagged_case(tag: &str, size: usize) -> Self {
        Self(format!("m10b-{}-{tag}-{size}", std::process::id()))
    }

    /// Its name, as passed to a peer process.
    pub(crate) fn name(&self) -> &str {
        &self.0
    }

    /// The domain a `/dev/shm` file or a root directory's name belongs to, if it is one of ours.
    fn of_file(name: &str) -> Option<Self> {
        let rest = name
            .strip_prefix("iox2_")
            .or_else(|| name.strip_prefix("iceoryx2-"))?;
        let domain = rest.split('_').next()?;
        Self::parse(domain).ok()
    }

    /// The pid of the benchmark process the domain was made for.
    fn pid(&self) -> Option<u32> {
        self.0
            .strip_prefix("m10b-")?
            .split('-')
            .next()?
            .parse()
            .ok()
    }

    pub(crate) fn parse(endpoint: &str) -> Result<Self> {
        let ok = endpoint.starts_with("m10b-")
            && endpoint
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-');
        anyhow::ensure!(ok, "not an iceoryx2 domain of this benchmark: {endpoint:?}");
        Ok(Self(endpoint.to_string()))
    }

    /// What starts the name of each of the domain's files in `/dev/shm`.
    pub(crate) fn prefix(&self) -> String {
        format!("iox2_{}_", self.0)
    }

    /// The directory of its nodes' and services' descriptions.
    pub(crate) fn root(&self) -> PathBuf {
        PathBuf::from(format!("/tmp/iceoryx2-{}/", self.0))
    }

    pub(crate) fn config(&self) -> Result<Config> {
        let mut config = Config::default();
        config.global.prefix = FileName::new(self.prefix().as_bytes())
            .map_err(|e| anyhow::anyhow!("iceoryx2 prefix {:?}: {e:?}", self.prefix()))?;
        let root = self.root();
        let root = root.to_string_lossy();
        config.global.set_root_path(
            &Path::new(root.as_bytes())
                .map_err(|e| anyhow::anyhow!("iceoryx2 root {root:?}: {e:?}"))?,
        );
        Ok(config)
    }

    pub(crate) fn node(&self, config: &Config) -> Result<Node<ipc::Service>> {
        NodeBuilder::new()
            .config(config)
            // Left to the default, iceoryx2 would catch Ctrl-C, and this benchmark never asks it.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .context("creating an iceoryx2 node")
    }

    /// The names of the domain's files in `/dev/shm`.
    fn shm_files(&self) -> Vec<String> {
        let prefix = self.prefix();
        let Ok(dir) = std::fs::read_dir(SHM_DIR) else {
            return Vec::new();
        };
        let mut names: Vec<String> = dir
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| name.starts_with(&prefix))
            .collect();
        names.sort();
        names
    }

    /// Removes what is left of the domain once none of its processes runs (`node` is the last
    /// one, and the peer has been reaped), and returns the names of the files iceoryx2 itself
    /// left in `/dev/shm`: its node counter, which it keeps on purpose, and nothing else.
    pub(crate) fn remove(&self, node: Node<ipc::Service>) -> Result<Vec<String>> {
        node.try_cleanup_dead_nodes();
        drop(node);
        self.remove_files()
    }

    /// Removes every file of the domain, in `/dev/shm` and its root directory, and returns the
    /// names it removed from `/dev/shm`; only once no process of the domain runs.
    pub(crate) fn remove_files(&self) -> Result<Vec<String>> {
        let left = self.shm_files();
        for name in &left {
            let path = std::path::Path::new(SHM_DIR).join(name);
            std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
        }
        match std::fs::remove_dir_all(self.root()) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(e).with_context(|| format!("removing {}", self.root().display()))
            }
            _ => Ok(left),
        }
    }
}

/// One case's two services: the publish-subscribe one and its event one.
pub(crate) type Services = (
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], ()>,
    iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
);

/// A sending process's ports: a publisher of slices up to `size` bytes, and its notifier.
pub(crate) type Sender = (
    iceoryx2::port::publisher::Publisher<ipc::Service, [u8], ()>,
    iceoryx2::port::notifier::Notifier<ipc::Service>,
);

/// A receiving process's ports: a subscriber, and the listener it sleeps in.
pub(crate) type Receiver = (
    iceoryx2::port::subscriber::Subscriber<ipc::Service, [u8], ()>,
    iceoryx2::port::listener::Listener<ipc::Service>,
);

/// A case's two services, created for one publisher and one subscriber whose queue holds
/// `buffer` samples, with no history and one sample borrowed at a time.
pub(crate) fn create_services(node: &Node<ipc::Service>, buffer: usize) -> Result<Services> {
    let name = ServiceName::new(SERVICE).context("iceoryx2 service name")?;
    let data = node
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(buffer)
        .subscriber_max_borrowed_samples(1)
        .create()
        .context("creating the iceoryx2 publish-subscribe service")?;
    let event = node
        .service_builder(&name)
        .event()
        .max_notifiers(1)
        .max_listeners(1)
        .create()
        .context("creating the iceoryx2 event service")?;
    Ok((data, event))
}

/// The two services another process of the case created.
pub(crate) fn open_services(node: &Node<ipc::Service>) -> Result<Services> {
    let name = ServiceName::new(SERVICE).context("iceoryx2 service name")?;
    let data = node
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .open()
        .context("opening the iceoryx2 publish-subscribe service")?;
    let event = node
        .service_builder(&name)
        .event()
        .open()
        .context("opening the iceoryx2 event service")?;
    Ok((data, event))
}

/// The sender's ports on `services`.
pub(crate) fn sender((data, event): &Services, size: usize) -> Result<Sender> {
    let publisher = data
        .publisher_builder()
        .initial_max_slice_len(size)
        .create()
        .context("creating the iceoryx2 publisher")?;
    let notifier = event
        .notifier_builder()
        .create()
        .context("creating the iceoryx2 notifier")?;
    Ok((publisher, notifier))
}

/// The receiver's ports on `services`.
pub(crate) fn receiver((data, event): &Services) -> Result<Receiver> {
    let subscriber = data
        .subscriber_builder()
        .create()
        .context("creating the iceoryx2 subscriber")?;
    let listener = event
        .listener_builder()
        .create()
        .context("creating the iceoryx2 listener")?;
    Ok((subscriber, listener))
}

/// Removes the domains of benchmark runs that died without removing their own (a run killed
/// during an iceoryx2 case), and returns how many it removed. A domain's pid names the run's
/// parent, whose peer exits with it.
pub(crate) fn remove_domains_of_dead_runs() -> Result<usize> {
    let mut dead = std::collections::BTreeSet::new();
    for dir in [SHM_DIR, "/tmp"] {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        for entry in entries.filter_map(|e| e.ok()) {
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(domain) = Domain::of_file(&name) {
                let alive = domain
                    .pid()
                    .is_some_and(|pid| std::path::Path::new(&format!("/proc/{pid}")).exists());
                if !alive {
                    dead.insert(domain.0);
                }
            }
        }
    }
    for domain in &dead {
        Domain(domain.clone()).remove_files()?;
    }
    Ok(dead.len())
}

/// Subscriber buffer: room for a burst at 2 kHz, but only a few 4 MB frames, since the
/// publisher's data segment holds every frame a subscriber may keep.
fn buffer_for(size: usize) -> usize {
    if size >= 64 * 1024 {
        4
    } else {
        64
    }
}

/// One-way latency of `count` messages of `size` bytes, one every `interval`, after `warmup`.
pub(crate) fn latency(
    size: usize,
    count: usize,
    warmup: usize,
    interval: Duration,
) -> Result<Value> {
    let domain = Domain::for_case(size);
    let config = domain.config()?;
    let node = domain.node(&config)?;
    let measured = measure(&domain, &node, size, count, warmup, interval);
    let left_by_iceoryx2 = domain.remove(node)?;
    let mut result = measured?;
    result["dev_shm_files_left_by_iceoryx2"] = json!(left_by_iceoryx2);
    result["dev_shm_files_left_after_removal"] = json!(domain.shm_files().len());
    Ok(result)
}

fn measure(
    domain: &Domain,
    node: &Node<ipc::Service>,
    size: usize,
    count: usize,
    warmup: usize,
    interval: Duration,
) -> Result<Value> {
    let services = create_services(node, buffer_for(size))?;
    let peer = PeerProcess::spawn(&[
        "latency".into(),
        "iceoryx2".into(),
        domain.0.clone(),
        count.to_string(),
    ])?;
    let (publisher, notifier) = sender(&services, size)?;

    let (mut fills, mut sends) = (Vec::with_capacity(count), Vec::with_capacity(count));
    let mut measured_since = Instant::now();
    let mut pacer = crate::pubsub::Pacer::new(interval);
    for i in 0..warmup + count {
        if i == warmup {
            measured_since = Instant::now();
        }
        let t0 = if i < warmup { 0 } else { wall_clock_ns() };
        let started = Instant::now();
        let loaned = publisher
            .loan_slice_uninit(size)
            .context("loaning an iceoryx2 sample")?;
        // Touch every byte, as a producer writing a fresh frame would.
        let mut sample = loaned.write_from_fn(|_| i as u8);
        stamp_header(sample.payload_mut(), t0);
        let filled = Instant::now();
        sample.send().context("sending an iceoryx2 sample")?;
        notifier
            .notify()
            .context("notifying the iceoryx2 listener")?;
        if i >= warmup {
            fills.push((filled - started).as_nanos() as u64);
            sends.push(filled.elapsed().as_nanos() as u64);
        }
        pacer.wait();
    }
    let rate = count as f64 / measured_since.elapsed().as_secs_f64();
    let mut result = peer.result()?;
    let received = result["count"].as_u64().unwrap_or(0) as usize;
    result["sent"] = json!(count);
    result["lost"] = json!(count.saturating_sub(received));
    result["publish_rate_hz"] = json!(rate);
    result["producer_alloc_and_fill_in_run"] = crate::pubsub::summarize(fills);
    result["send_and_notify_call"] = crate::pubsub::summarize(sends);
    Ok(result)
}

/// The peer's side: `__pubsub-peer latency iceoryx2 <domain> <count>`.
pub(crate) fn peer(endpoint: &str, count: usize) -> Result<Value> {
    let domain = Domain::parse(endpoint)?;
    let node = domain.node(&domain.config()?)?;
    let (subscriber, listener) = receiver(&open_services(&node)?)?;
    ready();
    let mut arrivals = Arrivals::with_capacity(count);
    // Not the listener's count of notifications: it can wake with none, and its notifications
    // are not one per sample.
    let mut last_sample = Instant::now();
    while arrivals.len() < count && last_sample.elapsed() < IDLE_LIMIT {
        listener
            .timed_wait(|_| {}, IDLE_LIMIT)
            .context("waiting in the iceoryx2 listener")?;
        while let Some(sample) = subscriber.receive().context("iceoryx2 receive")? {
            arrivals.record(sample.payload(), wall_clock_ns());
            last_sample = Instant::now();
        }
    }
    Ok(arrivals.summary())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_domain_names_its_files_and_directory_after_itself() {
        let domain = Domain::parse("m10b-4242-4096").expect("domain");
        assert_eq!(domain.prefix(), "iox2_m10b-4242-4096_");
        assert_eq!(
            domain.root(),
            PathBuf::from("/tmp/iceoryx2-m10b-4242-4096/")
        );
        assert!(domain.config().is_ok());
    }

    #[test]
    fn a_domain_endpoint_is_only_this_benchmarks() {
        assert!(Domain::parse("m10b-1-8").is_ok());
        assert!(Domain::parse("tcp/127.0.0.1:7447").is_err());
        assert!(Domain::parse("m10b-1/../x").is_err());
    }

    #[test]
    fn a_domain_is_found_from_its_files_and_gives_its_pid() {
        let shm =
            "iox2_m10b-4242-8_9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt";
        let root = "iceoryx2-m10b-4242-8";
        for name in [shm, root] {
            let domain = Domain::of_file(name).expect(name);
            assert_eq!(domain, Domain("m10b-4242-8".into()));
            assert_eq!(domain.pid(), Some(4242));
        }
        assert_eq!(
            Domain::of_file(
                "iox2_9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt"
            ),
            None
        );
        assert_eq!(Domain::of_file("1065249559.zenoh"), None);
    }

    #[test]
    fn a_tagged_case_domain_is_found_from_its_files_and_gives_its_pid() {
        let domain = Domain::for_tagged_case("burst", 4096);
        assert_eq!(
            domain.name(),
            format!("m10b-{}-burst-4096", std::process::id())
        );
        let file = format!("{}abc_node.0_10_0.global_mgmt", domain.prefix());
        assert_eq!(Domain::of_file(&file), Some(domain.clone()));
        assert_eq!(domain.pid(), Some(std::process::id()));
    }

    #[test]
    fn a_case_domain_holds_the_pid_and_the_size() {
        assert_eq!(
            Domain::for_case(8),
            Domain(format!("m10b-{}-8", std::process::id()))
        );
    }
}
