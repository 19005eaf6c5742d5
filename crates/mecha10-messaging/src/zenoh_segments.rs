//! zenoh's own shared-memory files (`/dev/shm/<id>.zenoh`) once a process is done with them.
//!
//! Every zenoh session with shared memory on creates a 12 KiB segment for its handshakes, and
//! zenoh unlinks it when the session's runtime is dropped. A router's runtime outlives its
//! session (zenoh's own thread pools keep it), so the supervisor, the last process of a run
//! to exit, left its segment behind after every clean stop; zenoh's clean-up of orphans
//! cannot remove it either while this process still maps it. [`release_zenoh_segments`] is
//! called once the router's session is closed and every node has exited.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Unlinks every zenoh segment this process maps that no other process maps; returns how
/// many. Unlinking leaves every mapping as it is: only opening the file again fails, and
/// nobody opens a segment of a closed session.
pub fn release_zenoh_segments() -> usize {
    let Ok(maps) = std::fs::read_to_string("/proc/self/maps") else {
        return 0;
    };
    let mine = zenoh_segments(&maps);
    if mine.is_empty() {
        return 0;
    }
    let me = std::process::id().to_string();
    let mut others = BTreeSet::new();
    if let Ok(processes) = std::fs::read_dir("/proc") {
        for process in processes.flatten() {
            let name = process.file_name();
            let Some(pid) = name.to_str() else { continue };
            if pid == me || !pid.bytes().all(|b| b.is_ascii_digit()) {
                continue;
            }
            // Another user's process cannot map our files (they are 0600): unreadable maps
            // hide nothing of ours.
            if let Ok(maps) = std::fs::read_to_string(process.path().join("maps")) {
                others.extend(zenoh_segments(&maps));
            }
        }
    }
    mine.difference(&others)
        .filter(|path| std::fs::remove_file(path).is_ok())
        .count()
}

/// The zenoh segments in a `/proc/<pid>/maps` text: `/dev/shm/<digits>.zenoh`, not yet
/// deleted.
fn zenoh_segments(maps: &str) -> BTreeSet<PathBuf> {
    maps.lines()
        .filter(|line| !line.ends_with("(deleted)"))
        .filter_map(|line| line.split_whitespace().nth(5))
        .filter(|path| {
            Path::new(path)
                .strip_prefix("/dev/shm")
                .ok()
                .and_then(|name| name.to_str())
                .and_then(|name| name.strip_suffix(".zenoh"))
                .is_some_and(|id| !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()))
        })
        .map(PathBuf::from)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_maps_name_zenohs_segments_and_nothing_else() {
        let maps = "\
7f1c2a000000-7f1c2a003000 rw-s 00000000 00:1a 2136 /dev/shm/1926886323.zenoh
7f1c2a003000-7f1c2a006000 rw-s 00000000 00:1a 2137 /dev/shm/526565631.zenoh (deleted)
7f1c2a006000-7f1c2a106000 rw-s 00000000 00:1a 2138 /dev/shm/mecha10-13409-f9bdcbc8d9ecfb73-0
7f1c2a106000-7f1c2a107000 r--p 00000000 08:01 99 /usr/lib/x86_64-linux-gnu/libc.so.6
7f1c2a107000-7f1c2a108000 rw-s 00000000 00:1a 2139 /dev/shm/x.zenoh
7f1c2a108000-7f1c2a109000 rw-p 00000000 00:00 0
";
        let found: Vec<PathBuf> = zenoh_segments(maps).into_iter().collect();
        assert_eq!(found, [PathBuf::from("/dev/shm/1926886323.zenoh")]);
    }
}
