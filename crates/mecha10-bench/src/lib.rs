//! Mecha10's benchmarks, each suite beside the peer it is compared with in the same run:
//!
//! | suite | measures | peer |
//! |---|---|---|
//! | `pubsub` | one-way latency between processes (8 B, 4 KB, 4 MB), 8 B throughput, in-process delivery, wake-up floors | raw zenoh, iceoryx2, Redis Streams (thread and tokio-task consumers) |
//! | `bt` | ns per full behavior-tree tick, 10/100/1000 nodes | `bonsai-bt` |
//! | `sim` | real-time factor of the headless simulator | the targets in `docs/PERFORMANCE.md` |
//! | `vision` | warm inference latency of tract and ort on two real graphs; the vision nodes end to end | onnxruntime from Python, bare inference |
//!
//! Run one with `cargo run --release -p mecha10-bench -- <suite> --json`; results are recorded
//! in `docs/PERFORMANCE.md`. Timing lives here, never in tests.
#![warn(missing_docs)]

pub mod bt;
mod iceoryx2_pubsub;
mod peer_process;
pub mod pubsub;
mod redis_streams;
pub mod sim;
mod timestamped_frame;
pub mod vision;
