//! The layout of every measured message of the pubsub suite, one for all transports:
//!
//! | bytes | holds |
//! |---|---|
//! | 0..8 | the publisher's wall clock before it took the buffer (0: a warm-up message) |
//! | 8..16 | (messages of 16 bytes or more) its wall clock once the buffer was filled |
//!
//! The subscriber subtracts both from its own wall clock on arrival. The first difference is
//! one-way latency with the fill included. The second is what the transport added on top of
//! the producer's fill of that same message.

use mecha10_messaging::wall_clock_ns;
use serde_json::Value;

/// Fills `buf` with `fill`, as a producer writing a fresh frame would, then stamps it.
pub(crate) fn stamp(buf: &mut [u8], t0: u64, fill: u8) {
    buf.fill(fill);
    stamp_header(buf, t0);
}

/// Writes the header of an already filled frame; `t0 == 0` marks a warm-up message.
pub(crate) fn stamp_header(buf: &mut [u8], t0: u64) {
    buf[..8].copy_from_slice(&t0.to_le_bytes());
    if let Some(filled) = buf.get_mut(8..16) {
        let at = if t0 == 0 { 0 } else { wall_clock_ns() };
        filled.copy_from_slice(&at.to_le_bytes());
    }
}

/// The arrivals a subscriber has timed.
#[derive(Default)]
pub(crate) struct Arrivals {
    one_way: Vec<u64>,
    after_fill: Vec<u64>,
}

impl Arrivals {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Self {
            one_way: Vec::with_capacity(n),
            after_fill: Vec::with_capacity(n),
        }
    }

    /// Times one frame that arrived at `now`; warm-up frames are not counted.
    pub(crate) fn record(&mut self, frame: &[u8], now: u64) {
        let word = |at: usize| {
            frame
                .get(at..at + 8)
                .and_then(|b| b.try_into().ok())
                .map(u64::from_le_bytes)
        };
        let Some(t0) = word(0).filter(|&t| t != 0) else {
            return;
        };
        self.one_way.push(now.saturating_sub(t0));
        if let Some(filled) = word(8).filter(|&t| t != 0) {
            self.after_fill.push(now.saturating_sub(filled));
        }
    }

    /// How many measured frames arrived.
    pub(crate) fn len(&self) -> usize {
        self.one_way.len()
    }

    /// `summarize` of one-way latency, with `minus_fill` (one-way minus the producer's fill of
    /// the same message) beside it for frames that carry their fill time.
    pub(crate) fn summary(self) -> Value {
        let mut value = crate::pubsub::summarize(self.one_way);
        if !self.after_fill.is_empty() {
            value["minus_fill"] = crate::pubsub::summarize(self.after_fill);
        }
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_8_byte_frame_carries_only_its_start() {
        let mut frame = [0u8; 8];
        stamp(&mut frame, 1000, 7);
        assert_eq!(frame, 1000u64.to_le_bytes());
        let mut arrivals = Arrivals::default();
        arrivals.record(&frame, 3000);
        let summary = arrivals.summary();
        assert_eq!(summary["p50_us"], 2.0);
        assert!(summary.get("minus_fill").is_none());
    }

    #[test]
    fn a_large_frame_carries_its_fill_time_and_its_fill() {
        let mut frame = vec![0u8; 64];
        let t0 = wall_clock_ns();
        stamp(&mut frame, t0, 9);
        assert_eq!(frame[..8], t0.to_le_bytes());
        let filled = u64::from_le_bytes(frame[8..16].try_into().expect("8 bytes"));
        assert!(filled >= t0);
        assert!(frame[16..].iter().all(|&b| b == 9));
        let mut arrivals = Arrivals::default();
        arrivals.record(&frame, filled + 5000);
        assert_eq!(arrivals.summary()["minus_fill"]["p50_us"], 5.0);
    }

    #[test]
    fn warm_up_frames_are_not_counted() {
        let mut frame = vec![0u8; 64];
        stamp(&mut frame, 0, 1);
        let mut arrivals = Arrivals::default();
        arrivals.record(&frame, 5000);
        assert_eq!(arrivals.len(), 0);
    }
}
