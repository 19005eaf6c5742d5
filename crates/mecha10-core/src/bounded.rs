//! Numbers with a documented range: durations, rates and factors as config files and
//! command lines give them.
//!
//! A config number that becomes a [`Duration`] or a loop period must be finite and within
//! a range, or the conversion panics (`Duration::from_secs_f64(1e20)`), a loop spins
//! (`tick_rate_hz: 1e300`) or a run never ends. The types here check their [`Range`] when they
//! are read, so a bad value is a located config error naming the field, the range and the
//! value found (`dev.interval_secs: expected a number of seconds from 0.001 to 604800, found
//! the number 1e20`), and code that holds one converts it without a second check.
//!
//! ```
//! use mecha10_core::bounded::{Hz, Interval};
//!
//! #[derive(Debug, serde::Deserialize)]
//! struct Config {
//!     tick_rate_hz: Hz,
//!     interval_secs: Interval,
//! }
//! let doc = mecha10_jsonc::Document::parse("config.json", r#"{"tick_rate_hz": 20, "interval_secs": 1e20}"#)?;
//! let error = doc.deserialize_at::<Config>(&mecha10_jsonc::JsonPath::root()).unwrap_err();
//! assert_eq!(
//!     error.to_string(),
//!     "config.json:1:39: interval_secs: expected a number of seconds from 0.001 to 604800, found the number 1e20"
//! );
//! let hz: Hz = "20".parse()?;
//! assert_eq!(hz.period(), std::time::Duration::from_millis(50));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The ranges are documented in `docs/RELIABILITY.md`; a test keeps that table true.

use std::fmt;
use std::time::Duration;

use serde::de::{self, Unexpected};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A documented range of a number: `min..=max`, or `0` alone besides when `zero_ok`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// The smallest value allowed (besides `0` when `zero_ok`).
    pub min: f64,
    /// The largest value allowed.
    pub max: f64,
    /// Whether `0` is allowed although it is below `min` (it means "off" or "as fast as
    /// possible" where a field says so).
    pub zero_ok: bool,
    /// What it measures, as the error says it: "a number of seconds", "a rate in Hz".
    pub noun: &'static str,
}

impl Range {
    /// `min..=max` of `noun`.
    pub const fn new(noun: &'static str, min: f64, max: f64) -> Range {
        Range {
            min,
            max,
            zero_ok: false,
            noun,
        }
    }

    /// The same range, with `0` allowed too.
    pub const fn or_zero(self) -> Range {
        Range {
            zero_ok: true,
            ..self
        }
    }

    /// Whether `value` is in the range (never for NaN or an infinity).
    pub const fn contains(&self, value: f64) -> bool {
        (value >= self.min && value <= self.max) || (self.zero_ok && value == 0.0)
    }

    /// `value` if it is in the range, else the error's words: "expected ..., found ...".
    pub fn check(&self, value: f64) -> Result<f64, String> {
        if self.contains(value) {
            Ok(value)
        } else {
            Err(format!(
                "expected {}, found the number {}",
                self.expected(),
                number_words(value)
            ))
        }
    }

    /// What the range accepts, in words: "a number of seconds from 0.001 to 604800".
    pub fn expected(&self) -> String {
        let zero = if self.zero_ok { ", or 0" } else { "" };
        format!(
            "{} from {} to {}{zero}",
            self.noun,
            number_words(self.min),
            number_words(self.max)
        )
    }
}

/// A number as a user wrote it: `1e20`, `0.001`, `5`.
fn number_words(value: f64) -> String {
    if value != 0.0 && (value.abs() >= 1e6 || value.abs() < 1e-4) {
        format!("{value:e}")
    } else {
        value.to_string()
    }
}

/// One week: the longest duration or interval any config or command takes.
pub const MAX_SECONDS: f64 = 604_800.0;

/// The ranges every config and command line of Mecha10 uses. `docs/RELIABILITY.md` lists
/// them, and a test keeps that list true.
pub mod ranges {
    use super::{Range, MAX_SECONDS};

    const SECONDS: &str = "a number of seconds";
    const HZ: &str = "a rate in Hz";
    const METRES: &str = "a length in metres";

    /// A duration that may be zero: 0 to one week (a timer, a delay, a cooldown).
    pub const DURATION: Range = Range::new(SECONDS, 0.0, MAX_SECONDS);
    /// A duration that must pass: 1 ms to one week (a period, a timeout, `--for`).
    pub const INTERVAL: Range = Range::new(SECONDS, 0.001, MAX_SECONDS);
    /// A rate at which a node or a sensor does something: 0.001 Hz (once in 1000 s) to 1 kHz.
    pub const RATE: Range = Range::new(HZ, 0.001, 1000.0);
    /// Physics steps per simulated second: 10 to 10 000.
    pub const PHYSICS_RATE: Range = Range::new(HZ, 10.0, 10_000.0);
    /// Simulated seconds per wall-clock second: 0.01 to 1000, or 0 for as fast as possible.
    pub const SPEED: Range = Range::new("a factor", 0.01, 1000.0).or_zero();
    /// A robot's mass.
    pub const MASS: Range = Range::new("a mass in kg", 0.01, 10_000.0);
    /// A robot's size, a wheel's radius or base.
    pub const ROBOT_SIZE: Range = Range::new(METRES, 0.005, 10.0);
    /// A side of an arena.
    pub const ARENA_SIZE: Range = Range::new(METRES, 0.5, 1000.0);
    /// A wall, a floor tile, an object's scale or a sensor's reach.
    pub const DISTANCE: Range = Range::new(METRES, 0.001, 1000.0);
    /// A top speed.
    pub const SPEED_LIMIT: Range = Range::new("a speed in m/s or rad/s", 0.001, 100.0);
    /// A top acceleration (a million is "at once", for an ideal robot).
    pub const ACCELERATION_LIMIT: Range =
        Range::new("an acceleration in m/s² or rad/s²", 0.001, 1e6);
    /// A friction coefficient, a light's energy or a noise's standard deviation.
    pub const COEFFICIENT: Range = Range::new("a number", 0.0, 100.0);
    /// A share of one, such as a confidence or an overlap.
    pub const FRACTION: Range = Range::new("a fraction", 0.0, 1.0);
    /// A language model's sampling temperature, as chat-completions APIs take it.
    pub const TEMPERATURE: Range = Range::new("a sampling temperature", 0.0, 2.0);
    /// A topic's queue or history: 1 to 100 000 messages, a whole number.
    pub const QUEUE_DEPTH: Range = Range::new("a whole number of messages", 1.0, 100_000.0);

    /// Every range with its name, for the documentation's table.
    pub const ALL: &[(&str, Range)] = &[
        ("DURATION", DURATION),
        ("INTERVAL", INTERVAL),
        ("RATE", RATE),
        ("PHYSICS_RATE", PHYSICS_RATE),
        ("SPEED", SPEED),
        ("MASS", MASS),
        ("ROBOT_SIZE", ROBOT_SIZE),
        ("ARENA_SIZE", ARENA_SIZE),
        ("DISTANCE", DISTANCE),
        ("SPEED_LIMIT", SPEED_LIMIT),
        ("ACCELERATION_LIMIT", ACCELERATION_LIMIT),
        ("COEFFICIENT", COEFFICIENT),
        ("FRACTION", FRACTION),
        ("TEMPERATURE", TEMPERATURE),
        ("QUEUE_DEPTH", QUEUE_DEPTH),
    ];
}

/// The error of parsing a bounded number from text (a command-line argument).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutOfRange(String);

impl fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for OutOfRange {}

fn parse_in(range: &Range, text: &str) -> Result<f64, OutOfRange> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| OutOfRange(format!("expected {}, found `{text}`", range.expected())))?;
    range.check(value).map_err(OutOfRange)
}

fn deserialize_in<'de, D: Deserializer<'de>>(range: &Range, d: D) -> Result<f64, D::Error> {
    let value = f64::deserialize(d)?;
    if range.contains(value) {
        return Ok(value);
    }
    // As [`number_words`] writes it: whole numbers below a million as integers.
    let found = if value.fract() == 0.0 && value.abs() < 1e6 {
        Unexpected::Signed(value as i64)
    } else {
        Unexpected::Float(value)
    };
    Err(de::Error::invalid_value(found, &range.expected().as_str()))
}

macro_rules! bounded {
    ($(#[$doc:meta])* $name:ident, $range:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
        pub struct $name(f64);

        impl $name {
            /// The range every value of this type is in.
            pub const RANGE: Range = $range;

            /// `value`, if it is in [`Self::RANGE`]; else the error's words.
            pub fn new(value: f64) -> Result<Self, OutOfRange> {
                Self::RANGE.check(value).map(Self).map_err(OutOfRange)
            }

            /// A value written in the code, such as a default. Out of range it panics, at
            /// compile time where it is a `const`: it is for literals, never for input.
            pub const fn literal(value: f64) -> Self {
                assert!(Self::RANGE.contains(value), "literal out of its documented range");
                Self(value)
            }

            /// The number.
            pub fn get(self) -> f64 {
                self.0
            }
        }

        impl std::str::FromStr for $name {
            type Err = OutOfRange;
            fn from_str(text: &str) -> Result<Self, OutOfRange> {
                parse_in(&Self::RANGE, text).map(Self)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                fmt::Display::fmt(&self.0, f)
            }
        }

        impl From<$name> for f64 {
            fn from(value: $name) -> f64 {
                value.0
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_f64(self.0)
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                deserialize_in(&Self::RANGE, d).map(Self)
            }
        }
    };
}

bounded!(
    /// A duration in seconds that may be zero: [`ranges::DURATION`].
    Seconds,
    ranges::DURATION
);

bounded!(
    /// A duration in seconds that must pass, such as a period or a timeout:
    /// [`ranges::INTERVAL`].
    Interval,
    ranges::INTERVAL
);

bounded!(
    /// A rate in Hz: [`ranges::RATE`].
    Hz,
    ranges::RATE
);

bounded!(
    /// Physics steps per simulated second: [`ranges::PHYSICS_RATE`].
    PhysicsHz,
    ranges::PHYSICS_RATE
);

bounded!(
    /// Simulated seconds per wall-clock second, `0` for as fast as possible:
    /// [`ranges::SPEED`].
    Speed,
    ranges::SPEED
);

bounded!(
    /// A top speed, m/s or rad/s: [`ranges::SPEED_LIMIT`].
    SpeedLimit,
    ranges::SPEED_LIMIT
);

bounded!(
    /// A top acceleration, m/s² or rad/s²: [`ranges::ACCELERATION_LIMIT`].
    AccelerationLimit,
    ranges::ACCELERATION_LIMIT
);

bounded!(
    /// A robot's size, a wheel's radius or the distance between its wheels, in metres:
    /// [`ranges::ROBOT_SIZE`].
    RobotSize,
    ranges::ROBOT_SIZE
);

bounded!(
    /// A share of one, 0 to 1, such as a confidence threshold: [`ranges::FRACTION`].
    Fraction,
    ranges::FRACTION
);

bounded!(
    /// A language model's sampling temperature, 0 to 2: [`ranges::TEMPERATURE`].
    Temperature,
    ranges::TEMPERATURE
);

impl Seconds {
    /// As a [`Duration`]; never panics, thanks to the range.
    pub fn duration(self) -> Duration {
        Duration::from_secs_f64(self.0)
    }
}

impl Interval {
    /// As a [`Duration`], at least 1 ms.
    pub fn duration(self) -> Duration {
        Duration::from_secs_f64(self.0)
    }
}

/// A topic's queue or history size: [`ranges::QUEUE_DEPTH`], a whole number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct QueueDepth(usize);

impl QueueDepth {
    /// The range every value of this type is in.
    pub const RANGE: Range = ranges::QUEUE_DEPTH;

    /// The number of messages.
    pub fn get(self) -> usize {
        self.0
    }
}

impl fmt::Display for QueueDepth {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl Serialize for QueueDepth {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(self.0 as u64)
    }
}

impl<'de> Deserialize<'de> for QueueDepth {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let value = deserialize_in(&Self::RANGE, d)?;
        if value.fract() != 0.0 {
            return Err(de::Error::invalid_value(
                Unexpected::Float(value),
                &Self::RANGE.expected().as_str(),
            ));
        }
        Ok(Self(value as usize))
    }
}

impl Hz {
    /// The time between two events at this rate: 1 ms to 1000 s.
    pub fn period(self) -> Duration {
        Duration::from_secs_f64(1.0 / self.0)
    }
}

impl Speed {
    /// `None` for as fast as possible (0), else the factor.
    pub fn factor(self) -> Option<f64> {
        (self.0 > 0.0).then_some(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_jsonc::{Document, JsonPath};

    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Sample {
        #[serde(default)]
        delay: Option<Seconds>,
        #[serde(default)]
        every: Option<Interval>,
        #[serde(default)]
        rate: Option<Hz>,
        #[serde(default)]
        speed: Option<Speed>,
    }

    fn error_of(text: &str) -> String {
        let doc = Document::parse("t.json", text).unwrap();
        doc.deserialize_at::<Sample>(&JsonPath::root())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn huge_and_tiny_numbers_are_range_errors_naming_the_field() {
        assert_eq!(
            error_of(r#"{"every": 1e20}"#),
            "t.json:1:11: every: expected a number of seconds from 0.001 to 604800, found the number 1e20"
        );
        assert_eq!(
            error_of(r#"{"rate": 1e-300}"#),
            "t.json:1:10: rate: expected a rate in Hz from 0.001 to 1000, found the number 1e-300"
        );
        assert_eq!(
            error_of(r#"{"rate": 0}"#),
            "t.json:1:10: rate: expected a rate in Hz from 0.001 to 1000, found the number 0"
        );
        assert_eq!(
            error_of(r#"{"delay": -1}"#),
            "t.json:1:11: delay: expected a number of seconds from 0 to 604800, found the number -1"
        );
        assert!(error_of(r#"{"speed": 1e-300}"#).contains("from 0.01 to 1000, or 0"));
    }

    #[test]
    fn values_in_range_convert_without_panicking() {
        let doc = Document::parse(
            "t.json",
            r#"{"delay": 0, "every": 0.001, "rate": 1000, "speed": 0}"#,
        )
        .unwrap();
        let s: Sample = doc.deserialize_at(&JsonPath::root()).unwrap();
        assert_eq!(s.delay.unwrap().duration(), Duration::ZERO);
        assert_eq!(s.every.unwrap().duration(), Duration::from_millis(1));
        assert_eq!(s.rate.unwrap().period(), Duration::from_millis(1));
        assert_eq!(s.speed.unwrap().factor(), None);
        for extreme in [Seconds::RANGE.max, Interval::RANGE.min] {
            let _ = Interval::new(extreme).map(Interval::duration);
        }
        assert_eq!(Hz::new(0.001).unwrap().period(), Duration::from_secs(1000));
    }

    #[test]
    fn the_documented_table_is_the_ranges_in_force() {
        let doc = include_str!("../../../docs/RELIABILITY.md");
        for (name, range) in ranges::ALL {
            let zero = if range.zero_ok { ", or 0" } else { "" };
            let row = format!(
                "| `{name}` | {} | {} | {}{zero} |",
                range.noun,
                number_words(range.min),
                number_words(range.max)
            );
            assert!(
                doc.contains(&row),
                "docs/RELIABILITY.md lacks the row {row}"
            );
        }
        let rows = doc
            .lines()
            .filter(|l| {
                l.strip_prefix("| `")
                    .is_some_and(|r| r.starts_with(char::is_uppercase))
            })
            .count();
        assert_eq!(
            rows,
            ranges::ALL.len(),
            "a documented range that the code does not have"
        );
    }

    #[test]
    fn command_line_text_parses_with_the_same_words() {
        assert_eq!(
            "1e20".parse::<Interval>().unwrap_err().to_string(),
            "expected a number of seconds from 0.001 to 604800, found the number 1e20"
        );
        assert_eq!(
            "fast".parse::<Hz>().unwrap_err().to_string(),
            "expected a rate in Hz from 0.001 to 1000, found `fast`"
        );
        assert!("nan".parse::<Seconds>().is_err());
        assert!("inf".parse::<Seconds>().is_err());
        assert_eq!("2.5".parse::<Seconds>().unwrap().get(), 2.5);
    }

    #[test]
    fn no_number_makes_a_conversion_panic() {
        for bits in [
            0u64,
            1,
            f64::MIN_POSITIVE.to_bits(),
            1e-300f64.to_bits(),
            0.0009f64.to_bits(),
            1e300f64.to_bits(),
            f64::MAX.to_bits(),
            f64::NAN.to_bits(),
            f64::INFINITY.to_bits(),
            (-1.0f64).to_bits(),
        ] {
            let v = f64::from_bits(bits);
            let _ = Seconds::new(v).map(Seconds::duration);
            let _ = Interval::new(v).map(Interval::duration);
            let _ = Hz::new(v).map(Hz::period);
            let _ = Speed::new(v).map(Speed::factor);
        }
    }
}
