//! Tick statistics for `log_stats`: how long ticks take and how often they overrun.

use std::time::Duration;

use mecha10_core::NodeStatus;

/// How often a stats line is logged, in the node's clock.
pub(super) const STATS_EVERY: Duration = Duration::from_secs(5);

/// Ticks of the current window. Durations of ticks are wall-clock measurements (the cost
/// of a tick is real CPU time whatever the clock); the window itself is measured on the
/// node's clock, so "25 ticks in 5.0 s" compares with `tick_rate_hz` in simulation too.
#[derive(Debug, Default)]
pub(super) struct TickStats {
    window_start: Duration,
    ticks: u64,
    total: Duration,
    max: Duration,
    overruns: u64,
    succeeded: u64,
    failed: u64,
}

impl TickStats {
    /// A window starting at `now`.
    pub(super) fn starting_at(now: Duration) -> Self {
        Self {
            window_start: now,
            ..Default::default()
        }
    }

    /// Counts a tick that cost `cost`; an overrun if it took longer than `period`.
    pub(super) fn record(&mut self, cost: Duration, period: Duration) {
        self.ticks += 1;
        self.total += cost;
        self.max = self.max.max(cost);
        if cost > period {
            self.overruns += 1;
        }
    }

    /// Counts a run of the tree that ended with `done`.
    pub(super) fn record_finish(&mut self, done: NodeStatus) {
        match done {
            NodeStatus::Success => self.succeeded += 1,
            NodeStatus::Failure => self.failed += 1,
            NodeStatus::Running => {}
        }
    }

    /// Whether a full window has passed at `now`.
    pub(super) fn is_due(&self, now: Duration) -> bool {
        now.saturating_sub(self.window_start) >= STATS_EVERY
    }

    /// The window's line (`None` if it holds no ticks), and a new window from `now`.
    pub(super) fn take_line(&mut self, now: Duration, period: Duration) -> Option<String> {
        let taken = std::mem::replace(self, TickStats::starting_at(now));
        if taken.ticks == 0 {
            return None;
        }
        let span = now.saturating_sub(taken.window_start).as_secs_f64();
        let mean = taken.total.as_secs_f64() / taken.ticks as f64;
        let runs = taken.succeeded + taken.failed;
        Some(format!(
            "tick stats: {} ticks in {span:.1} s, mean {:.3} ms, max {:.3} ms, {} overrun{} of the {:.1} ms period; {runs} run{} finished ({} succeeded, {} failed)",
            taken.ticks,
            mean * 1e3,
            taken.max.as_secs_f64() * 1e3,
            taken.overruns,
            if taken.overruns == 1 { "" } else { "s" },
            period.as_secs_f64() * 1e3,
            if runs == 1 { "" } else { "s" },
            taken.succeeded,
            taken.failed,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_reports_count_mean_max_and_overruns() {
        let period = Duration::from_millis(100);
        let mut stats = TickStats::starting_at(Duration::ZERO);
        stats.record(Duration::from_millis(10), period);
        stats.record(Duration::from_millis(150), period);
        stats.record_finish(NodeStatus::Success);
        stats.record_finish(NodeStatus::Failure);
        stats.record_finish(NodeStatus::Success);
        assert!(!stats.is_due(Duration::from_secs(4)));
        assert!(stats.is_due(Duration::from_secs(5)));
        let line = stats.take_line(Duration::from_secs(5), period).unwrap();
        assert_eq!(
            line,
            "tick stats: 2 ticks in 5.0 s, mean 80.000 ms, max 150.000 ms, 1 overrun of the 100.0 ms period; 3 runs finished (2 succeeded, 1 failed)"
        );
        assert_eq!(stats.take_line(Duration::from_secs(6), period), None);
    }
}
