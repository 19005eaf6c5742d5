//! The built-in actions: `wander`, `move`, `timer`, `sensor_check`, `stop`, `idle`.
//!
//! Each is a small synchronous state machine over the tick's time and the tree's [`Io`];
//! none allocates or awaits while ticking.

use std::time::Duration;

use mecha10_core::bounded::{ranges, Range};
use mecha10_core::messages::{topics, Twist};
use mecha10_core::messaging::TopicPath;
use mecha10_core::NodeStatus;
use mecha10_jsonc::{Document, Error, JsonPath};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use serde_json::Value;

use crate::io::Io;
use crate::parse::describe;
use crate::tree::Now;

/// The built-in action a registry name stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum BuiltinAction {
    Wander,
    Move,
    Timer,
    SensorCheck,
    Stop,
    Idle,
}

impl BuiltinAction {
    pub(crate) const ALL: [BuiltinAction; 6] = [
        BuiltinAction::Wander,
        BuiltinAction::Move,
        BuiltinAction::Timer,
        BuiltinAction::SensorCheck,
        BuiltinAction::Stop,
        BuiltinAction::Idle,
    ];

    pub(crate) fn name(self) -> &'static str {
        match self {
            BuiltinAction::Wander => "wander",
            BuiltinAction::Move => "move",
            BuiltinAction::Timer => "timer",
            BuiltinAction::SensorCheck => "sensor_check",
            BuiltinAction::Stop => "stop",
            BuiltinAction::Idle => "idle",
        }
    }

    /// Builds the action from its `config` (at `config_path`, or absent at `node_path`),
    /// pushing every mistake found onto `errors`.
    pub(crate) fn build(
        self,
        at: &ConfigAt<'_>,
        io: &mut Io,
        errors: &mut Vec<Error>,
    ) -> Option<Action> {
        let action = match self {
            BuiltinAction::Wander => {
                let c: WanderConfig = at.deserialize(errors)?;
                let topic = at.topic(&c.topic, errors);
                let linear = at.finite("linear_speed", c.linear_speed, errors);
                let angular = at
                    .finite("angular_speed", c.angular_speed, errors)
                    .map(f64::abs);
                let interval = at.seconds(
                    "change_interval_secs",
                    c.change_interval_secs,
                    false,
                    errors,
                );
                let obstacle_topic = at.topic_at("obstacle_topic", &c.obstacle_topic, errors);
                let avoid_distance = at.within(
                    "avoid_distance",
                    c.avoid_distance,
                    &ranges::DISTANCE.or_zero(),
                    errors,
                );
                let seed = c.seed.unwrap_or_else(random_seed);
                let avoid_distance = avoid_distance?;
                // Turning away off: the obstacle topic is neither read nor listed.
                let obstacle = match avoid_distance > 0.0 {
                    true => Some(io.sensor_slot(&obstacle_topic?)),
                    false => None,
                };
                Action::Wander(Box::new(Wander {
                    topic: io.command_slot(&topic?),
                    linear: linear?,
                    angular_speed: angular?,
                    interval: interval?,
                    obstacle,
                    avoid_distance,
                    rng: SplitMix64(seed),
                    angular: 0.0,
                    next_change: None,
                    turning: None,
                }))
            }
            BuiltinAction::Move => {
                let c: MoveConfig = at.deserialize(errors)?;
                let topic = at.topic(&c.topic, errors);
                let linear = at.finite("linear", c.linear, errors);
                let angular = at.finite("angular", c.angular, errors);
                let duration = at.seconds("duration_secs", c.duration_secs, true, errors);
                Action::Move(Move {
                    topic: io.command_slot(&topic?),
                    twist: Twist {
                        linear: linear?,
                        angular: angular?,
                    },
                    duration: duration?,
                    started: None,
                })
            }
            BuiltinAction::Timer => {
                let c: TimerConfig = at.deserialize(errors)?;
                let duration = at.seconds("duration_secs", c.duration_secs, true, errors)?;
                Action::Timer(Timer {
                    duration,
                    started: None,
                })
            }
            BuiltinAction::SensorCheck => {
                let c: SensorCheckConfig = at.deserialize(errors)?;
                let topic = at.topic(&c.topic, errors);
                let field = at.field_path(&c.field, errors);
                let threshold = at.threshold(c.operator, &c.threshold, errors);
                Action::SensorCheck(Box::new(SensorCheck {
                    sensor: io.sensor_slot(&topic?),
                    field: field?,
                    operator: c.operator,
                    threshold: threshold?,
                }))
            }
            BuiltinAction::Stop => {
                let c: StopConfig = at.deserialize(errors)?;
                Action::Stop {
                    topic: io.command_slot(&at.topic(&c.topic, errors)?),
                }
            }
            BuiltinAction::Idle => {
                let _: IdleConfig = at.deserialize(errors)?;
                Action::Idle
            }
        };
        Some(action)
    }
}

/// The motion actions' topic when their config names none: the path the executor's
/// `cmd_vel` has by default, so the executor's `topics` remaps it ([`crate::command_topic`]).
fn default_cmd_vel() -> String {
    topics::CMD_VEL.to_owned()
}

fn default_change_interval() -> f64 {
    3.0
}

/// Where `wander` looks for obstacles ahead: the obstacle sensor's topic, whose messages
/// carry `distance` in metres ([`mecha10_core::messages::ObstacleDistance`]).
fn default_obstacle_topic() -> String {
    topics::OBSTACLE.to_owned()
}

/// How near an obstacle ahead makes `wander` turn away, m: the distance at which the spec's
/// `explore` tree backs off.
fn default_avoid_distance() -> f64 {
    0.5
}

/// `wander` turns until the way ahead is clear for this many times `avoid_distance`, so
/// that it does not set off again into the obstacle it has just turned from.
const CLEAR_FACTOR: f64 = 2.0;

/// While turning away, `wander` backs off at this fraction of `linear_speed`.
const BACK_OFF: f64 = 0.5;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WanderConfig {
    #[serde(default = "default_cmd_vel")]
    topic: String,
    linear_speed: f64,
    angular_speed: f64,
    #[serde(default = "default_change_interval")]
    change_interval_secs: f64,
    #[serde(default = "default_obstacle_topic")]
    obstacle_topic: String,
    #[serde(default = "default_avoid_distance")]
    avoid_distance: f64,
    #[serde(default)]
    seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MoveConfig {
    #[serde(default = "default_cmd_vel")]
    topic: String,
    #[serde(default)]
    linear: f64,
    #[serde(default)]
    angular: f64,
    duration_secs: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimerConfig {
    duration_secs: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorCheckConfig {
    topic: String,
    field: String,
    operator: Operator,
    threshold: Value,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StopConfig {
    #[serde(default = "default_cmd_vel")]
    topic: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IdleConfig {}

/// How `sensor_check` compares the field with its threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum Operator {
    LessThan,
    LessEqual,
    GreaterThan,
    GreaterEqual,
    Equal,
    NotEqual,
}

impl Operator {
    fn is_ordering(self) -> bool {
        !matches!(self, Operator::Equal | Operator::NotEqual)
    }

    fn name(self) -> &'static str {
        match self {
            Operator::LessThan => "less_than",
            Operator::LessEqual => "less_equal",
            Operator::GreaterThan => "greater_than",
            Operator::GreaterEqual => "greater_equal",
            Operator::Equal => "equal",
            Operator::NotEqual => "not_equal",
        }
    }
}

/// Where an action's config is, for deserializing it and pointing errors into it.
pub(crate) struct ConfigAt<'a> {
    pub(crate) doc: &'a Document,
    /// The `{"type": "node", ...}` object.
    pub(crate) node_path: JsonPath,
    /// Whether the node has a `config`.
    pub(crate) present: bool,
}

impl ConfigAt<'_> {
    fn config_path(&self) -> JsonPath {
        self.node_path.clone().key("config")
    }

    fn field(&self, key: &str) -> JsonPath {
        self.config_path().key(key)
    }

    fn deserialize<T: DeserializeOwned>(&self, errors: &mut Vec<Error>) -> Option<T> {
        if self.present {
            return self
                .doc
                .deserialize_at(&self.config_path())
                .map_err(|e| errors.push(e))
                .ok();
        }
        match serde_json::from_value(Value::Object(Default::default())) {
            Ok(config) => Some(config),
            Err(e) => {
                let hint = Some(r#"add "config": {...} with the action's settings"#.to_owned());
                errors.push(Error::at(
                    self.doc,
                    &self.node_path,
                    format!("config: {e}"),
                    hint,
                ));
                None
            }
        }
    }

    fn invalid(&self, key: &str, message: String, errors: &mut Vec<Error>) {
        errors.push(Error::at(self.doc, &self.field(key), message, None));
    }

    fn topic(&self, topic: &str, errors: &mut Vec<Error>) -> Option<TopicPath> {
        self.topic_at("topic", topic, errors)
    }

    fn topic_at(&self, key: &str, topic: &str, errors: &mut Vec<Error>) -> Option<TopicPath> {
        match TopicPath::new(topic) {
            Ok(path) => Some(path),
            Err(e) => {
                errors.push(Error::at(self.doc, &self.field(key), e.to_string(), None));
                None
            }
        }
    }

    fn within(&self, key: &str, value: f64, range: &Range, errors: &mut Vec<Error>) -> Option<f64> {
        match range.check(value) {
            Ok(value) => Some(value),
            Err(message) => {
                self.invalid(key, message, errors);
                None
            }
        }
    }

    fn finite(&self, key: &str, value: f64, errors: &mut Vec<Error>) -> Option<f64> {
        if value.is_finite() {
            return Some(value);
        }
        self.invalid(
            key,
            format!("expected a finite number, found {value}"),
            errors,
        );
        None
    }

    fn seconds(
        &self,
        key: &str,
        secs: f64,
        zero_ok: bool,
        errors: &mut Vec<Error>,
    ) -> Option<Duration> {
        let range = match zero_ok {
            true => &ranges::DURATION,
            false => &ranges::INTERVAL,
        };
        match range.check(secs) {
            Ok(secs) => Some(Duration::from_secs_f64(secs)),
            Err(message) => {
                self.invalid(key, message, errors);
                None
            }
        }
    }

    fn field_path(&self, field: &str, errors: &mut Vec<Error>) -> Option<Vec<String>> {
        let parts: Vec<String> = field.split('.').map(str::to_owned).collect();
        if parts.iter().any(String::is_empty) {
            let message = format!("`{field}` is not a dotted field path");
            let hint = Some(
                "name the field like `distance` or `pose.x`; array elements by index: `ranges.0`"
                    .to_owned(),
            );
            errors.push(Error::at(self.doc, &self.field("field"), message, hint));
            return None;
        }
        Some(parts)
    }

    fn threshold(
        &self,
        operator: Operator,
        threshold: &Value,
        errors: &mut Vec<Error>,
    ) -> Option<Value> {
        let fits = match threshold {
            Value::Number(_) => true,
            Value::String(_) | Value::Bool(_) => !operator.is_ordering(),
            _ => false,
        };
        if fits {
            return Some(threshold.clone());
        }
        let expected = if operator.is_ordering() {
            "a number"
        } else {
            "a number, string or boolean"
        };
        let message = format!(
            "`{}` needs {expected} as threshold, found {}",
            operator.name(),
            describe(threshold)
        );
        self.invalid("threshold", message, errors);
        None
    }
}

/// A built-in action with its state.
#[derive(Debug)]
pub(crate) enum Action {
    Wander(Box<Wander>),
    Move(Move),
    Timer(Timer),
    SensorCheck(Box<SensorCheck>),
    Stop { topic: u32 },
    Idle,
}

impl Action {
    #[inline]
    pub(crate) fn tick(&mut self, now: &mut Now<'_>, io: &mut Io) -> NodeStatus {
        match self {
            Action::Timer(t) => {
                let now = now.get();
                let started = *t.started.get_or_insert(now);
                if now.saturating_sub(started) >= t.duration {
                    t.started = None;
                    NodeStatus::Success
                } else {
                    NodeStatus::Running
                }
            }
            Action::Move(m) => {
                let now = now.get();
                let started = *m.started.get_or_insert(now);
                if now.saturating_sub(started) >= m.duration {
                    m.started = None;
                    io.release(m.topic);
                    NodeStatus::Success
                } else {
                    io.command(m.topic, m.twist);
                    NodeStatus::Running
                }
            }
            Action::Wander(w) => {
                let twist = w.twist(now.get(), io);
                io.command(w.topic, twist);
                NodeStatus::Running
            }
            Action::SensorCheck(s) => {
                let holds = io
                    .sensor_value(s.sensor)
                    .is_some_and(|message| s.holds(message));
                if holds {
                    NodeStatus::Success
                } else {
                    NodeStatus::Failure
                }
            }
            Action::Stop { topic } => {
                io.command(*topic, Twist::ZERO);
                NodeStatus::Success
            }
            Action::Idle => NodeStatus::Running,
        }
    }

    /// Stops a running action; motion actions leave their topic commanded to zero.
    pub(crate) fn halt(&mut self, io: &mut Io) {
        match self {
            Action::Move(m) => io.release(m.topic),
            Action::Wander(w) => io.release(w.topic),
            _ => {}
        }
        self.reset();
    }

    pub(crate) fn reset(&mut self) {
        match self {
            Action::Timer(t) => t.started = None,
            Action::Move(m) => m.started = None,
            Action::Wander(w) => {
                w.next_change = None;
                w.turning = None;
            }
            Action::SensorCheck(_) | Action::Stop { .. } | Action::Idle => {}
        }
    }
}

#[derive(Debug)]
pub(crate) struct Wander {
    topic: u32,
    linear: f64,
    angular_speed: f64,
    interval: Duration,
    /// The obstacle sensor's slot; `None` when `avoid_distance` is 0.
    obstacle: Option<u32>,
    avoid_distance: f64,
    rng: SplitMix64,
    angular: f64,
    next_change: Option<Duration>,
    /// While turning away from an obstacle: the turn rate.
    turning: Option<f64>,
}

impl Wander {
    /// This tick's command: backing off while turning while an obstacle is ahead, else
    /// driving at `linear` with the turn rate of the current choice.
    fn twist(&mut self, now: Duration, io: &mut Io) -> Twist {
        let ahead = self
            .obstacle
            .and_then(|slot| io.sensor_value(slot))
            .and_then(|message| message.get("distance"))
            .and_then(Value::as_f64)
            .filter(|d| d.is_finite());
        match (self.turning, ahead) {
            (None, Some(d)) if d < self.avoid_distance => {
                // Either way round is as good: the sensor sees only straight ahead.
                let left = self.rng.next_unit() < 0.5;
                let rate = self.angular_speed;
                self.turning = Some(if left { rate } else { -rate });
            }
            (Some(_), Some(d)) if d >= self.avoid_distance * CLEAR_FACTOR => {
                self.turning = None;
                // A fresh choice for the new way.
                self.next_change = None;
            }
            _ => {}
        }
        if let Some(angular) = self.turning {
            // Backing off as it turns frees a corner that touches what the sensor's cone
            // missed, as the spec's `explore` does; turning on the spot can pin it.
            return Twist {
                linear: -BACK_OFF * self.linear.abs(),
                angular,
            };
        }
        if self.next_change.is_none_or(|at| now >= at) {
            self.angular = self.angular_speed * (2.0 * self.rng.next_unit() - 1.0);
            self.next_change = Some(now + self.interval);
        }
        Twist {
            linear: self.linear,
            angular: self.angular,
        }
    }
}

#[derive(Debug)]
pub(crate) struct Move {
    topic: u32,
    twist: Twist,
    duration: Duration,
    started: Option<Duration>,
}

#[derive(Debug)]
pub(crate) struct Timer {
    duration: Duration,
    started: Option<Duration>,
}

#[derive(Debug)]
pub(crate) struct SensorCheck {
    sensor: u32,
    field: Vec<String>,
    operator: Operator,
    threshold: Value,
}

impl SensorCheck {
    /// Whether `message` has the field and it compares true; false otherwise, never a panic.
    fn holds(&self, message: &Value) -> bool {
        let mut value = message;
        for part in &self.field {
            let next = match value {
                Value::Object(map) => map.get(part),
                Value::Array(items) => part.parse::<usize>().ok().and_then(|i| items.get(i)),
                _ => None,
            };
            match next {
                Some(v) => value = v,
                None => return false,
            }
        }
        if let (Some(x), Some(t)) = (value.as_f64(), self.threshold.as_f64()) {
            return match self.operator {
                Operator::LessThan => x < t,
                Operator::LessEqual => x <= t,
                Operator::GreaterThan => x > t,
                Operator::GreaterEqual => x >= t,
                Operator::Equal => x == t,
                Operator::NotEqual => x != t,
            };
        }
        match self.operator {
            Operator::Equal => *value == self.threshold,
            Operator::NotEqual => *value != self.threshold && !value.is_null(),
            _ => false,
        }
    }
}

/// SplitMix64: tiny, fast, and good enough to pick wander directions.
#[derive(Debug)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn random_seed() -> u64 {
    use std::hash::BuildHasher;
    std::collections::hash_map::RandomState::new().hash_one(0x5eed_u64)
}
