//! Mecha10's benchmarks, each suite beside the peer it is compared with in the same run:
//!
//! | suite | measures | peer |
//! |---|---|---|
//! | `pubsub` | one-way latency between processes (8 B, 4 KB, 900 KB, 4 MB), 8 B throughput, bursts, shared memory left after `kill -9`, in-process delivery, wake-up floors | raw zenoh, iceoryx2, Redis Streams (thread and tokio-task consumers) |
//! | `bt` | ns per full behavior-tree tick, 10/100/1000 nodes | `bonsai-bt` |
//! | `sim` | real-time factor of the headless simulator | the targets in `docs/PERFORMANCE.md` |
//! | `vision` | warm inference latency of tract and ort on two real graphs; the vision nodes end to end | onnxruntime from Python, bare inference |
//!
//! Run one with `cargo run --release -p mecha10-bench -- <suite> --json`; results are recorded
//! in `docs/PERFORMANCE.md`. Timing lives here, never in tests. `--load <threads>` runs a
//! suite beside a controlled CPU load ([`load`]), standing in for another process compiling.
#![warn(missing_docs)]

pub mod bench_args;
pub mod bt;
mod iceoryx2_pubsub;
pub mod load;
mod peer_process;
pub mod pubsub;
mod pubsub_burst;
pub mod record;
mod redis_streams;
mod shm_cleanup;
pub mod sim;
mod timestamped_frame;
pub mod vision;
mod wake_floor;

/// Runs this binary as one of the benchmarks' child processes when `args` (after the program
/// name) start with one's hidden subcommand: `__pubsub-peer`, `__shm-peer`, `__load` or
/// `__record`.
/// `None` when they do not.
pub fn child_main(args: &[String]) -> Option<anyhow::Result<()>> {
    let (subcommand, rest) = args.split_first()?;
    Some(match subcommand.as_str() {
        "__pubsub-peer" => pubsub::peer_main(rest),
        "__shm-peer" => shm_cleanup::peer_main(rest),
        "__load" => load::child_main(rest),
        "__record" => record::recorder_main(rest),
        _ => return None,
    })
}
