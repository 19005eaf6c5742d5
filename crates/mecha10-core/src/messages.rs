//! The messages framework nodes exchange, with their default topics.
//!
//! Field names follow the project README; where it is silent, ROS conventions: SI units
//! (metres, seconds, radians), right-handed frames, x forward, y left, yaw counter-clockwise.
//! All of them are JSON on the bus except [`Image`], which travels as raw bytes.

use serde::{Deserialize, Serialize};

pub use crate::image::{Image, ImageDecodeError, ImageEncoding, IMAGE_HEADER_BYTES};

/// Default topic paths.
pub mod topics {
    /// Velocity commands for the base ([`Twist`](super::Twist)).
    pub const CMD_VEL: &str = "/motor/cmd_vel";
    /// Wheel/pose odometry ([`Odometry`](super::Odometry)).
    pub const ODOM: &str = "/odom";
    /// Distance to the nearest obstacle ahead ([`ObstacleDistance`](super::ObstacleDistance)).
    pub const OBSTACLE: &str = "/sensors/obstacle";
    /// Planar lidar ([`LaserScan`](super::LaserScan)).
    pub const SCAN: &str = "/scan";
    /// Inertial measurements ([`Imu`](super::Imu)).
    pub const IMU: &str = "/imu";
    /// RGB camera frames ([`Image`](super::Image)).
    pub const CAMERA_RGB: &str = "/camera/rgb";
    /// Simulator state.
    pub const SIM_STATE: &str = "/sim/state";
    /// The simulated arena: floor, walls and objects (`mecha10_sim::Arena`), once a
    /// simulated second.
    pub const SIM_ARENA: &str = "/sim/arena";
    /// Behavior executor status.
    pub const BEHAVIOR_STATUS: &str = "/behavior/status";
    /// Behavior executor control commands.
    pub const BEHAVIOR_CONTROL: &str = "/behavior/control";
    /// What the speaker says and the listener hears.
    pub const CHATTER: &str = "/chatter";
    /// What the image classifier sees in each frame.
    pub const VISION_CLASSIFICATION: &str = "/vision/classification";
    /// The image classifier's counts.
    pub const VISION_CLASSIFIER_STATUS: &str = "/vision/classifier/status";
    /// The objects the object detector finds in each frame.
    pub const VISION_DETECTIONS: &str = "/vision/object/detections";
    /// The object detector's counts.
    pub const VISION_DETECTOR_STATUS: &str = "/vision/detector/status";
    /// Velocity commands for teleop's arbitration ([`TeleopCommand`](super::TeleopCommand)).
    pub const TELEOP_CMD: &str = "/teleop/cmd";
    /// Teleop's emergency stop ([`EStop`](super::EStop)).
    pub const TELEOP_ESTOP: &str = "/teleop/estop";
    /// Which source drives, and the e-stop ([`TeleopStatus`](super::TeleopStatus)).
    pub const TELEOP_STATUS: &str = "/teleop/status";
    /// The motor controller's state ([`MotorStatus`](super::MotorStatus)).
    pub const MOTOR_STATUS: &str = "/motor/status";
    /// Plain-language commands for `@mecha10/llm-command`.
    pub const AI_COMMAND: &str = "/ai/command";
    /// What `@mecha10/llm-command` did about each command.
    pub const AI_RESPONSE: &str = "/ai/response";
    /// Every line a session's nodes print ([`LogLine`](super::LogLine)), as ROS 2's
    /// `/rosout`.
    pub const LOG: &str = "/log";
    /// A replay's recorded time ([`ClockTime`](super::ClockTime)), which nodes started with
    /// `MECHA10_CLOCK=bus` (`mecha10 dev --clock bus`) live by.
    pub const CLOCK: &str = "/clock";
}

/// A velocity command: `linear` m/s forward, `angular` rad/s counter-clockwise.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Forward speed, m/s.
    pub linear: f64,
    /// Turn rate, rad/s, positive to the left.
    pub angular: f64,
}

impl Twist {
    /// A command to stand still.
    pub const ZERO: Twist = Twist {
        linear: 0.0,
        angular: 0.0,
    };
}

/// Where the robot thinks it is and how it moves.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Seconds on the publisher's clock (simulated time in a simulation).
    pub timestamp: f64,
    /// Position, m.
    pub x: f64,
    /// Position, m.
    pub y: f64,
    /// Heading, rad, counter-clockwise from +x.
    pub theta: f64,
    /// Forward speed, m/s.
    pub linear_vel: f64,
    /// Turn rate, rad/s.
    pub angular_vel: f64,
}

/// Distance to the nearest obstacle straight ahead.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ObstacleDistance {
    /// Metres; the sensor's maximum range when nothing is in range.
    pub distance: f64,
}

/// A planar laser scan, as ROS `sensor_msgs/LaserScan`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LaserScan {
    /// Seconds on the publisher's clock.
    pub timestamp: f64,
    /// Angle of the first ray, rad, relative to the robot's heading.
    pub angle_min: f64,
    /// Angle of the last ray, rad.
    pub angle_max: f64,
    /// Angle between rays, rad.
    pub angle_increment: f64,
    /// Shortest range reported, m.
    pub range_min: f64,
    /// Longest range reported, m; a ray that hits nothing reads this.
    pub range_max: f64,
    /// One range per ray, m.
    pub ranges: Vec<f32>,
}

/// Inertial measurements in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Imu {
    /// Seconds on the publisher's clock.
    pub timestamp: f64,
    /// Heading, rad.
    pub yaw: f64,
    /// Turn rate about z, rad/s.
    pub angular_velocity_z: f64,
    /// Forward acceleration, m/s².
    pub linear_acceleration_x: f64,
    /// Leftward acceleration, m/s².
    pub linear_acceleration_y: f64,
}

/// A text message: what the speaker says.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Chatter {
    /// The words, e.g. `Hello from speaker #3`.
    pub message: String,
    /// How many messages the speaker had sent before this one, plus one.
    pub count: u64,
}

/// A velocity command from one named source, for `@mecha10/teleop` to arbitrate:
/// `{"source": "keyboard", "linear": 0.2, "angular": 0.0}`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TeleopCommand {
    /// The source's name, one of teleop's `sources` (`keyboard`, `joystick`, `llm`, `behavior`).
    pub source: String,
    /// Forward speed, m/s.
    pub linear: f64,
    /// Turn rate, rad/s, positive to the left.
    pub angular: f64,
}

/// Engages (`{"engaged": true}`) or releases (`{"engaged": false}`) teleop's emergency stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct EStop {
    /// Whether the robot must stand still, whatever any source says.
    pub engaged: bool,
}

/// One line a node of a session printed, as `mecha10 dev` and `mecha10 run` publish it on
/// `/log` while something subscribes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogLine {
    /// When the supervisor read it, ns since the UNIX epoch.
    pub timestamp_ns: u64,
    /// The node that printed it.
    pub node: String,
    /// Its level, from the word it starts with.
    pub level: LogLevel,
    /// The line without its level.
    pub message: String,
}

/// A [`LogLine`]'s level: the word a node's log line starts with, `unknown` for a line
/// without one (a `println!`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogLevel {
    /// No level word.
    Unknown,
    /// `TRACE`.
    Trace,
    /// `DEBUG`.
    Debug,
    /// `INFO`.
    Info,
    /// `WARN`.
    Warn,
    /// `ERROR`.
    Error,
}

impl LogLine {
    /// The line `text` that `node` printed, read at `timestamp_ns`: a leading `TRACE`,
    /// `DEBUG`, `INFO`, `WARN` or `ERROR` (as our nodes' logs start, padded or not) is its
    /// level; any other line is `unknown`, and kept whole.
    pub fn parse(node: &str, text: &str, timestamp_ns: u64) -> LogLine {
        let trimmed = text.trim_start();
        let (word, rest) = trimmed.split_once(' ').unwrap_or((trimmed, ""));
        let level = match word {
            "TRACE" => LogLevel::Trace,
            "DEBUG" => LogLevel::Debug,
            "INFO" => LogLevel::Info,
            "WARN" => LogLevel::Warn,
            "ERROR" => LogLevel::Error,
            _ => LogLevel::Unknown,
        };
        let message = match level {
            LogLevel::Unknown => text.to_owned(),
            _ => rest.trim_start().to_owned(),
        };
        LogLine {
            timestamp_ns,
            node: node.to_owned(),
            level,
            message,
        }
    }
}

/// A moment of recorded time on `/clock`, as `mecha10 replay --clock` publishes it: ns since
/// the UNIX epoch on the recording's clock. Like ROS 2's `/clock` for `use_sim_time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ClockTime {
    /// The recorded time, ns since the UNIX epoch.
    pub time_ns: u64,
}

/// What `@mecha10/teleop` is doing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TeleopStatus {
    /// Seconds on teleop's clock.
    pub timestamp: f64,
    /// The source that drives, `null` when none is live or the e-stop is engaged.
    pub active: Option<String>,
    /// Whether the e-stop is engaged.
    pub estop: bool,
    /// The velocity teleop last sent to the motor.
    pub output: Twist,
    /// Every configured source, highest priority first.
    pub sources: Vec<TeleopSourceStatus>,
}

/// One source in a [`TeleopStatus`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TeleopSourceStatus {
    /// The source's name.
    pub name: String,
    /// Its priority: the highest live one drives.
    pub priority: u32,
    /// Whether it was heard within its timeout.
    pub live: bool,
    /// Seconds since it was last heard, `null` if never (or not since an e-stop release).
    pub last_heard_secs: Option<f64>,
}

/// What `@mecha10/motor` is doing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MotorStatus {
    /// Seconds on the motor node's clock.
    pub timestamp: f64,
    /// The driver, e.g. `simulated` or `serial /dev/ttyUSB0`.
    pub driver: String,
    /// The last command received on `/motor/cmd_vel` (zero before the first).
    pub requested: Twist,
    /// What the driver was told: the request clamped to the speed limits and ramped at the
    /// acceleration limits, or ramping to zero after the watchdog fired.
    pub commanded: Twist,
    /// What the driver measured, `null` until it has reported.
    pub actual: Option<Twist>,
    /// The watchdog's state.
    pub watchdog: Watchdog,
    /// The limits in force.
    pub limits: MotorLimits,
}

/// The state of a motor's command watchdog.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Watchdog {
    /// No command has come yet; the robot stands still.
    #[default]
    Waiting,
    /// Commands come within the timeout.
    Ok,
    /// No command came within the timeout; the robot is being stopped.
    TimedOut,
}

/// The limits a motor controller applies, as its config sets them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotorLimits {
    /// m/s, either way.
    pub max_linear_vel: f64,
    /// rad/s, either way.
    pub max_angular_vel: f64,
    /// m/s².
    pub max_linear_accel: f64,
    /// rad/s².
    pub max_angular_accel: f64,
    /// Seconds without a command before the watchdog stops the robot.
    pub cmd_timeout_secs: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_line_is_read_for_its_level() {
        let line = LogLine::parse("speaker", " INFO said: hello", 7);
        assert_eq!(
            line,
            LogLine {
                timestamp_ns: 7,
                node: "speaker".into(),
                level: LogLevel::Info,
                message: "said: hello".into(),
            }
        );
        assert_eq!(LogLine::parse("n", "ERROR x  y", 0).message, "x  y");
        assert_eq!(LogLine::parse("n", "WARN", 0).level, LogLevel::Warn);
        let plain = LogLine::parse("n", "  hello INFO", 0);
        assert_eq!(
            (plain.level, plain.message.as_str()),
            (LogLevel::Unknown, "  hello INFO")
        );
        assert_eq!(
            serde_json::to_value(LogLine::parse("n", "DEBUG d", 1)).unwrap(),
            serde_json::json!({"timestamp_ns": 1, "node": "n", "level": "debug", "message": "d"})
        );
    }

    #[test]
    fn twist_wire_format_is_pinned() {
        let json = serde_json::to_string(&Twist {
            linear: 0.5,
            angular: -0.25,
        })
        .unwrap();
        assert_eq!(json, r#"{"linear":0.5,"angular":-0.25}"#);
    }

    #[test]
    fn odometry_wire_format_is_pinned() {
        let json = serde_json::to_value(Odometry {
            timestamp: 1.0,
            x: 2.0,
            y: 3.0,
            theta: 0.5,
            linear_vel: 0.1,
            angular_vel: 0.2,
        })
        .unwrap();
        assert_eq!(
            json,
            serde_json::json!({"timestamp":1.0,"x":2.0,"y":3.0,"theta":0.5,"linear_vel":0.1,"angular_vel":0.2})
        );
    }
}
