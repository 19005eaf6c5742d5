//! `pubsub`'s `kill -9` case: what each same-machine transport leaves in shared memory when
//! its processes are killed, and whether the next run's start removes it (issue 12, item 0).
//!
//! For each transport, one "run" of two child processes (this binary as `__shm-peer`): a
//! publisher of 4 KB messages at about 1 kHz and a subscriber reading them. Once the
//! subscriber has read some, both are killed with SIGKILL, as `kill -9` of a `mecha10 dev`
//! session would, and the files they leave are counted. Then a second run of the same two
//! starts, as a user's next `mecha10 dev` would, and what is left of the first is counted
//! again: a file counts as left only while the very same file (path and inode) is there, so a
//! file the next run creates anew under the same name is not taken for an old one. The next run
//! then stops cleanly, what is left after that is counted too, and the case removes the rest.
//!
//! What each transport's files are:
//! - Mecha10: its ring and pool files, `/dev/shm/mecha10-<pid>-...`, of the runs' pids; and the
//!   zenoh shared-memory segments (`/dev/shm/<id>.zenoh`) those processes held a lock on
//!   (`/proc/locks`), since Mecha10's bus turns zenoh's shared memory on. The next start
//!   removes ring files by `remove_orphans` when its bus connects; zenoh removes unlocked
//!   segments when a process creates its first one.
//! - iceoryx2: everything of the case's own domain (its `/dev/shm/iox2_<domain>_*` files and
//!   its root directory `/tmp/iceoryx2-<domain>/`), which no other process uses. The next run
//!   does what an iceoryx2 application does by default: its `NodeBuilder::create` with the
//!   default configuration (`cleanup_dead_nodes_on_creation`) removes dead nodes' resources,
//!   and it opens the services with `open_or_create` (`cleanup_dead_nodes_on_open`). The
//!   publisher also reports how many nodes `Node::list` saw as `NodeState::Dead` before and
//!   after its node was created.

use std::collections::HashSet;
use std::io::Write as _;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use iceoryx2::prelude::*;
use mecha10_messaging::{Bus, QueueOptions, TopicPath};
use serde_json::{json, Value};

use crate::iceoryx2_pubsub::{receiver, sender, Domain, Services, SERVICE};
use crate::peer_process::{ready, wait_for_stop, PeerProcess};
use crate::pubsub::{free_port, network};

const SHM_DIR: &str = "/dev/shm";
/// The publishers' message size: above a ring slot, so Mecha10's pool files are in use too.
const SIZE: usize = 4096;
/// The subscriber says `READ <n>` once it has read this many, or after [`READ_WAIT`].
const READ_BEFORE: usize = 200;
const READ_WAIT: Duration = Duration::from_secs(10);
const TOPIC: &str = "/bench/cleanup";
/// At most this many file names are listed per count.
const NAMES_LISTED: usize = 12;

/// What `cleanup_method` says in the report.
pub(crate) const METHOD: &str = "per transport, a run of two child processes (a publisher of 4 KB messages at about 1 kHz, a subscriber with a queue of 64) is killed with SIGKILL once the subscriber has read 200 messages; left_after_kill counts the files they left; then a second run of the same two starts (as the next mecha10 dev would) and left_after_restart counts which of those very files (path and inode) are still there once its subscriber has read 200; the second run then stops cleanly and left_after_next_run_exits counts all the case's files still there, which the bench then removes (removed_by_bench). Mecha10's files: /dev/shm/mecha10-<pid>-* of the runs' pids, and the zenoh segments /dev/shm/*.zenoh they held a lock on; iceoryx2's: its domain's /dev/shm/iox2_<domain>_* and /tmp/iceoryx2-<domain>/. iceoryx2's next run creates its node with the default configuration (cleanup_dead_nodes_on_creation) and opens its services with open_or_create. bytes is the files' sizes, allocated_bytes the memory they hold (st_blocks)";

/// Runs the case for both transports.
pub(crate) fn run() -> Result<Value> {
    Ok(json!({
        "mecha10": case(Transport::Mecha10)?,
        "iceoryx2": case(Transport::Iceoryx2)?,
    }))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Transport {
    Mecha10,
    Iceoryx2,
}

impl Transport {
    fn name(self) -> &'static str {
        match self {
            Transport::Mecha10 => "mecha10",
            Transport::Iceoryx2 => "iceoryx2",
        }
    }
}

/// One file a transport keeps, as found at one moment.
#[derive(Debug, Clone, PartialEq, Eq)]
struct ShmFile {
    path: PathBuf,
    inode: u64,
    bytes: u64,
    allocated_bytes: u64,
}

impl ShmFile {
    fn of(path: PathBuf) -> Option<Self> {
        let meta = std::fs::symlink_metadata(&path).ok()?;
        meta.is_file().then(|| Self {
            inode: meta.ino(),
            bytes: meta.len(),
            allocated_bytes: meta.blocks() * 512,
            path,
        })
    }
}

/// The files of `dir` whose names `keep` accepts; with `recursive`, and those of its
/// subdirectories (whatever their names).
fn scan(dir: &Path, recursive: bool, keep: &dyn Fn(&str) -> bool) -> Vec<ShmFile> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files = Vec::new();
    for entry in entries.flatten() {
        let path = entry.path();
        if recursive && path.is_dir() {
            files.extend(scan(&path, true, &|_| true));
        } else if entry.file_name().to_str().is_some_and(keep) {
            files.extend(ShmFile::of(path));
        }
    }
    files
}

/// The inodes that processes of `pids` hold a `flock` on, from the text of `/proc/locks`
/// (`1: FLOCK  ADVISORY  READ 1234 00:1a:5678 0 EOF`).
fn locked_inodes(locks: &str, pids: &[u32]) -> HashSet<u64> {
    let mut inodes = HashSet::new();
    for line in locks.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if !fields.contains(&"FLOCK") {
            continue;
        }
        for (i, field) in fields.iter().enumerate().skip(1) {
            if field.matches(':').count() != 2 {
                continue;
            }
            let pid = fields[i - 1].parse::<u32>().ok();
            let inode = field.rsplit(':').next().and_then(|n| n.parse::<u64>().ok());
            if let (Some(pid), Some(inode)) = (pid, inode) {
                if pids.contains(&pid) {
                    inodes.insert(inode);
                }
            }
        }
    }
    inodes
}

/// The pid a Mecha10 ring or pool file is named after: `mecha10-<pid>-<bus>-<n>[-...]`.
fn ring_owner(name: &str) -> Option<u32> {
    name.strip_prefix("mecha10-")?
        .split('-')
        .next()?
        .parse()
        .ok()
}

/// Files of `tracked` that are still the same files (path and inode).
fn still_there(tracked: &[ShmFile]) -> Vec<ShmFile> {
    tracked
        .iter()
        .filter(|f| ShmFile::of(f.path.clone()).is_some_and(|now| now.inode == f.inode))
        .cloned()
        .collect()
}

/// `a` and then the files of `b` that `a` does not hold.
fn union(mut a: Vec<ShmFile>, b: Vec<ShmFile>) -> Vec<ShmFile> {
    for file in b {
        if !a
            .iter()
            .any(|f| f.path == file.path && f.inode == file.inode)
        {
            a.push(file);
        }
    }
    a
}

/// Count, sizes and (some of the) names of `files`.
fn summary(files: &[ShmFile]) -> Value {
    let mut names: Vec<String> = files
        .iter()
        .map(|f| f.path.to_string_lossy().into_owned())
        .collect();
    names.sort();
    names.truncate(NAMES_LISTED);
    json!({
        "files": files.len(),
        "bytes": files.iter().map(|f| f.bytes).sum::<u64>(),
        "allocated_bytes": files.iter().map(|f| f.allocated_bytes).sum::<u64>(),
        "names": names,
    })
}

/// Where one transport's files of this case are.
enum Files {
    Mecha10,
    Iceoryx2(Domain),
}

impl Files {
    /// The files processes of `pids` own while they run.
    fn of_running(&self, pids: &[u32]) -> Vec<ShmFile> {
        match self {
            Files::Mecha10 => {
                let locks = std::fs::read_to_string("/proc/locks").unwrap_or_default();
                let locked = locked_inodes(&locks, pids);
                let zenoh = scan(Path::new(SHM_DIR), false, &|n| n.ends_with(".zenoh"))
                    .into_iter()
                    .filter(|f| locked.contains(&f.inode))
                    .collect();
                union(self.rings_of(pids), zenoh)
            }
            Files::Iceoryx2(_) => self.of_domain(),
        }
    }

    /// What processes of `pids`, none of them running any more, left: their files named
    /// after them, and those of `tracked` (found while they ran) still there.
    fn left_by(&self, pids: &[u32], tracked: &[ShmFile]) -> Vec<ShmFile> {
        match self {
            Files::Mecha10 => union(self.rings_of(pids), still_there(tracked)),
            Files::Iceoryx2(_) => self.of_domain(),
        }
    }

    fn rings_of(&self, pids: &[u32]) -> Vec<ShmFile> {
        scan(Path::new(SHM_DIR), false, &|n| {
            ring_owner(n).is_some_and(|pid| pids.contains(&pid))
        })
    }

    fn of_domain(&self) -> Vec<ShmFile> {
        let Files::Iceoryx2(domain) = self else {
            return Vec::new();
        };
        let prefix = domain.prefix();
        let shm = scan(Path::new(SHM_DIR), false, &|n| n.starts_with(&prefix));
        union(shm, scan(&domain.root(), true, &|_| true))
    }

    /// Removes what the case's processes of `pids` left (once none runs); zenoh's segments
    /// are zenoh's to remove, since this case cannot tell them from another process's once
    /// their locks are gone. Returns how many files it removed.
    fn remove(&self, pids: &[u32]) -> Result<usize> {
        match self {
            Files::Mecha10 => {
                let rings = self.rings_of(pids);
                for file in &rings {
                    std::fs::remove_file(&file.path)
                        .with_context(|| format!("removing {}", file.path.display()))?;
                }
                Ok(rings.len())
            }
            Files::Iceoryx2(domain) => {
                let n = self.of_domain().len();
                domain.remove_files()?;
                Ok(n)
            }
        }
    }
}

/// One run: a publisher and a subscriber of `transport`, the subscriber having read.
struct Run {
    publisher: PeerProcess,
    subscriber: PeerProcess,
    read: Value,
}

impl Run {
    fn start(transport: Transport, endpoint: &str) -> Result<Self> {
        let args = |role: &str| {
            [
                role.to_string(),
                transport.name().into(),
                endpoint.into(),
                SIZE.to_string(),
            ]
        };
        let publisher = PeerProcess::spawn_as("__shm-peer", &args("publish"))?;
        let mut subscriber = PeerProcess::spawn_as("__shm-peer", &args("read"))?;
        let line = subscriber.read_line()?;
        let read = line
            .strip_prefix("READ ")
            .and_then(|n| n.parse::<u64>().ok())
            .with_context(|| format!("the subscriber said {line:?} instead of READ <n>"))?;
        Ok(Self {
            publisher,
            subscriber,
            read: json!(read),
        })
    }

    fn pids(&self) -> [u32; 2] {
        [self.publisher.id(), self.subscriber.id()]
    }
}

fn case(transport: Transport) -> Result<Value> {
    let files = match transport {
        Transport::Mecha10 => Files::Mecha10,
        Transport::Iceoryx2 => Files::Iceoryx2(Domain::for_tagged_case("kill9", SIZE)),
    };
    let endpoint = |files: &Files| -> Result<String> {
        Ok(match files {
            Files::Mecha10 => format!("tcp/127.0.0.1:{}", free_port()?),
            Files::Iceoryx2(domain) => domain.name().to_string(),
        })
    };
    let mut pids = Vec::new();
    let measured = (|| -> Result<Value> {
        let mut first = Run::start(transport, &endpoint(&files)?)?;
        pids.extend(first.pids());
        let first_pids = first.pids();
        let running = files.of_running(&first_pids);
        first.publisher.kill_9()?;
        first.subscriber.kill_9()?;
        let after_kill = files.left_by(&first_pids, &running);
        let next = Run::start(transport, &endpoint(&files)?)?;
        pids.extend(next.pids());
        let after_restart = still_there(&after_kill);
        let next_running = files.of_running(&next.pids());
        let next_pids = next.pids();
        let next_publisher = next.publisher.stop()?;
        let next_subscriber = next.subscriber.stop()?;
        let all_pids = [first_pids, next_pids].concat();
        let tracked = union(after_kill.clone(), next_running);
        let at_end = files.left_by(&all_pids, &tracked);
        Ok(json!({
            "while_running": summary(&running),
            "read_before_kill": first.read,
            "left_after_kill": summary(&after_kill),
            "left_after_restart": summary(&after_restart),
            "read_after_restart": next.read,
            "left_after_next_run_exits": summary(&at_end),
            "next_publisher": next_publisher,
            "next_subscriber": next_subscriber,
        }))
    })();
    // The runs' processes are gone here: killed, stopped, or killed by their guards' drop.
    let removed = files.remove(&pids);
    let mut result = measured?;
    result["removed_by_bench"] = json!(removed?);
    Ok(result)
}

/// A child of the case: `__shm-peer <publish|read> <mecha10|iceoryx2> <endpoint> <size>`. Runs
/// until its parent writes `stop` (or goes away), then prints one JSON line.
pub(crate) fn peer_main(args: &[String]) -> Result<()> {
    let [role, transport, endpoint, size] = args else {
        bail!("usage: __shm-peer <publish|read> <mecha10|iceoryx2> <endpoint> <size>");
    };
    let size: usize = size.parse()?;
    let stop = std::thread::spawn(wait_for_stop);
    let stopped = || stop.is_finished();
    let result = match (role.as_str(), transport.as_str()) {
        ("publish", "mecha10") => {
            mecha10_runtime()?.block_on(mecha10_publish(endpoint, size, &stopped))?
        }
        ("read", "mecha10") => mecha10_runtime()?.block_on(mecha10_read(endpoint, &stopped))?,
        ("publish", "iceoryx2") => iceoryx2_publish(endpoint, size, &stopped)?,
        ("read", "iceoryx2") => iceoryx2_read(endpoint, &stopped)?,
        (role, transport) => bail!("unknown __shm-peer `{role} {transport}`"),
    };
    let mut out = std::io::stdout();
    writeln!(out, "{result}")?;
    out.flush()?;
    Ok(())
}

fn mecha10_runtime() -> Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?)
}

/// Says `READ <n>` to the parent, once.
struct ReadReport {
    since: Instant,
    said: bool,
}

impl ReadReport {
    fn new() -> Self {
        Self {
            since: Instant::now(),
            said: false,
        }
    }

    fn after(&mut self, received: usize) {
        if !self.said && (received >= READ_BEFORE || self.since.elapsed() >= READ_WAIT) {
            self.said = true;
            println!("READ {received}");
            let _ = std::io::stdout().flush();
        }
    }
}

async fn mecha10_publish(endpoint: &str, size: usize, stopped: &dyn Fn() -> bool) -> Result<Value> {
    let bus = Bus::connect(&network(Some(endpoint), None)).await?;
    let publisher = bus.publisher(&TopicPath::new(TOPIC)?, "bench").await?;
    ready();
    let mut sent = 0u64;
    while !stopped() {
        let mut buf = publisher.buffer(size);
        buf.fill(sent as u8);
        publisher.publish_buffer(buf).await?;
        sent += 1;
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    let stats = publisher.stats();
    drop(publisher);
    bus.close().await;
    Ok(json!({"sent": sent, "sent_over_shared_memory": stats.shared_memory}))
}

async fn mecha10_read(endpoint: &str, stopped: &dyn Fn() -> bool) -> Result<Value> {
    let bus = Bus::connect(&network(None, Some(endpoint))).await?;
    let sub = bus
        .subscribe(TopicPath::new(TOPIC)?, QueueOptions::default())
        .await?;
    ready();
    let mut report = ReadReport::new();
    let mut received = 0usize;
    while !stopped() {
        if let Ok(Some(_)) = tokio::time::timeout(Duration::from_millis(50), sub.recv()).await {
            received += 1;
        }
        report.after(received);
    }
    drop(sub);
    bus.close().await;
    Ok(json!({"received": received}))
}

/// How many nodes of the domain `Node::list` sees as dead.
fn dead_nodes(config: &Config) -> Result<usize> {
    let mut dead = 0;
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(_) = state {
            dead += 1;
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("listing iceoryx2 nodes: {e:?}"))?;
    Ok(dead)
}

/// The case's two services, opened or created as an application that may start first does.
fn iceoryx2_services(node: &Node<ipc::Service>) -> Result<Services> {
    let name = ServiceName::new(SERVICE).context("iceoryx2 service name")?;
    let data = node
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .history_size(0)
        .subscriber_max_buffer_size(64)
        .open_or_create()
        .context("opening or creating the iceoryx2 publish-subscribe service")?;
    let event = node
        .service_builder(&name)
        .event()
        .open_or_create()
        .context("opening or creating the iceoryx2 event service")?;
    Ok((data, event))
}

fn iceoryx2_publish(endpoint: &str, size: usize, stopped: &dyn Fn() -> bool) -> Result<Value> {
    let domain = Domain::parse(endpoint)?;
    let config = domain.config()?;
    let dead_before = dead_nodes(&config)?;
    let node = domain.node(&config)?;
    let dead_after = dead_nodes(&config)?;
    let (publisher, notifier) = sender(&iceoryx2_services(&node)?, size)?;
    ready();
    let mut sent = 0u64;
    while !stopped() {
        let loaned = publisher
            .loan_slice_uninit(size)
            .context("loaning an iceoryx2 sample")?;
        loaned
            .write_from_fn(|_| sent as u8)
            .send()
            .context("sending an iceoryx2 sample")?;
        notifier
            .notify()
            .context("notifying the iceoryx2 listener")?;
        sent += 1;
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(json!({
        "sent": sent,
        "dead_nodes_listed_before_node_creation": dead_before,
        "dead_nodes_listed_after_node_creation": dead_after,
    }))
}

fn iceoryx2_read(endpoint: &str, stopped: &dyn Fn() -> bool) -> Result<Value> {
    let domain = Domain::parse(endpoint)?;
    let node = domain.node(&domain.config()?)?;
    let (subscriber, listener) = receiver(&iceoryx2_services(&node)?)?;
    ready();
    let mut report = ReadReport::new();
    let mut received = 0usize;
    while !stopped() {
        listener
            .timed_wait(|_| {}, Duration::from_millis(50))
            .context("waiting in the iceoryx2 listener")?;
        while subscriber.receive().context("iceoryx2 receive")?.is_some() {
            received += 1;
        }
        report.after(received);
    }
    Ok(json!({"received": received}))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flocks_are_found_by_pid_and_inode() {
        let locks = "1: FLOCK  ADVISORY  READ 4242 00:1a:5678 0 EOF\n\
                     2: FLOCK  ADVISORY  WRITE 77 00:1a:999 0 EOF\n\
                     3: POSIX  ADVISORY  WRITE 4242 00:1a:1111 0 EOF\n\
                     4: -> FLOCK  ADVISORY  WRITE 4242 00:1a:2222 0 EOF\n";
        let inodes = locked_inodes(locks, &[4242]);
        assert_eq!(inodes, HashSet::from([5678, 2222]));
        assert!(locked_inodes(locks, &[1]).is_empty());
    }

    #[test]
    fn a_ring_file_names_its_owner() {
        assert_eq!(ring_owner("mecha10-4242-1f-0"), Some(4242));
        assert_eq!(ring_owner("mecha10-4242-1f-0-16-2"), Some(4242));
        assert_eq!(ring_owner("mecha10-jsonc-4242"), None);
        assert_eq!(ring_owner("1234.zenoh"), None);
    }

    #[test]
    fn a_file_made_anew_under_an_old_name_is_not_left_over() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("segment");
        std::fs::write(&path, [0u8; 100]).expect("write");
        let old = ShmFile::of(path.clone()).expect("file");
        assert_eq!(still_there(std::slice::from_ref(&old)), vec![old.clone()]);
        // A second file is created before the first is removed, so its inode differs.
        let other = dir.path().join("other");
        std::fs::write(&other, [0u8; 10]).expect("write");
        std::fs::rename(&other, &path).expect("rename");
        assert!(still_there(&[old]).is_empty());
    }

    #[test]
    fn a_summary_counts_files_and_bytes_and_unions_do_not_count_twice() {
        let file = |name: &str, inode, bytes| ShmFile {
            path: PathBuf::from(name),
            inode,
            bytes,
            allocated_bytes: bytes,
        };
        let files = union(
            vec![file("/dev/shm/a", 1, 10), file("/dev/shm/b", 2, 20)],
            vec![file("/dev/shm/b", 2, 20), file("/dev/shm/b", 3, 5)],
        );
        let s = summary(&files);
        assert_eq!(s["files"], 3);
        assert_eq!(s["bytes"], 35);
        assert_eq!(s["names"][0], "/dev/shm/a");
    }
}
