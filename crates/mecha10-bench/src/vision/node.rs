//! A vision node end to end: a raw `Image` frame published on `/camera/rgb` to its JSON
//! message received, on one in-process bus and a simulated clock.

use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Result};
use mecha10_core::messages::{topics, Image};
use mecha10_core::messaging::Bus;
use mecha10_core::{Clock, Context, NodeImpl};
use serde::de::DeserializeOwned;

/// The node's `processing_rate_hz` in the suite: its fastest, so the rate never holds a
/// frame back once the clock has moved by [`PERIOD`].
pub(super) const RATE_HZ: f64 = 1000.0;
const PERIOD: Duration = Duration::from_millis(1);
/// How long the first frame may take to come back before it is sent again: the node may not
/// have subscribed yet when it went out.
const FIRST_REPLY: Duration = Duration::from_secs(2);
/// How long any later frame may take.
const REPLY: Duration = Duration::from_secs(60);

/// Milliseconds from publishing each frame to receiving the node's message about it, for
/// `iterations` frames after `warmup`. The frame's bytes are made before the clock starts
/// (that is the camera's work); the clock stops when the subscriber has decoded the reply.
///
/// The clock is simulated and moved by [`PERIOD`] before each frame, so the node's rate
/// limit lets every frame through at once, without timer granularity in the figure.
pub(super) async fn end_to_end<N, M>(
    name: &str,
    config: N::Config,
    output: &str,
    stamp_of: fn(&M) -> u64,
    image: &Image,
    warmup: usize,
    iterations: usize,
) -> Result<Vec<f64>>
where
    N: NodeImpl,
    M: DeserializeOwned + Send + 'static,
{
    let bus = Bus::in_process();
    let clock = Clock::simulated();
    let bench = Context::builder("vision-bench")
        .bus(bus.clone())
        .clock(clock.clone())
        .build()
        .await?;
    let mut replies = bench.subscribe::<M>(output).await?;
    let node = N::init(config).await?;
    let ctx = Context::builder(name)
        .bus(bus)
        .clock(clock.clone())
        .topics(N::default_topics())
        .build()
        .await?;
    let task = tokio::spawn(node.run(ctx));
    let mut frame = image.clone();
    let mut times = Vec::with_capacity(iterations);
    for i in 0..warmup + iterations {
        frame.timestamp_ns = i as u64 + 1;
        let bytes = frame.to_bytes();
        clock.advance(PERIOD);
        let start = Instant::now();
        bench
            .publish_bytes(topics::CAMERA_RGB, bytes.clone())
            .await?;
        let mut sent = 1;
        loop {
            let wait = if i == 0 { FIRST_REPLY } else { REPLY };
            match tokio::time::timeout(wait, replies.recv()).await {
                Ok(Some(reply)) => {
                    if stamp_of(&reply?) == frame.timestamp_ns {
                        break;
                    }
                }
                Ok(None) => bail!("{name}: the bus closed"),
                Err(_) if i == 0 && sent < 15 && !task.is_finished() => {
                    bench
                        .publish_bytes(topics::CAMERA_RGB, bytes.clone())
                        .await?;
                    sent += 1;
                }
                Err(_) => {
                    task.abort();
                    return Err(anyhow!(
                        "{name}: no message on {output} for frame {} within {:?}",
                        i + 1,
                        wait * sent
                    ));
                }
            }
        }
        if i >= warmup {
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    task.abort();
    Ok(times)
}
