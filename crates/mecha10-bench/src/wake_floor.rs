//! `pubsub`'s wake-up floors: one-way wake-up latency across threads through a Unix datagram
//! socket, the least any transport that wakes a sleeping subscriber can cost on this machine.

use std::time::Duration;

use anyhow::Result;
use mecha10_messaging::wall_clock_ns;
use serde_json::Value;

use crate::pubsub::summarize;

/// Who waits for the datagram.
#[derive(Clone, Copy)]
pub(crate) enum WakeReceiver {
    Thread,
    Tokio,
}

/// One-way wake-up latency across threads through a Unix datagram socket: the floor under
/// any transport that wakes a sleeping subscriber.
pub(crate) fn wake_floor(receiver: WakeReceiver) -> Result<Value> {
    use std::os::unix::net::UnixDatagram;
    const SAMPLES: usize = 1000;
    let (tx, rx) = UnixDatagram::pair()?;
    let sender = std::thread::spawn(move || -> Result<()> {
        std::thread::sleep(Duration::from_millis(100));
        for _ in 0..SAMPLES + 20 {
            tx.send(&wall_clock_ns().to_le_bytes())?;
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    });
    let mut samples = Vec::with_capacity(SAMPLES + 20);
    let mut buf = [0u8; 8];
    match receiver {
        WakeReceiver::Thread => {
            while samples.len() < SAMPLES + 20 {
                rx.recv(&mut buf)?;
                samples.push(wall_clock_ns().saturating_sub(u64::from_le_bytes(buf)));
            }
        }
        WakeReceiver::Tokio => {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()?;
            samples = rt.block_on(async move {
                rx.set_nonblocking(true)?;
                let rx = tokio::net::UnixDatagram::from_std(rx)?;
                let mut samples = Vec::with_capacity(SAMPLES + 20);
                while samples.len() < SAMPLES + 20 {
                    rx.recv(&mut buf).await?;
                    samples.push(wall_clock_ns().saturating_sub(u64::from_le_bytes(buf)));
                }
                Ok::<_, anyhow::Error>(samples)
            })?;
        }
    }
    sender
        .join()
        .map_err(|_| anyhow::anyhow!("sender panicked"))??;
    Ok(summarize(samples.split_off(20)))
}
