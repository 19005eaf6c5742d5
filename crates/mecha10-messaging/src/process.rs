//! Whether a process is alive: the one check that the shared-memory rings (is a segment's
//! owner gone?) and the CLI (is a session's supervisor still running?) both make.

/// Whether a process with id `pid` exists. `kill(pid, 0)` sends nothing: it succeeds for a
/// live process, fails with `EPERM` for a live process of another user (alive too), and
/// with `ESRCH` when there is none. Id 0 (which `kill` reads as "my process group") and ids
/// that are not a `pid_t` are no process.
pub fn process_exists(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    if pid == 0 {
        return false;
    }
    // SAFETY: signal 0 only asks whether the process exists; nothing is sent.
    let sent = unsafe { libc::kill(pid, 0) } == 0;
    sent || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_exists_and_impossible_ids_do_not() {
        assert!(process_exists(std::process::id()));
        assert!(!process_exists(0));
        assert!(!process_exists(u32::MAX));
        // pid 1 runs as root; from another user it answers EPERM, and exists all the same.
        assert!(process_exists(1));
    }

    #[test]
    fn a_reaped_child_does_not_exist() {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        assert!(!process_exists(pid));
    }
}
