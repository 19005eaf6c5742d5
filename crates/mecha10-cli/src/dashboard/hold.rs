//! Holding a drive key: a terminal reports a key held down as one press, then, after its
//! repeat delay (typically 250–660 ms), repeats at 25–33 Hz, and never reports the release.
//! [`KeyHold`] turns that stream into a held command: it drives from the press, is renewed on
//! `/teleop/cmd` often enough for teleop's keyboard timeout, and is released (one zero) a few
//! repeat intervals after the last repeat, as ROS 2's `teleop_twist_keyboard` holds the last
//! command while keys repeat. A terminal that does report releases ends the hold at once.
//!
//! It reads no clock: every call says what time it is, so the dashboard feeds it the wall
//! clock and the tests a simulated one.

use std::time::Duration;

use ratatui::crossterm::event::KeyCode;

/// How long a first press holds while the terminal has not started repeating: longer than the
/// common repeat delays (X11's default is 660 ms), so a held key drives without a gap.
pub(crate) const FIRST_HOLD: Duration = Duration::from_millis(700);
/// After repeats began, the hold lasts this many repeat intervals past the last repeat...
const INTERVALS: u32 = 3;
/// ...but no less than this (a 30 Hz repeat jitters by a frame or two over ssh and tmux)...
pub(crate) const MIN_GRACE: Duration = Duration::from_millis(100);
/// ...and no more than this (also the grace after the first repeat, before an interval is
/// known).
pub(crate) const MAX_GRACE: Duration = Duration::from_millis(300);
/// How often a held command is sent again: well inside teleop's default keyboard timeout
/// (0.5 s), which therefore never ends a hold, only a dashboard that went away.
pub(crate) const RENEW: Duration = Duration::from_millis(100);

/// A velocity, m/s forward and rad/s turning.
pub(crate) type Velocity = (f64, f64);

#[derive(Debug, Clone, PartialEq)]
struct Held {
    key: KeyCode,
    command: Velocity,
    /// The last event of the key: its press or a repeat.
    last: Duration,
    /// Whether the terminal has repeated it yet.
    repeating: bool,
    /// The time between its last two repeats.
    interval: Option<Duration>,
    /// When the command was last sent.
    sent: Duration,
}

impl Held {
    fn release_at(&self) -> Duration {
        let grace = match (self.repeating, self.interval) {
            (false, _) => FIRST_HOLD,
            (true, None) => MAX_GRACE,
            (true, Some(interval)) => (interval * INTERVALS).clamp(MIN_GRACE, MAX_GRACE),
        };
        self.last + grace
    }
}

/// The held drive key, if any.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct KeyHold {
    held: Option<Held>,
}

impl KeyHold {
    /// `key`, which drives at `command`, was pressed or repeated at `now`. Returns the command
    /// to send at once: a new key's, or nothing for a repeat of the held one (the hold is
    /// renewed by [`KeyHold::due`]).
    pub(crate) fn press(
        &mut self,
        key: KeyCode,
        command: Velocity,
        now: Duration,
    ) -> Option<Velocity> {
        match &mut self.held {
            Some(held) if held.key == key && now < held.release_at() => {
                if held.repeating {
                    held.interval = Some(now.saturating_sub(held.last));
                }
                held.repeating = true;
                held.last = now;
                None
            }
            _ => {
                self.held = Some(Held {
                    key,
                    command,
                    last: now,
                    repeating: false,
                    interval: None,
                    sent: now,
                });
                Some(command)
            }
        }
    }

    /// The terminal reported `key`'s release: the hold ends at once if it was that key's.
    /// Returns the zero to send.
    pub(crate) fn key_released(&mut self, key: KeyCode) -> Option<Velocity> {
        match &self.held {
            Some(held) if held.key == key => self.release(),
            _ => None,
        }
    }

    /// Ends the hold (a stop key, the e-stop, leaving the pane). Returns the zero to send if
    /// a key was held.
    pub(crate) fn release(&mut self) -> Option<Velocity> {
        self.held.take().map(|_| (0.0, 0.0))
    }

    /// What to send at `now`: zero once the hold has run out (it then ends), the held command
    /// again when it is due for renewal, else nothing.
    pub(crate) fn due(&mut self, now: Duration) -> Option<Velocity> {
        let held = self.held.as_mut()?;
        if now >= held.release_at() {
            return self.release();
        }
        if now >= held.sent + RENEW {
            held.sent = now;
            return Some(held.command);
        }
        None
    }

    /// When [`KeyHold::due`] next has something to say; `None` while nothing is held.
    pub(crate) fn next_wake(&self) -> Option<Duration> {
        self.held
            .as_ref()
            .map(|held| held.release_at().min(held.sent + RENEW))
    }

    /// The held key and its command.
    pub(crate) fn held(&self) -> Option<(KeyCode, Velocity)> {
        self.held.as_ref().map(|held| (held.key, held.command))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_core::Clock;

    const W: KeyCode = KeyCode::Char('w');
    const FORWARD: Velocity = (0.3, 0.0);
    const ZERO: Velocity = (0.0, 0.0);

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    /// A terminal holding `key` from `at` for `held`: the press, then repeats every `interval`
    /// from `delay` on, as long as the key is down.
    fn keystrokes(
        at: Duration,
        held: Duration,
        delay: Duration,
        interval: Duration,
    ) -> Vec<Duration> {
        let mut times = vec![at];
        let mut t = at + delay;
        while t <= at + held {
            times.push(t);
            t += interval;
        }
        times
    }

    /// Runs the hold against those key events on a simulated clock, stepping it to each event
    /// and each wake-up in turn; returns what was sent, and when.
    fn drive(strokes: &[Duration], until: Duration) -> Vec<(Duration, Velocity)> {
        let clock = Clock::simulated();
        let mut hold = KeyHold::default();
        let mut sent = Vec::new();
        let mut strokes = strokes.iter().copied().peekable();
        loop {
            let next = [strokes.peek().copied(), hold.next_wake()]
                .into_iter()
                .flatten()
                .min();
            let Some(next) = next.filter(|&t| t <= until) else {
                return sent;
            };
            clock.advance_to(next);
            let now = clock.now();
            if strokes.peek() == Some(&now) {
                strokes.next();
                if let Some(v) = hold.press(W, FORWARD, now) {
                    sent.push((now, v));
                }
            }
            if let Some(v) = hold.due(now) {
                sent.push((now, v));
            }
        }
    }

    /// The longest time between two sends of the command while it is held.
    fn longest_gap(sent: &[(Duration, Velocity)]) -> Duration {
        sent.windows(2)
            .filter(|w| w[1].1 != ZERO)
            .map(|w| w[1].0 - w[0].0)
            .max()
            .unwrap_or_default()
    }

    #[test]
    fn a_held_key_drives_through_the_repeat_delay_and_stops_a_few_repeats_after_the_last() {
        // 2 s held: a 500 ms delay, then 30 Hz.
        let strokes = keystrokes(ms(1000), ms(2000), ms(500), ms(33));
        let last = *strokes.last().unwrap();
        let sent = drive(&strokes, ms(10_000));
        assert_eq!(
            sent.first(),
            Some(&(ms(1000), FORWARD)),
            "at once on the press"
        );
        assert!(
            longest_gap(&sent) <= RENEW,
            "renewed every {RENEW:?}: {sent:?}"
        );
        assert!(sent[..sent.len() - 1].iter().all(|(_, v)| *v == FORWARD));
        let (stop_at, stop) = *sent.last().unwrap();
        assert_eq!(stop, ZERO, "one zero at the end");
        // Three intervals of 33 ms, raised to the 100 ms floor.
        assert_eq!(stop_at, last + MIN_GRACE);
        assert_eq!(sent.iter().filter(|(_, v)| *v == ZERO).count(), 1);
    }

    #[test]
    fn a_slow_repeat_holds_for_three_of_its_intervals() {
        // macOS's slowest repeat: 90 ms apart.
        let strokes = keystrokes(ms(0), ms(1500), ms(400), ms(90));
        let last = *strokes.last().unwrap();
        let sent = drive(&strokes, ms(5000));
        assert_eq!(sent.last(), Some(&(last + ms(270), ZERO)));
        assert!(sent[..sent.len() - 1].iter().all(|(_, v)| *v == FORWARD));
    }

    #[test]
    fn x11s_660_ms_delay_is_bridged_without_a_stop() {
        let strokes = keystrokes(ms(0), ms(1200), ms(660), ms(40));
        let sent = drive(&strokes, ms(5000));
        assert_eq!(sent.iter().filter(|(_, v)| *v == ZERO).count(), 1);
        assert_eq!(sent.last().unwrap().1, ZERO);
    }

    #[test]
    fn a_tap_drives_for_the_first_hold_only() {
        let sent = drive(&[ms(200)], ms(5000));
        assert_eq!(sent.first(), Some(&(ms(200), FORWARD)));
        assert_eq!(sent.last(), Some(&(ms(200) + FIRST_HOLD, ZERO)));
        // Renewed meanwhile: teleop's 0.5 s keyboard timeout never ends it early.
        assert!(longest_gap(&sent) <= RENEW);
    }

    #[test]
    fn another_key_takes_over_at_once_and_a_reported_release_ends_the_hold() {
        let mut hold = KeyHold::default();
        assert_eq!(hold.press(W, FORWARD, ms(0)), Some(FORWARD));
        assert_eq!(hold.press(W, FORWARD, ms(500)), None, "a repeat");
        let left = (0.0, 1.0);
        assert_eq!(hold.press(KeyCode::Left, left, ms(520)), Some(left));
        assert_eq!(hold.held(), Some((KeyCode::Left, left)));
        assert_eq!(hold.key_released(W), None, "not the held key");
        assert_eq!(hold.key_released(KeyCode::Left), Some(ZERO));
        assert_eq!(hold.held(), None);
        assert_eq!(hold.next_wake(), None);
        assert_eq!(hold.release(), None, "nothing to stop twice");
    }

    #[test]
    fn a_press_after_the_hold_ran_out_is_a_new_press() {
        let mut hold = KeyHold::default();
        hold.press(W, FORWARD, ms(0));
        assert_eq!(hold.due(FIRST_HOLD), Some(ZERO));
        assert_eq!(hold.press(W, FORWARD, FIRST_HOLD + ms(10)), Some(FORWARD));
    }
}
