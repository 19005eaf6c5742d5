//! Our message types' JSON Schemas (`mecha10.Odometry`, `mecha10.BehaviorStatus`, ...), all
//! in one place, and the building blocks that `foxglove` writes Foxglove's shapes with.
//!
//! Each of our schemas says what the Rust type's serde reads: every field with its JSON type,
//! `required` unless serde fills it in when it is missing (an `Option`, a `#[serde(default)]`
//! field), more members allowed (serde ignores them). A unit test per type checks that a real
//! serialized message of it validates.

use std::sync::OnceLock;

use mecha10_core::messages::topics;
use serde_json::{json, Map, Value};

/// The JSON Schema dialect of every channel schema.
const DIALECT: &str = "https://json-schema.org/draft/2020-12/schema";

/// One of our message types, with the topic the framework publishes it on.
pub(crate) struct OwnType {
    /// The type's name: `Odometry`. Its schema is `mecha10.Odometry`.
    pub(crate) name: &'static str,
    pub(crate) topic: &'static str,
    /// What the message is, for the schema's description.
    about: &'static str,
    body: fn() -> Value,
    schema: OnceLock<Value>,
}

impl std::fmt::Debug for OwnType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "mecha10.{}", self.name)
    }
}

// A type is its name: the table has one row per name.
impl PartialEq for OwnType {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl Eq for OwnType {}

impl std::hash::Hash for OwnType {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.name.hash(state);
    }
}

impl OwnType {
    const fn new(
        name: &'static str,
        topic: &'static str,
        about: &'static str,
        body: fn() -> Value,
    ) -> OwnType {
        OwnType {
            name,
            topic,
            about,
            body,
            schema: OnceLock::new(),
        }
    }

    /// The schema's name in the file.
    pub(crate) fn schema_name(&self) -> String {
        format!("mecha10.{}", self.name)
    }

    /// The type's schema, as a channel's schema (built once).
    pub(crate) fn schema(&self) -> &Value {
        self.schema
            .get_or_init(|| root(&self.schema_name(), self.about, (self.body)()))
    }
}

/// Our message types, by topic.
static OWN_TYPES: [OwnType; 19] = [
    OwnType::new("Twist", topics::CMD_VEL, "a velocity command", twist),
    OwnType::new("Odometry", topics::ODOM, "odometry", odometry),
    OwnType::new(
        "ObstacleDistance",
        topics::OBSTACLE,
        "the distance to the nearest obstacle ahead",
        obstacle_distance,
    ),
    OwnType::new("LaserScan", topics::SCAN, "a planar laser scan", laser_scan),
    OwnType::new("Imu", topics::IMU, "inertial measurements", imu),
    OwnType::new("Chatter", topics::CHATTER, "what the speaker says", chatter),
    OwnType::new(
        "TeleopCommand",
        topics::TELEOP_CMD,
        "a velocity command from one of teleop's sources",
        teleop_command,
    ),
    OwnType::new(
        "EStop",
        topics::TELEOP_ESTOP,
        "engages or releases teleop's e-stop",
        estop,
    ),
    OwnType::new(
        "TeleopStatus",
        topics::TELEOP_STATUS,
        "what teleop is doing",
        teleop_status,
    ),
    OwnType::new(
        "MotorStatus",
        topics::MOTOR_STATUS,
        "what the motor controller is doing",
        motor_status,
    ),
    OwnType::new(
        "BehaviorStatus",
        topics::BEHAVIOR_STATUS,
        "the behavior executor's report, with the tree's last statuses",
        behavior_status,
    ),
    OwnType::new(
        "BehaviorControl",
        topics::BEHAVIOR_CONTROL,
        "a command to the behavior executor: a bare name, or an object with `command`",
        behavior_control,
    ),
    OwnType::new(
        "SimState",
        topics::SIM_STATE,
        "the simulator's state",
        sim_state,
    ),
    OwnType::new(
        "Arena",
        topics::SIM_ARENA,
        "the simulated arena: floor, walls and objects, in the world frame",
        arena,
    ),
    OwnType::new(
        "LogLine",
        topics::LOG,
        "a line a node of the session printed",
        log_line,
    ),
    OwnType::new(
        "ClassificationMessage",
        topics::VISION_CLASSIFICATION,
        "what the image classifier sees in one frame",
        classification,
    ),
    OwnType::new(
        "DetectionsMessage",
        topics::VISION_DETECTIONS,
        "the objects the object detector finds in one frame",
        detections,
    ),
    // One type on two topics: the two vision nodes report alike.
    OwnType::new(
        "VisionStatus",
        topics::VISION_CLASSIFIER_STATUS,
        "what the image classifier has seen",
        vision_status,
    ),
    OwnType::new(
        "VisionStatus",
        topics::VISION_DETECTOR_STATUS,
        "what the object detector has seen",
        vision_status,
    ),
];

/// The type of a framework topic, where we know it.
pub(crate) fn own_type(topic: &str) -> Option<&'static OwnType> {
    OWN_TYPES.iter().find(|t| t.topic == topic)
}

/// The schema of a topic whose type we do not know: any JSON object, or when `object` is
/// false any JSON value (which Foxglove, whose messages are objects, cannot show).
pub(crate) fn any_json(name: &str, topic: &str, object: bool) -> Value {
    let (what, body) = match object {
        true => (
            "any JSON object",
            json!({"type": "object", "properties": {}}),
        ),
        false => ("any JSON value", json!({})),
    };
    root(
        name,
        &format!("a message on {topic}, of a type mecha10 has no schema for: {what}"),
        body,
    )
}

/// A schema as a channel carries it: the dialect, the name as its title, a description.
pub(super) fn root(name: &str, about: &str, body: Value) -> Value {
    let mut schema = Map::new();
    schema.insert("$schema".into(), DIALECT.into());
    schema.insert("title".into(), name.into());
    schema.insert("description".into(), about.into());
    if let Value::Object(body) = body {
        schema.extend(body);
    }
    Value::Object(schema)
}

// The building blocks.

/// An object with these members, all `required`, and the `optional` ones (which serde
/// fills in when they are missing).
pub(super) fn object(required: &[(&str, Value)], optional: &[(&str, Value)]) -> Value {
    // Foxglove reads an object's `properties` as its message's fields, each of one `type`, and
    // refuses the whole channel for a member of a list of types. So a member that may be null
    // is declared under `allOf` instead, which validators check and Foxglove does not read.
    let (plain, nullable): (Vec<_>, Vec<_>) = required
        .iter()
        .chain(optional)
        .map(|(name, schema)| ((*name).to_owned(), schema.clone()))
        .partition(|(_, schema)| schema["type"].is_string());
    let names: Vec<&str> = required.iter().map(|(name, _)| *name).collect();
    let mut schema = json!({
        "type": "object",
        "properties": Map::from_iter(plain),
        "required": names,
    });
    if !nullable.is_empty() {
        schema["allOf"] = json!([{"properties": Map::from_iter(nullable)}]);
    }
    schema
}

/// Makes `schema` (an object of `type` and more) accept null too: a Rust `Option`.
pub(super) fn nullable(mut schema: Value) -> Value {
    if let Some(ty) = schema.get_mut("type") {
        *ty = json!([ty.clone(), "null"]);
    }
    if let Some(choices) = schema.get_mut("enum").and_then(Value::as_array_mut) {
        choices.push(Value::Null);
    }
    schema
}

pub(super) fn number(about: &str) -> Value {
    json!({"type": "number", "description": about})
}

pub(super) fn string(about: &str) -> Value {
    json!({"type": "string", "description": about})
}

pub(super) fn boolean(about: &str) -> Value {
    json!({"type": "boolean", "description": about})
}

/// An integer of `bits` unsigned bits, as serde reads a `u16`, `u32` or `u64`.
pub(super) fn unsigned(bits: u32, about: &str) -> Value {
    let mut schema = json!({"type": "integer", "minimum": 0, "description": about});
    if bits < 64 {
        schema["maximum"] = json!((1u64 << bits) - 1);
    }
    schema
}

pub(super) fn array(items: Value, about: &str) -> Value {
    json!({"type": "array", "items": items, "description": about})
}

/// A string that is one of `names`: a Rust enum of unit variants.
pub(super) fn one_of(names: &[&str], about: &str) -> Value {
    json!({"type": "string", "enum": names, "description": about})
}

// Our types (mecha10_core::messages, mecha10_behavior_runtime, mecha10_sim).

fn twist() -> Value {
    object(
        &[
            ("linear", number("forward speed, m/s")),
            ("angular", number("turn rate, rad/s, positive to the left")),
        ],
        &[],
    )
}

pub(super) fn odometry() -> Value {
    object(
        &[
            ("timestamp", number("seconds on the publisher's clock")),
            ("x", number("position, m")),
            ("y", number("position, m")),
            ("theta", number("heading, rad, counter-clockwise from +x")),
            ("linear_vel", number("forward speed, m/s")),
            ("angular_vel", number("turn rate, rad/s")),
        ],
        &[],
    )
}

fn obstacle_distance() -> Value {
    object(
        &[("distance", number("m; the sensor's range when clear"))],
        &[],
    )
}

pub(super) fn laser_scan() -> Value {
    object(
        &[
            ("timestamp", number("seconds on the publisher's clock")),
            ("angle_min", number("angle of the first ray, rad")),
            ("angle_max", number("angle of the last ray, rad")),
            ("angle_increment", number("angle between rays, rad")),
            ("range_min", number("shortest range reported, m")),
            ("range_max", number("longest range reported, m")),
            ("ranges", array(json!({"type": "number"}), "one per ray, m")),
        ],
        &[],
    )
}

fn imu() -> Value {
    object(
        &[
            ("timestamp", number("seconds on the publisher's clock")),
            ("yaw", number("heading, rad")),
            ("angular_velocity_z", number("turn rate about z, rad/s")),
            ("linear_acceleration_x", number("forward, m/s²")),
            ("linear_acceleration_y", number("leftward, m/s²")),
        ],
        &[],
    )
}

fn chatter() -> Value {
    object(
        &[
            ("message", string("the words")),
            (
                "count",
                unsigned(64, "messages sent before this one, plus one"),
            ),
        ],
        &[],
    )
}

fn teleop_command() -> Value {
    object(
        &[
            (
                "source",
                string("the source's name, one of teleop's sources"),
            ),
            ("linear", number("forward speed, m/s")),
            ("angular", number("turn rate, rad/s")),
        ],
        &[],
    )
}

fn estop() -> Value {
    object(
        &[("engaged", boolean("whether the robot must stand still"))],
        &[],
    )
}

fn teleop_status() -> Value {
    let source = object(
        &[
            ("name", string("the source's name")),
            ("priority", unsigned(32, "the highest live one drives")),
            ("live", boolean("heard within its timeout")),
        ],
        &[(
            "last_heard_secs",
            nullable(number("seconds since last heard; null if never")),
        )],
    );
    object(
        &[
            ("timestamp", number("seconds on teleop's clock")),
            ("estop", boolean("whether the e-stop is engaged")),
            ("output", twist()),
            (
                "sources",
                array(source, "every source, highest priority first"),
            ),
        ],
        &[(
            "active",
            nullable(string("the source that drives; null when none")),
        )],
    )
}

fn motor_status() -> Value {
    let limits = object(
        &[
            ("max_linear_vel", number("m/s")),
            ("max_angular_vel", number("rad/s")),
            ("max_linear_accel", number("m/s²")),
            ("max_angular_accel", number("rad/s²")),
            ("cmd_timeout_secs", number("s")),
        ],
        &[],
    );
    object(
        &[
            ("timestamp", number("seconds on the motor node's clock")),
            ("driver", string("the driver, e.g. `simulated`")),
            ("requested", twist()),
            ("commanded", twist()),
            (
                "watchdog",
                one_of(&["waiting", "ok", "timed_out"], "the command watchdog"),
            ),
            ("limits", limits),
        ],
        &[("actual", nullable(twist()))],
    )
}

/// A behavior node's status: `mecha10_core::NodeStatus`, or null when there is none.
fn node_status(about: &str) -> Value {
    nullable(one_of(&["success", "failure", "running"], about))
}

fn tree_snapshot() -> Value {
    let node = object(
        &[
            ("id", unsigned(32, "position in pre-order; the root is 0")),
            ("depth", unsigned(16, "distance from the root")),
            ("path", string("where the node is written: its JSON path")),
            (
                "kind",
                string("the node's type: sequence, node, timeout, ..."),
            ),
            ("name", string("its label")),
            ("active", boolean("ticked in the latest tick")),
        ],
        &[
            (
                "parent",
                nullable(unsigned(32, "the parent's id; null for the root")),
            ),
            (
                "status",
                node_status("what it returned when last ticked; null if never or halted"),
            ),
        ],
    );
    object(
        &[
            ("behavior", string("the behavior's name")),
            ("tick", unsigned(64, "ticks so far")),
            ("nodes", array(node, "every node, in pre-order, root first")),
        ],
        &[("status", node_status("what the root returned last"))],
    )
}

fn behavior_status() -> Value {
    let completions = object(
        &[],
        &[
            ("success", unsigned(64, "runs that ended in success")),
            ("failure", unsigned(64, "runs that ended in failure")),
        ],
    );
    object(
        &[
            ("behavior", string("the behavior running")),
            (
                "state",
                one_of(
                    &["running", "disabled", "interrupted", "finished"],
                    "what the executor is doing",
                ),
            ),
            ("tick", unsigned(64, "ticks so far")),
        ],
        &[
            ("status", node_status("what the root returned last")),
            (
                "error",
                nullable(string("the last load error; null when it loaded")),
            ),
            ("tree", nullable(tree_snapshot())),
            ("dropped", unsigned(64, "messages the executor lost")),
            ("completions", completions),
        ],
    )
}

/// `mecha10_behavior_runtime::BehaviorControl` as its decoder reads it: `"disable"`, or
/// `{"command": "disable"}`, or `{"command": "load", "behavior": "patrol"}`, and nothing
/// else in the object. The only type of ours whose messages need not be objects, so the only
/// schema Foxglove cannot make fields of (its Raw Messages panel shows them).
fn behavior_control() -> Value {
    const BARE: [&str; 5] = ["enable", "disable", "interrupt", "resume", "reload"];
    let tagged = |names: &[&str], behavior: bool| {
        let command = ("command", one_of(names, "what the executor is to do"));
        let mut schema = match behavior {
            true => object(
                &[
                    command,
                    (
                        "behavior",
                        string("the behavior to load: its file name without .json"),
                    ),
                ],
                &[],
            ),
            false => object(&[command], &[]),
        };
        schema["additionalProperties"] = json!(false);
        schema
    };
    json!({
        "anyOf": [
            one_of(&BARE, "a command without arguments, bare"),
            tagged(&BARE, false),
            tagged(&["load"], true),
        ]
    })
}

fn sim_state() -> Value {
    let pose = object(
        &[
            ("x", number("m")),
            ("y", number("m")),
            ("theta", number("heading, rad")),
        ],
        &[],
    );
    let velocity = object(
        &[("linear", number("m/s")), ("angular", number("rad/s"))],
        &[],
    );
    let mut wheels = array(json!({"type": "number"}), "left and right, rad/s");
    wheels["minItems"] = json!(2);
    wheels["maxItems"] = json!(2);
    object(
        &[
            ("timestamp", number("simulated seconds")),
            ("tick", unsigned(64, "physics steps taken")),
            ("pose", pose),
            ("velocity", velocity),
            ("command", twist()),
            ("collisions", unsigned(64, "starts of contact so far")),
            ("in_contact", boolean("touching a wall or object now")),
            ("wheel_speeds", wheels),
        ],
        &[],
    )
}

fn class_score() -> Value {
    object(
        &[
            ("label", string("the class's label")),
            (
                "class_index",
                unsigned(
                    64,
                    "its index in the model's output (its line in labels.txt)",
                ),
            ),
            ("confidence", number("its probability, 0 to 1")),
        ],
        &[],
    )
}

fn classification() -> Value {
    object(
        &[
            ("label", string("the most likely class's label")),
            (
                "class_index",
                unsigned(64, "its index in the model's output"),
            ),
            ("confidence", number("its probability, 0 to 1")),
            (
                "top_k",
                array(class_score(), "the best classes, most likely first"),
            ),
            (
                "frame_timestamp_ns",
                unsigned(64, "the frame's capture time, ns on its publisher's clock"),
            ),
            ("model", string("the model file")),
        ],
        &[],
    )
}

fn detections() -> Value {
    let bbox = object(
        &[
            ("x", number("left edge, pixels from the frame's left")),
            ("y", number("top edge, pixels from the frame's top")),
            ("width", number("pixels")),
            ("height", number("pixels")),
        ],
        &[],
    );
    let detection = object(
        &[
            ("label", string("the class's label")),
            (
                "class_index",
                unsigned(64, "its index in the model's output"),
            ),
            ("confidence", number("the class score, 0 to 1")),
            ("bbox", bbox),
        ],
        &[],
    );
    object(
        &[
            (
                "detections",
                array(detection, "most confident first, boxes in frame pixels"),
            ),
            ("frame_width", unsigned(32, "pixels")),
            ("frame_height", unsigned(32, "pixels")),
            (
                "frame_timestamp_ns",
                unsigned(64, "the frame's capture time, ns on its publisher's clock"),
            ),
            ("model", string("the model file")),
        ],
        &[],
    )
}

fn vision_status() -> Value {
    let count = |about: &str| unsigned(64, about);
    object(
        &[
            ("model", string("the model file")),
            ("backend", string("tract or onnxruntime")),
            ("frames", count("frames taken from the queue")),
            ("processed", count("frames the model ran on")),
            (
                "dropped",
                count("frames replaced by newer ones while the node was busy"),
            ),
            ("rejected", count("frames that could not be read or failed")),
            ("inference_ms", number("the last inference, ms")),
        ],
        &[(
            "last_error",
            string("why the last rejected frame was rejected"),
        )],
    )
}

pub(super) fn log_line() -> Value {
    object(
        &[
            (
                "timestamp_ns",
                unsigned(64, "when the supervisor read it, ns since the UNIX epoch"),
            ),
            ("node", string("the node that printed it")),
            (
                "level",
                one_of(
                    &["unknown", "trace", "debug", "info", "warn", "error"],
                    "the word it started with",
                ),
            ),
            ("message", string("the line without its level")),
        ],
        &[],
    )
}

/// `count` numbers: a Rust `[f64; N]` (or, with `items`, of another type).
fn tuple(items: Value, count: usize, about: &str) -> Value {
    let mut schema = array(items, about);
    schema["minItems"] = json!(count);
    schema["maxItems"] = json!(count);
    schema
}

pub(super) fn arena() -> Value {
    let rgb = || tuple(unsigned(8, "0 to 255"), 3, "red, green, blue");
    let xyz = |about: &str| tuple(json!({"type": "number"}), 3, about);
    let object_schema = object(
        &[
            ("name", nullable(string("its label"))),
            ("kind", one_of(&["box", "cylinder"], "its shape")),
            ("center", xyz("the centre of its bounding box, world frame, m")),
            (
                "size",
                xyz("its bounding box along its own x, y, z, m (a cylinder: diameter, diameter, height)"),
            ),
            ("yaw", number("its heading about z, rad")),
            ("color", rgb()),
        ],
        &[],
    );
    object(
        &[
            ("name", string("the environment's name")),
            (
                "half_extents",
                tuple(
                    json!({"type": "number"}),
                    2,
                    "half the floor inside the walls, along x and y, m",
                ),
            ),
            ("wall_height", number("m")),
            (
                "wall_thickness",
                number("m; the walls stand outside the floor"),
            ),
            ("floor_color", rgb()),
            ("wall_color", rgb()),
            ("objects", array(object_schema, "the static objects")),
        ],
        &[(
            "goals",
            array(
                object(
                    &[
                        ("name", nullable(string("its label"))),
                        (
                            "center",
                            tuple(json!({"type": "number"}), 2, "world x and y, m"),
                        ),
                        ("radius", number("m")),
                    ],
                    &[],
                ),
                "the goal regions: discs on the floor",
            ),
        )],
    )
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::foxglove::Foxglove;
    use super::super::validate::{check, KEYWORDS};
    use super::*;
    use mecha10_behavior_runtime::{
        BehaviorStatus, Completions, ExecutorState, NodeSnapshot, NodeStatus, TreeSnapshot,
    };
    use mecha10_core::messages::*;
    use serde::Serialize;

    /// Checks that `message`, serialized, validates against its topic's schema, and that a
    /// copy of it without the named member (or with it of the wrong type) does not.
    fn fits<T: Serialize>(topic: &str, message: &T, required: &str) {
        let ty = own_type(topic).unwrap_or_else(|| panic!("no type for {topic}"));
        let value = serde_json::to_value(message).unwrap();
        check(ty.schema(), &value).unwrap_or_else(|e| panic!("{ty:?}: {e}\n{value}"));
        let mut missing = value.clone();
        missing.as_object_mut().unwrap().remove(required);
        assert!(
            check(ty.schema(), &missing).is_err(),
            "{ty:?} requires {required}"
        );
        let mut wrong = value;
        wrong[required] = json!([[]]);
        assert!(check(ty.schema(), &wrong).is_err(), "{ty:?}'s {required}");
    }

    fn twist() -> Twist {
        Twist {
            linear: 0.5,
            angular: -0.25,
        }
    }

    #[test]
    fn twist_fits() {
        fits(topics::CMD_VEL, &twist(), "angular");
    }

    #[test]
    fn odometry_fits() {
        let odom = Odometry {
            timestamp: 1.5,
            x: 2.0,
            y: -3.0,
            theta: 0.5,
            linear_vel: 0.1,
            angular_vel: 0.2,
        };
        fits(topics::ODOM, &odom, "theta");
    }

    #[test]
    fn obstacle_distance_fits() {
        fits(
            topics::OBSTACLE,
            &ObstacleDistance { distance: 3.25 },
            "distance",
        );
    }

    #[test]
    fn laser_scan_fits() {
        let scan = LaserScan {
            timestamp: 0.1,
            angle_min: -std::f64::consts::PI,
            angle_max: 3.12,
            angle_increment: 0.0175,
            range_min: 0.05,
            range_max: 12.0,
            ranges: vec![6.69, 6.67, 12.0],
        };
        fits(topics::SCAN, &scan, "ranges");
    }

    #[test]
    fn imu_fits() {
        let imu = Imu {
            timestamp: 0.01,
            yaw: 0.1,
            angular_velocity_z: 0.2,
            linear_acceleration_x: 0.3,
            linear_acceleration_y: 0.4,
        };
        fits(topics::IMU, &imu, "yaw");
    }

    #[test]
    fn chatter_fits() {
        let chatter = Chatter {
            message: "Hello from speaker #3".into(),
            count: 3,
        };
        fits(topics::CHATTER, &chatter, "count");
    }

    #[test]
    fn teleop_command_fits() {
        let command = TeleopCommand {
            source: "keyboard".into(),
            linear: 0.2,
            angular: 0.0,
        };
        fits(topics::TELEOP_CMD, &command, "source");
    }

    #[test]
    fn behavior_control_fits_bare_and_tagged_and_nothing_else() {
        use mecha10_behavior_runtime::BehaviorControl;
        let schema = own_type(topics::BEHAVIOR_CONTROL).unwrap().schema();
        let accepted = [
            json!("disable"),
            json!({"command": "resume"}),
            json!({"command": "load", "behavior": "patrol"}),
        ];
        for value in &accepted {
            check(schema, value).unwrap_or_else(|e| panic!("{value}: {e}"));
            serde_json::from_value::<BehaviorControl>(value.clone())
                .unwrap_or_else(|e| panic!("the executor refuses {value}: {e}"));
        }
        // What the executor's decoder refuses, the schema refuses too.
        let refused = [
            json!("load"),
            json!("dance"),
            json!({"command": "load"}),
            json!({"command": "disable", "behavior": "patrol"}),
            json!({"command": "dance"}),
            json!({"behavior": "patrol"}),
            json!(7),
        ];
        for value in &refused {
            assert!(check(schema, value).is_err(), "{value} fits");
            assert!(
                serde_json::from_value::<BehaviorControl>(value.clone()).is_err(),
                "the executor takes {value}"
            );
        }
        // And what the executor publishes itself.
        let load = BehaviorControl::Load {
            behavior: "x".into(),
        };
        check(schema, &serde_json::to_value(&load).unwrap()).unwrap();
    }

    #[test]
    fn estop_fits() {
        fits(topics::TELEOP_ESTOP, &EStop { engaged: true }, "engaged");
    }

    #[test]
    fn teleop_status_fits_with_and_without_a_driver() {
        let mut status = TeleopStatus {
            timestamp: 12.5,
            active: Some("keyboard".into()),
            estop: false,
            output: twist(),
            sources: vec![
                TeleopSourceStatus {
                    name: "keyboard".into(),
                    priority: 100,
                    live: true,
                    last_heard_secs: Some(0.05),
                },
                TeleopSourceStatus {
                    name: "behavior".into(),
                    priority: 10,
                    live: false,
                    last_heard_secs: None,
                },
            ],
        };
        fits(topics::TELEOP_STATUS, &status, "sources");
        status.active = None;
        fits(topics::TELEOP_STATUS, &status, "output");
    }

    #[test]
    fn motor_status_fits_before_and_after_the_driver_reports() {
        let mut status = MotorStatus {
            timestamp: 1.0,
            driver: "simulated".into(),
            requested: twist(),
            commanded: twist(),
            actual: None,
            watchdog: Watchdog::TimedOut,
            limits: MotorLimits {
                max_linear_vel: 0.5,
                max_angular_vel: 1.5,
                max_linear_accel: 2.0,
                max_angular_accel: 6.0,
                cmd_timeout_secs: 0.5,
            },
        };
        fits(topics::MOTOR_STATUS, &status, "watchdog");
        status.actual = Some(twist());
        status.watchdog = Watchdog::Ok;
        fits(topics::MOTOR_STATUS, &status, "limits");
    }

    #[test]
    fn behavior_status_fits_with_its_tree_and_before_the_first_tick() {
        let node = |id: u32, parent: Option<u32>, status: Option<NodeStatus>| NodeSnapshot {
            id,
            parent,
            depth: parent.map_or(0, |_| 1),
            path: format!("root.children[{id}]"),
            kind: "node".into(),
            name: "wander".into(),
            status,
            active: status.is_some(),
        };
        let mut status = BehaviorStatus {
            behavior: "patrol_simple".into(),
            state: ExecutorState::Running,
            status: Some(NodeStatus::Running),
            tick: 29,
            error: None,
            tree: Some(TreeSnapshot {
                behavior: "patrol_simple".into(),
                tick: 29,
                status: Some(NodeStatus::Running),
                nodes: vec![
                    node(0, None, Some(NodeStatus::Running)),
                    node(1, Some(0), Some(NodeStatus::Success)),
                    node(2, Some(0), None),
                ],
            }),
            dropped: 0,
            completions: Completions {
                success: 2,
                failure: 1,
            },
        };
        fits(topics::BEHAVIOR_STATUS, &status, "state");
        fits(topics::BEHAVIOR_STATUS, &status, "tick");
        let schema = own_type(topics::BEHAVIOR_STATUS).unwrap().schema();
        let mut bad = serde_json::to_value(&status).unwrap();
        bad["tree"]["nodes"][1]["status"] = "idle".into();
        assert_eq!(
            check(schema, &bad).unwrap_err().at,
            "$.tree.nodes[1].status",
            "the tree's nodes are checked"
        );
        status.state = ExecutorState::Finished;
        status.status = None;
        status.tree = None;
        status.error = Some("behaviors/x.json:1:1: expected a value".into());
        fits(topics::BEHAVIOR_STATUS, &status, "behavior");
        // A report from before `dropped` and `completions` existed still fits, as it still
        // reads.
        let old = json!({"behavior": "explore", "state": "finished", "status": "success",
                         "tick": 7, "error": null, "tree": null});
        let _: BehaviorStatus = serde_json::from_value(old.clone()).unwrap();
        check(schema, &old).unwrap();
    }

    #[test]
    fn sim_state_fits() {
        let state = mecha10_sim::SimState {
            timestamp: 5.5,
            tick: 550,
            pose: mecha10_sim::Pose2 {
                x: 1.5,
                y: -0.5,
                theta: -0.2,
            },
            velocity: mecha10_sim::Velocity2 {
                linear: 0.3,
                angular: 0.1,
            },
            command: twist(),
            collisions: 0,
            in_contact: false,
            wheel_speeds: [5.6, 6.3],
        };
        fits(topics::SIM_STATE, &state, "wheel_speeds");
        let mut three = serde_json::to_value(&state).unwrap();
        three["wheel_speeds"] = json!([1.0, 2.0, 3.0]);
        assert!(check(own_type(topics::SIM_STATE).unwrap().schema(), &three).is_err());
    }

    /// The built-in arena with a named box and an unnamed cylinder.
    pub(in super::super) fn an_arena() -> mecha10_sim::Arena {
        let mut env = mecha10_sim::Environment::builtin("basic_arena").unwrap();
        env.objects = serde_json::from_value(json!([
            {"type": "box", "name": "crate", "position": [2.0, 0.5, -1.0], "rotation": [0, 30, 0], "scale": [1.5, 1.0, 0.5], "properties": {"color": "#FF0000"}},
            {"type": "cylinder", "position": [-1.0, 0.75, 2.0], "scale": [0.4, 1.5, 0.6]}
        ]))
        .unwrap();
        env.arena()
    }

    #[test]
    fn log_line_fits() {
        let line = LogLine::parse("speaker", "INFO said: hello", 5);
        fits(topics::LOG, &line, "level");
        let mut bad = serde_json::to_value(&line).unwrap();
        bad["level"] = json!("loud");
        assert!(check(own_type(topics::LOG).unwrap().schema(), &bad).is_err());
    }

    #[test]
    fn arena_fits() {
        let arena = an_arena();
        fits(topics::SIM_ARENA, &arena, "objects");
        let schema = own_type(topics::SIM_ARENA).unwrap().schema();
        let mut bad = serde_json::to_value(&arena).unwrap();
        bad["objects"][1]["kind"] = json!("sphere");
        assert!(check(schema, &bad).is_err());
        let mut bad = serde_json::to_value(&arena).unwrap();
        bad["objects"][0]["color"] = json!([255, 0]);
        assert!(check(schema, &bad).is_err());
    }

    #[test]
    fn each_topic_has_one_type_and_a_name_one_schema() {
        for (i, a) in OWN_TYPES.iter().enumerate() {
            for b in &OWN_TYPES[i + 1..] {
                assert!(a.topic != b.topic, "{a:?} and {b:?}");
                if a.name == b.name {
                    assert_eq!(
                        a.schema()["properties"],
                        b.schema()["properties"],
                        "{a:?} and {b:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_vision_messages_fit() {
        use mecha10_nodes::vision::{ClassificationMessage, DetectionsMessage, VisionStatus};
        use mecha10_vision::{BoundingBox, ClassScore, Detection};
        let score = ClassScore {
            label: "cat".into(),
            class_index: 3,
            confidence: 0.75,
        };
        let classification = ClassificationMessage {
            label: "cat".into(),
            class_index: 3,
            confidence: 0.75,
            top_k: vec![score],
            frame_timestamp_ns: 1,
            model: "models/demo/model.onnx".into(),
        };
        fits(topics::VISION_CLASSIFICATION, &classification, "top_k");
        let detections = DetectionsMessage {
            detections: vec![Detection {
                label: "box".into(),
                class_index: 0,
                confidence: 0.9,
                bbox: BoundingBox {
                    x: 1.0,
                    y: 2.0,
                    width: 30.0,
                    height: 40.0,
                },
            }],
            frame_width: 320,
            frame_height: 240,
            frame_timestamp_ns: 2,
            model: "models/det/model.onnx".into(),
        };
        fits(topics::VISION_DETECTIONS, &detections, "detections");
        let mut status = VisionStatus {
            model: "m".into(),
            backend: "tract".into(),
            ..VisionStatus::default()
        };
        fits(topics::VISION_DETECTOR_STATUS, &status, "processed");
        status.last_error = Some("too small".into());
        fits(topics::VISION_CLASSIFIER_STATUS, &status, "rejected");
    }

    /// Every keyword of every schema is one `validate::check` checks (or an annotation), so
    /// the recorder's check and Python's `jsonschema` decide alike.
    #[test]
    fn every_schema_uses_only_the_keywords_the_recorder_checks() {
        fn walk(schema: &Value, at: &str) {
            let object = schema
                .as_object()
                .unwrap_or_else(|| panic!("{at}: not an object"));
            for (keyword, arg) in object {
                assert!(KEYWORDS.contains(&keyword.as_str()), "{at}: {keyword}");
                match keyword.as_str() {
                    "properties" => {
                        for (name, sub) in arg.as_object().unwrap() {
                            walk(sub, &format!("{at}.{name}"));
                        }
                    }
                    "items" => walk(arg, &format!("{at}[]")),
                    "allOf" | "anyOf" => {
                        for (i, sub) in arg.as_array().unwrap().iter().enumerate() {
                            walk(sub, &format!("{at}.{keyword}[{i}]"));
                        }
                    }
                    _ => {}
                }
            }
        }
        for ty in &OWN_TYPES {
            walk(ty.schema(), &ty.schema_name());
        }
        for shape in Foxglove::ALL {
            walk(&shape.schema(), shape.name());
        }
        walk(&any_json("mecha10.topic/x", "/x", true), "any object");
        walk(&any_json("mecha10.topic/x", "/x", false), "any value");
    }

    /// Whether Foxglove makes message fields of `schema`, as its JSON Schema reader does: an
    /// object with `properties`, each of one `type` (boolean, string, maybe base64, number,
    /// integer, an object of the same, or an array of one of those), or it refuses the
    /// channel.
    fn foxglove_reads(schema: &Value, at: &str) {
        assert_eq!(schema["type"], "object", "{at}");
        let properties = schema["properties"]
            .as_object()
            .unwrap_or_else(|| panic!("{at}: no properties"));
        for (name, field) in properties {
            let at = format!("{at}.{name}");
            assert!(field.get("oneOf").is_none(), "{at}");
            match field["type"].as_str() {
                Some("boolean" | "number" | "integer") => {}
                Some("string") => assert!(
                    field.get("contentEncoding").is_none_or(|e| e == "base64"),
                    "{at}"
                ),
                Some("object") => foxglove_reads(field, &at),
                Some("array") => match field["items"]["type"].as_str() {
                    Some("boolean" | "number" | "integer") => {}
                    Some("string") => assert!(field["items"].get("contentEncoding").is_none()),
                    Some("object") => foxglove_reads(&field["items"], &format!("{at}[]")),
                    other => panic!("{at}: items of type {other:?}"),
                },
                other => panic!("{at}: type {other:?}"),
            }
        }
    }

    #[test]
    fn foxglove_reads_every_schema_of_an_object() {
        // A behavior command may be a bare string: not an object Foxglove can read.
        for ty in OWN_TYPES
            .iter()
            .filter(|t| t.topic != topics::BEHAVIOR_CONTROL)
        {
            foxglove_reads(ty.schema(), &ty.schema_name());
        }
        for shape in Foxglove::ALL {
            foxglove_reads(&shape.schema(), shape.name());
        }
        foxglove_reads(&any_json("mecha10.topic/x", "/x", true), "any");
    }

    #[test]
    fn a_schema_names_itself_and_its_dialect() {
        let schema = own_type(topics::ODOM).unwrap().schema();
        assert_eq!(schema["$schema"], DIALECT);
        assert_eq!(schema["title"], "mecha10.Odometry");
        assert_eq!(schema["type"], "object");
        assert_eq!(
            schema["required"],
            json!(["timestamp", "x", "y", "theta", "linear_vel", "angular_vel"])
        );
    }
}
