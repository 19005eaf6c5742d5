//! A shared-memory file that another process truncates cannot crash this one.
//!
//! A ring or pool is a file in `/dev/shm` that every process of the topic maps. If one of them
//! shrinks the file (`ftruncate`: a bug, or a hostile process of the same user), the pages past
//! the new end are gone, and touching them raises `SIGBUS`, which kills the process. Checking
//! the length before each access cannot close the window between the check and the access,
//! and a message handed out without a copy is read by the node's own code long after. So this
//! process handles the signal instead:
//!
//! - every mapping registers its address range here ([`Guard`]);
//! - a `SIGBUS` whose address lies in a registered range replaces the whole range with
//!   private zeroed memory (`mmap` with `MAP_FIXED`), marks it truncated and returns, so the
//!   access that faulted is retried and reads zeros;
//! - the ring's reader checks [`Guard::truncated`] and stops reading the ring with a warning;
//! - any other `SIGBUS` goes to the handler that was there before (Rust's own, which reports
//!   stack overflows), or, without one, kills the process as it always would.
//!
//! `mmap` is not on POSIX's list of async-signal-safe functions, but on Linux it is one system
//! call that takes no lock of this process; allocators and JIT runtimes rely on the same.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::OnceLock;

/// The ranges one process can guard at once. A publisher maps a ring and its pools, a reader
/// every ring (and pool) it reads: hundreds at most.
const SLOTS: usize = 4096;

static STARTS: [AtomicUsize; SLOTS] = [const { AtomicUsize::new(0) }; SLOTS];
static LENS: [AtomicUsize; SLOTS] = [const { AtomicUsize::new(0) }; SLOTS];
static TRUNCATED: [AtomicBool; SLOTS] = [const { AtomicBool::new(false) }; SLOTS];

/// The `SIGBUS` disposition before ours.
struct Previous(libc::sigaction);
// SAFETY: written once before the handler is installed, then only read.
unsafe impl Sync for Previous {}
unsafe impl Send for Previous {}
static PREVIOUS: OnceLock<Previous> = OnceLock::new();

/// One mapping's registration; unregisters when dropped, which must come before `munmap`.
pub(crate) struct Guard {
    slot: Option<usize>,
}

impl Guard {
    /// Registers `len` bytes at `start`. Without a free slot the range is left unguarded (a
    /// truncation then crashes this process, as it would without this module), said once.
    pub(crate) fn register(start: *mut u8, len: usize) -> Guard {
        install();
        let start = start as usize;
        for slot in 0..SLOTS {
            if STARTS[slot]
                .compare_exchange(0, start, Ordering::AcqRel, Ordering::Relaxed)
                .is_ok()
            {
                TRUNCATED[slot].store(false, Ordering::Relaxed);
                LENS[slot].store(len, Ordering::Release);
                return Guard { slot: Some(slot) };
            }
        }
        static SAID: AtomicBool = AtomicBool::new(false);
        if !SAID.swap(true, Ordering::Relaxed) {
            tracing::warn!(
                "more than {SLOTS} shared-memory mappings in this process: the newest are not \
                 guarded against another process truncating them"
            );
        }
        Guard { slot: None }
    }

    /// A guard of nothing.
    pub(crate) fn none() -> Guard {
        Guard { slot: None }
    }

    /// Whether another process truncated the file and its pages are zeros now.
    pub(crate) fn truncated(&self) -> bool {
        self.slot
            .is_some_and(|slot| TRUNCATED[slot].load(Ordering::Acquire))
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(slot) = self.slot {
            LENS[slot].store(0, Ordering::Release);
            STARTS[slot].store(0, Ordering::Release);
        }
    }
}

/// Installs the handler, once per process.
fn install() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // SAFETY: plain sigaction calls with structs this function owns; the handler only
        // reads atomics and calls mmap.
        unsafe {
            let mut previous: libc::sigaction = std::mem::zeroed();
            if libc::sigaction(libc::SIGBUS, std::ptr::null(), &mut previous) != 0 {
                return;
            }
            let _ = PREVIOUS.set(Previous(previous));
            let mut ours: libc::sigaction = std::mem::zeroed();
            ours.sa_sigaction = on_sigbus as *const () as usize;
            ours.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
            libc::sigemptyset(&mut ours.sa_mask);
            libc::sigaction(libc::SIGBUS, &ours, std::ptr::null_mut());
        }
    });
}

extern "C" fn on_sigbus(
    signal: libc::c_int,
    info: *mut libc::siginfo_t,
    context: *mut libc::c_void,
) {
    // SAFETY: the kernel passes a valid siginfo for an SA_SIGINFO handler.
    let address = unsafe { (*info).si_addr() } as usize;
    for slot in 0..SLOTS {
        let start = STARTS[slot].load(Ordering::Acquire);
        let len = LENS[slot].load(Ordering::Acquire);
        if start == 0 || address < start || address >= start + len {
            continue;
        }
        // SAFETY: replaces exactly the registered mapping, which this process owns, with
        // private zeroed pages at the same address; nothing else lives there.
        let zeros = unsafe {
            libc::mmap(
                start as *mut libc::c_void,
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS | libc::MAP_FIXED,
                -1,
                0,
            )
        };
        if zeros != libc::MAP_FAILED {
            TRUNCATED[slot].store(true, Ordering::Release);
            return;
        }
    }
    // Not ours: what was there before.
    let Some(Previous(previous)) = PREVIOUS.get() else {
        return die(signal);
    };
    let handler = previous.sa_sigaction;
    if handler == libc::SIG_DFL || handler == libc::SIG_IGN {
        return die(signal);
    }
    // SAFETY: the previous handler, called as it was installed to be called.
    unsafe {
        if previous.sa_flags & libc::SA_SIGINFO != 0 {
            let f: extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) =
                std::mem::transmute(handler);
            f(signal, info, context);
        } else {
            let f: extern "C" fn(libc::c_int) = std::mem::transmute(handler);
            f(signal);
        }
    }
}

/// Restores the default action and returns: the access faults again and the signal kills the
/// process, as it would have without this module.
fn die(signal: libc::c_int) {
    // SAFETY: sigaction and signal resetting are async-signal-safe.
    unsafe {
        libc::signal(signal, libc::SIG_DFL);
    }
}

/// For a test of the handler: whether this process is the fresh one that runs `test` alone.
/// In the test binary's own process it runs `test` in a fresh process of the binary, checks
/// that it passed, and says no. The model checks of `ring::protocol` run on `loom`, whose
/// coroutines install a `SIGBUS` handler of their own over this one, and tests share a
/// process: alone, the handler under test is the one that answers.
#[cfg(test)]
pub(crate) fn alone(test: &str) -> bool {
    const ALONE: &str = "MECHA10_TEST_ALONE";
    if std::env::var_os(ALONE).is_some() {
        return true;
    }
    let out = std::process::Command::new(std::env::current_exe().expect("the test binary"))
        .args([test, "--exact", "--test-threads=1", "--nocapture"])
        .env(ALONE, "1")
        .output()
        .expect("run the test binary");
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success() && said.contains("1 passed"),
        "{test}, alone in a fresh process ({}):\n{said}",
        out.status
    );
    false
}
