//! What a bus message becomes in a recording ([`encode`]), and the bus payload a recorded
//! message gives back ([`payload`]), byte for byte.
//!
//! - Camera frames (raw `M10I` frames on any topic) become `foxglove.RawImage`, or
//!   `foxglove.CompressedImage` for a JPEG or PNG frame. The frame header's fields that
//!   Foxglove's shape has no place for go under `mecha10`, so the frame rebuilds exactly.
//! - `/scan` becomes `foxglove.LaserScan`, and `/odom` `foxglove.PoseInFrame` with a
//!   `foxglove.FrameTransform` (`odom` to `base_link`) beside it; `/sim/arena` becomes a
//!   `foxglove.SceneUpdate` of the floor, the walls and the objects in their colours, in the
//!   `odom` frame (the simulator's odometry is its world pose). Their `mecha10` member, the
//!   object's first, is the published payload itself, so it is cut out again as it was.
//!   `/log`, the session's log lines, becomes `foxglove.Log` the same way.
//! - Other topics of a type we know are written as published, under that type's schema, once
//!   the message is checked against it; topics of a type we do not know, under a schema that
//!   takes any JSON; payloads that are not JSON, or raw and not a frame, as bytes.
//!
//! Each Foxglove shape's `timestamp` is the time the message was published (the message's
//! log time), so that all channels of a file share one clock; a message's own timestamp (on
//! its publisher's clock, simulated time in a simulation) stays in `mecha10`.

use std::borrow::Cow;

use base64::Engine as _;
use mecha10_core::messages::{topics, Image, ImageEncoding, LaserScan, Odometry};
use mecha10_messaging::Encoding;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::foxglove::Foxglove;
use super::schema::{self, OwnType};
use super::validate;

/// The frame odometry is measured in.
const ODOM_FRAME: &str = "odom";
/// The robot's body frame: the child of [`ODOM_FRAME`], and the lidar's frame.
const BASE_FRAME: &str = "base_link";
/// The frame of camera images.
const CAMERA_FRAME: &str = "camera";

/// The start of every message whose `mecha10` member is the published payload.
const EMBEDDED: &[u8] = br#"{"mecha10":"#;

const BASE64: base64::engine::GeneralPurpose = base64::engine::general_purpose::STANDARD;

/// How a message is written: under which schema, and so how its payload is got back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Shape {
    /// One of Foxglove's well-known schemas.
    Foxglove(Foxglove),
    /// Our own schema of the topic's type; the message is the payload as published.
    Own(&'static OwnType),
    /// JSON of a type we have no schema for, or that does not fit its topic's type; the
    /// message is the payload as published, under a schema that takes any JSON object (or,
    /// when it is not an object, any JSON value).
    AnyJson { object: bool },
    /// Not JSON: the payload as published, with no schema.
    Bytes,
}

/// One message as the file holds it: the payload itself, or made from it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Shaped<'a> {
    pub(crate) shape: Shape,
    pub(crate) data: Cow<'a, [u8]>,
}

impl Shaped<'_> {
    fn made(shape: Shape, data: Vec<u8>) -> Shaped<'static> {
        Shaped {
            shape,
            data: Cow::Owned(data),
        }
    }
}

/// What one bus message becomes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Encoded<'a> {
    /// The message, then, for `/odom`, the transform written beside it.
    pub(crate) messages: Vec<Shaped<'a>>,
    /// Why the message is not in the shape its topic usually takes.
    pub(crate) note: Option<String>,
}

impl<'a> Encoded<'a> {
    /// The payload as it is, in `shape`.
    fn one(shape: Shape, payload: &'a [u8], note: Option<String>) -> Encoded<'a> {
        Encoded {
            messages: vec![Shaped {
                shape,
                data: Cow::Borrowed(payload),
            }],
            note,
        }
    }
}

/// How the bus payload is got back from a recorded message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Unwrap {
    /// The message is the payload.
    Verbatim,
    /// The payload is the message's `mecha10` member, its first.
    Embedded,
    /// The payload is the `M10I` frame a `foxglove.RawImage` holds.
    RawImage,
    /// The payload is the `M10I` frame a `foxglove.CompressedImage` holds.
    CompressedImage,
}

/// What the bus message `payload` on `topic`, published at `publish_ns`, is written as.
pub(crate) fn encode<'a>(
    topic: &str,
    encoding: Encoding,
    publish_ns: u64,
    payload: &'a [u8],
) -> Encoded<'a> {
    if encoding != Encoding::Json {
        return match Image::from_bytes(payload) {
            Ok(image) => match image_message(&image, publish_ns) {
                Ok(shaped) => Encoded {
                    messages: vec![shaped],
                    note: None,
                },
                Err(why) => Encoded::one(Shape::Bytes, payload, Some(why)),
            },
            Err(e) => {
                let note =
                    (topic == topics::CAMERA_RGB).then(|| format!("is not a camera frame: {e}"));
                Encoded::one(Shape::Bytes, payload, note)
            }
        };
    }
    let Some(ty) = schema::own_type(topic) else {
        return match serde_json::from_slice::<serde::de::IgnoredAny>(payload) {
            Ok(_) => {
                let object = payload.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{');
                Encoded::one(Shape::AnyJson { object }, payload, None)
            }
            Err(e) => Encoded::one(Shape::Bytes, payload, Some(format!("is not JSON: {e}"))),
        };
    };
    let value: Value = match serde_json::from_slice(payload) {
        Ok(value) => value,
        Err(e) => return Encoded::one(Shape::Bytes, payload, Some(format!("is not JSON: {e}"))),
    };
    if let Err(mismatch) = validate::check(ty.schema(), &value) {
        let note = format!("does not fit {}: {mismatch}", ty.schema_name());
        let shape = Shape::AnyJson {
            object: value.is_object(),
        };
        return Encoded::one(shape, payload, Some(note));
    }
    let shaped = match topic {
        topics::ODOM => Some(odometry_messages(&value, publish_ns, payload)),
        topics::SCAN => Some(laser_scan_message(&value, publish_ns, payload).map(|m| vec![m])),
        topics::SIM_ARENA => Some(arena_message(&value, publish_ns, payload).map(|m| vec![m])),
        topics::LOG => Some(log_message(&value, payload).map(|m| vec![m])),
        _ => None,
    };
    match shaped {
        Some(Ok(messages)) => Encoded {
            messages,
            note: None,
        },
        Some(Err(why)) => Encoded::one(Shape::Own(ty), payload, Some(why)),
        None => Encoded::one(Shape::Own(ty), payload, None),
    }
}

/// The bus payload of a recorded message, as it was published.
pub(crate) fn payload(unwrap: Unwrap, data: &[u8]) -> Result<Cow<'_, [u8]>, String> {
    match unwrap {
        Unwrap::Verbatim => Ok(Cow::Borrowed(data)),
        Unwrap::Embedded => embedded(data).map(Cow::Borrowed),
        Unwrap::RawImage => {
            let m: RawImage = serde_json::from_slice(data).map_err(|e| e.to_string())?;
            let pixels = BASE64.decode(&m.data).map_err(|e| format!("data: {e}"))?;
            if m.encoding != ImageEncoding::Rgb8.name()
                || Some(m.step) != m.width.checked_mul(3)
                || Some(pixels.len()) != (m.step as usize).checked_mul(m.height as usize)
            {
                return Err(format!(
                    "a {}x{} {} image of step {} with {} bytes is not a frame mecha10 publishes",
                    m.width,
                    m.height,
                    m.encoding,
                    m.step,
                    pixels.len()
                ));
            }
            let image = Image {
                width: m.width,
                height: m.height,
                timestamp_ns: m.mecha10.timestamp_ns,
                encoding: ImageEncoding::Rgb8,
                data: pixels,
            };
            Ok(Cow::Owned(image.to_bytes()))
        }
        Unwrap::CompressedImage => {
            let m: CompressedImage = serde_json::from_slice(data).map_err(|e| e.to_string())?;
            let file = BASE64.decode(&m.data).map_err(|e| format!("data: {e}"))?;
            let encoding = [ImageEncoding::Jpeg, ImageEncoding::Png]
                .into_iter()
                .find(|e| e.name() == m.format)
                .ok_or_else(|| format!("format `{}` is not jpeg or png", m.format))?;
            let image = Image {
                width: m.mecha10.width,
                height: m.mecha10.height,
                timestamp_ns: m.mecha10.timestamp_ns,
                encoding,
                data: file,
            };
            Ok(Cow::Owned(image.to_bytes()))
        }
    }
}

/// The `mecha10` member of a message that starts with it.
fn embedded(data: &[u8]) -> Result<&[u8], String> {
    let rest = data
        .strip_prefix(EMBEDDED)
        .ok_or("the message does not start with its `mecha10` member")?;
    let mut values =
        serde_json::Deserializer::from_slice(rest).into_iter::<serde::de::IgnoredAny>();
    match values.next() {
        Some(Ok(_)) => {}
        Some(Err(e)) => return Err(format!("its `mecha10` member: {e}")),
        None => return Err("its `mecha10` member is empty".into()),
    }
    let end = values.byte_offset();
    match rest.get(end) {
        Some(b',') => Ok(&rest[..end]),
        _ => Err("its `mecha10` member is not followed by the others".into()),
    }
}

/// `{"mecha10":<payload>,` then the members of `shape`.
fn embed(payload: &[u8], shape: &impl Serialize) -> Result<Vec<u8>, String> {
    let first = payload.first().copied().unwrap_or(b' ');
    let last = payload.last().copied().unwrap_or(b' ');
    if first.is_ascii_whitespace() || last.is_ascii_whitespace() {
        // The payload would not come back with its white space: it stays as it is.
        return Err("has white space around it".into());
    }
    let members = serde_json::to_vec(shape).map_err(|e| format!("cannot be shaped: {e}"))?;
    let mut out = Vec::with_capacity(EMBEDDED.len() + payload.len() + members.len());
    out.extend_from_slice(EMBEDDED);
    out.extend_from_slice(payload);
    out.push(b',');
    // `members` is `{...}` with at least one member: drop its `{`.
    out.extend_from_slice(&members[1..]);
    Ok(out)
}

/// A Foxglove time: seconds and nanoseconds since the UNIX epoch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Time {
    sec: u32,
    nsec: u32,
}

impl Time {
    fn from_ns(ns: u64) -> Time {
        Time {
            sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Debug, Serialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Debug, Serialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

impl Quaternion {
    const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A turn of `theta` radians about +z.
    fn yaw(theta: f64) -> Quaternion {
        let (sin, cos) = (theta / 2.0).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: sin,
            w: cos,
        }
    }
}

#[derive(Debug, Serialize)]
struct Pose {
    position: Vector3,
    orientation: Quaternion,
}

#[derive(Debug, Serialize, Deserialize)]
struct RawImage {
    timestamp: Time,
    frame_id: String,
    width: u32,
    height: u32,
    encoding: String,
    step: u32,
    data: String,
    mecha10: RawImageRest,
}

/// What an `M10I` frame's header holds that `foxglove.RawImage` does not.
#[derive(Debug, Serialize, Deserialize)]
struct RawImageRest {
    timestamp_ns: u64,
}

#[derive(Debug, Serialize, Deserialize)]
struct CompressedImage {
    timestamp: Time,
    frame_id: String,
    data: String,
    format: String,
    mecha10: CompressedImageRest,
}

/// What an `M10I` frame's header holds that `foxglove.CompressedImage` does not.
#[derive(Debug, Serialize, Deserialize)]
struct CompressedImageRest {
    timestamp_ns: u64,
    width: u32,
    height: u32,
}

fn image_message(image: &Image, publish_ns: u64) -> Result<Shaped<'static>, String> {
    let timestamp = Time::from_ns(publish_ns);
    let (shape, data) = match image.encoding {
        ImageEncoding::Rgb8 => {
            let step = image
                .width
                .checked_mul(3)
                .ok_or_else(|| format!("is a frame {} pixels wide", image.width))?;
            let message = RawImage {
                timestamp,
                frame_id: CAMERA_FRAME.into(),
                width: image.width,
                height: image.height,
                encoding: ImageEncoding::Rgb8.name().into(),
                step,
                data: BASE64.encode(&image.data),
                mecha10: RawImageRest {
                    timestamp_ns: image.timestamp_ns,
                },
            };
            (Foxglove::RawImage, serde_json::to_vec(&message))
        }
        encoding => {
            let message = CompressedImage {
                timestamp,
                frame_id: CAMERA_FRAME.into(),
                data: BASE64.encode(&image.data),
                format: encoding.name().into(),
                mecha10: CompressedImageRest {
                    timestamp_ns: image.timestamp_ns,
                    width: image.width,
                    height: image.height,
                },
            };
            (Foxglove::CompressedImage, serde_json::to_vec(&message))
        }
    };
    Ok(Shaped::made(
        Shape::Foxglove(shape),
        data.map_err(|e| format!("cannot be shaped: {e}"))?,
    ))
}

#[derive(Serialize)]
struct PoseInFrame {
    timestamp: Time,
    frame_id: &'static str,
    pose: Pose,
}

#[derive(Serialize)]
struct FrameTransform {
    timestamp: Time,
    parent_frame_id: &'static str,
    child_frame_id: &'static str,
    translation: Vector3,
    rotation: Quaternion,
}

/// `/odom` as a pose in the odometry frame, and the transform from it to the robot's body.
fn odometry_messages(
    value: &Value,
    publish_ns: u64,
    payload: &[u8],
) -> Result<Vec<Shaped<'static>>, String> {
    let odom =
        Odometry::deserialize(value).map_err(|e| format!("does not read as Odometry: {e}"))?;
    let timestamp = Time::from_ns(publish_ns);
    let position = || Vector3 {
        x: odom.x,
        y: odom.y,
        z: 0.0,
    };
    let pose = PoseInFrame {
        timestamp,
        frame_id: ODOM_FRAME,
        pose: Pose {
            position: position(),
            orientation: Quaternion::yaw(odom.theta),
        },
    };
    let transform = FrameTransform {
        timestamp,
        parent_frame_id: ODOM_FRAME,
        child_frame_id: BASE_FRAME,
        translation: position(),
        rotation: Quaternion::yaw(odom.theta),
    };
    Ok(vec![
        Shaped::made(
            Shape::Foxglove(Foxglove::PoseInFrame),
            embed(payload, &pose)?,
        ),
        Shaped::made(
            Shape::Foxglove(Foxglove::FrameTransform),
            serde_json::to_vec(&transform).map_err(|e| format!("cannot be shaped: {e}"))?,
        ),
    ])
}

#[derive(Serialize)]
struct LaserScanShape<'a> {
    timestamp: Time,
    frame_id: &'static str,
    pose: Pose,
    start_angle: f64,
    end_angle: f64,
    ranges: &'a [f32],
    intensities: &'a [f32],
}

/// `/scan` in the robot's body frame (where on the body the lidar sits is the robot
/// model's business, which the recorder does not read).
fn laser_scan_message(
    value: &Value,
    publish_ns: u64,
    payload: &[u8],
) -> Result<Shaped<'static>, String> {
    let scan =
        LaserScan::deserialize(value).map_err(|e| format!("does not read as LaserScan: {e}"))?;
    // A range beyond f32 reads as infinite, which JSON cannot hold.
    if let Some(bad) = scan.ranges.iter().position(|r| !r.is_finite()) {
        return Err(format!("has a range too large for a float (ranges[{bad}])"));
    }
    let shape = LaserScanShape {
        timestamp: Time::from_ns(publish_ns),
        frame_id: BASE_FRAME,
        pose: Pose {
            position: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            orientation: Quaternion::IDENTITY,
        },
        start_angle: scan.angle_min,
        end_angle: scan.angle_max,
        ranges: &scan.ranges,
        intensities: &[],
    };
    Ok(Shaped::made(
        Shape::Foxglove(Foxglove::LaserScan),
        embed(payload, &shape)?,
    ))
}

#[derive(Debug, Serialize)]
struct Log {
    timestamp: Time,
    level: u8,
    message: String,
    name: String,
    file: &'static str,
    line: u32,
}

/// A `/log` line as a `foxglove.Log`, stamped with the time the supervisor read it.
fn log_message(value: &Value, payload: &[u8]) -> Result<Shaped<'static>, String> {
    use mecha10_core::messages::{LogLevel, LogLine};
    let line = LogLine::deserialize(value).map_err(|e| format!("does not read as LogLine: {e}"))?;
    let level = match line.level {
        LogLevel::Unknown => 0,
        LogLevel::Trace | LogLevel::Debug => 1,
        LogLevel::Info => 2,
        LogLevel::Warn => 3,
        LogLevel::Error => 4,
    };
    let log = Log {
        timestamp: Time::from_ns(line.timestamp_ns),
        level,
        message: line.message,
        name: line.node,
        file: "",
        line: 0,
    };
    Ok(Shaped::made(
        Shape::Foxglove(Foxglove::Log),
        embed(payload, &log)?,
    ))
}

#[derive(Debug, Serialize)]
struct SceneUpdate {
    deletions: [(); 0],
    entities: Vec<SceneEntity>,
}

#[derive(Debug, Serialize)]
struct SceneEntity {
    timestamp: Time,
    frame_id: &'static str,
    id: String,
    lifetime: Time,
    frame_locked: bool,
    metadata: Vec<KeyValue>,
    arrows: [(); 0],
    cubes: Vec<Cube>,
    spheres: [(); 0],
    cylinders: Vec<Cylinder>,
    lines: [(); 0],
    triangles: [(); 0],
    texts: [(); 0],
    models: [(); 0],
}

impl SceneEntity {
    fn new(timestamp: Time, id: String) -> SceneEntity {
        SceneEntity {
            timestamp,
            frame_id: ODOM_FRAME,
            id,
            // Zero: until replaced.
            lifetime: Time { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: Vec::new(),
            arrows: [],
            cubes: Vec::new(),
            spheres: [],
            cylinders: Vec::new(),
            lines: [],
            triangles: [],
            texts: [],
            models: [],
        }
    }

    /// [`SceneEntity::new`], with `name` (if any) in its metadata.
    fn named(timestamp: Time, id: String, name: &Option<String>) -> SceneEntity {
        let mut entity = SceneEntity::new(timestamp, id);
        if let Some(name) = name {
            entity.metadata.push(KeyValue {
                key: "name",
                value: name.clone(),
            });
        }
        entity
    }
}

#[derive(Debug, Serialize)]
struct KeyValue {
    key: &'static str,
    value: String,
}

#[derive(Debug, Serialize)]
struct Cube {
    pose: Pose,
    size: Vector3,
    color: Rgba,
}

#[derive(Debug, Serialize)]
struct Cylinder {
    pose: Pose,
    size: Vector3,
    bottom_scale: f64,
    top_scale: f64,
    color: Rgba,
}

impl From<Cube> for Cylinder {
    /// The upright cylinder that fills the box.
    fn from(cube: Cube) -> Cylinder {
        Cylinder {
            pose: cube.pose,
            size: cube.size,
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: cube.color,
        }
    }
}

#[derive(Debug, Serialize)]
struct Rgba {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

impl Rgba {
    fn of([r, g, b]: [u8; 3]) -> Rgba {
        let unit = |c: u8| f64::from(c) / 255.0;
        Rgba {
            r: unit(r),
            g: unit(g),
            b: unit(b),
            a: 1.0,
        }
    }
}

/// A box of `size` centred at `center`, turned by `yaw`.
fn cube(center: [f64; 3], size: [f64; 3], yaw: f64, color: [u8; 3]) -> Cube {
    Cube {
        pose: Pose {
            position: Vector3 {
                x: center[0],
                y: center[1],
                z: center[2],
            },
            orientation: Quaternion::yaw(yaw),
        },
        size: Vector3 {
            x: size[0],
            y: size[1],
            z: size[2],
        },
        color: Rgba::of(color),
    }
}

/// The floor 1 cm thick below z = 0.
const FLOOR_THICKNESS: f64 = 0.01;

/// A goal: a green disc 2 cm thick on the floor, half transparent.
const GOAL_THICKNESS: f64 = 0.02;
const GOAL_COLOR: [u8; 3] = [0x2e, 0xcc, 0x71];

/// `/sim/arena` as a scene: an entity `floor`, one `walls` of four boxes around it, one per
/// object, `object/<index>`, and one per goal, `goal/<index>` (a green disc), each's label
/// (if any) in its metadata.
fn arena_message(
    value: &Value,
    publish_ns: u64,
    payload: &[u8],
) -> Result<Shaped<'static>, String> {
    let arena = mecha10_sim::Arena::deserialize(value)
        .map_err(|e| format!("does not read as Arena: {e}"))?;
    let timestamp = Time::from_ns(publish_ns);
    let [hx, hy] = arena.half_extents;
    let (h, t) = (arena.wall_height, arena.wall_thickness);
    let mut floor = SceneEntity::new(timestamp, "floor".into());
    floor.cubes.push(cube(
        [0.0, 0.0, -FLOOR_THICKNESS / 2.0],
        [2.0 * hx, 2.0 * hy, FLOOR_THICKNESS],
        0.0,
        arena.floor_color,
    ));
    let mut walls = SceneEntity::new(timestamp, "walls".into());
    let color = arena.wall_color;
    walls.cubes.extend([
        cube(
            [0.0, hy + t / 2.0, h / 2.0],
            [2.0 * (hx + t), t, h],
            0.0,
            color,
        ),
        cube(
            [0.0, -hy - t / 2.0, h / 2.0],
            [2.0 * (hx + t), t, h],
            0.0,
            color,
        ),
        cube([hx + t / 2.0, 0.0, h / 2.0], [t, 2.0 * hy, h], 0.0, color),
        cube([-hx - t / 2.0, 0.0, h / 2.0], [t, 2.0 * hy, h], 0.0, color),
    ]);
    let mut entities = vec![floor, walls];
    for (index, object) in arena.objects.iter().enumerate() {
        let mut entity = SceneEntity::named(timestamp, format!("object/{index}"), &object.name);
        let shape = cube(object.center, object.size, object.yaw, object.color);
        match object.kind {
            mecha10_sim::ArenaShape::Box => entity.cubes.push(shape),
            mecha10_sim::ArenaShape::Cylinder => entity.cylinders.push(shape.into()),
        }
        entities.push(entity);
    }
    for (index, goal) in arena.goals.iter().enumerate() {
        let mut entity = SceneEntity::named(timestamp, format!("goal/{index}"), &goal.name);
        let mut disc: Cylinder = cube(
            [goal.center[0], goal.center[1], GOAL_THICKNESS / 2.0],
            [2.0 * goal.radius, 2.0 * goal.radius, GOAL_THICKNESS],
            0.0,
            GOAL_COLOR,
        )
        .into();
        disc.color.a = 0.5;
        entity.cylinders.push(disc);
        entities.push(entity);
    }
    let scene = SceneUpdate {
        deletions: [],
        entities,
    };
    Ok(Shaped::made(
        Shape::Foxglove(Foxglove::SceneUpdate),
        embed(payload, &scene)?,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// Checks `data` against `shape`'s schema; the message as JSON.
    fn valid(shape: Foxglove, data: &[u8]) -> Value {
        let value: Value = serde_json::from_slice(data).unwrap();
        validate::check(&shape.schema(), &value)
            .unwrap_or_else(|e| panic!("{}: {e}\n{value}", shape.name()));
        value
    }

    const AT: u64 = 1_700_000_000_123_456_789;

    #[test]
    fn odometry_is_a_pose_in_frame_with_a_transform_beside_it_and_comes_back_exactly() {
        let published = br#"{"timestamp":5.44,"x":1.5,"y":-0.5,"theta":1.5707963267948966,"linear_vel":0.3,"angular_vel":0.1}"#;
        let encoded = encode(topics::ODOM, Encoding::Json, AT, published);
        assert_eq!(encoded.note, None);
        let [pose, transform] = &encoded.messages[..] else {
            panic!("{encoded:?}")
        };
        assert_eq!(pose.shape, Shape::Foxglove(Foxglove::PoseInFrame));
        let value = valid(Foxglove::PoseInFrame, &pose.data);
        assert_eq!(
            value["timestamp"],
            json!({"sec": 1_700_000_000u32, "nsec": 123_456_789})
        );
        assert_eq!(value["frame_id"], "odom");
        assert_eq!(
            value["pose"]["position"],
            json!({"x": 1.5, "y": -0.5, "z": 0.0})
        );
        let q = &value["pose"]["orientation"];
        let half = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q["z"].as_f64().unwrap() - half).abs() < 1e-12, "{q}");
        assert!((q["w"].as_f64().unwrap() - half).abs() < 1e-12, "{q}");
        assert_eq!(
            payload(Unwrap::Embedded, &pose.data).unwrap(),
            &published[..]
        );

        assert_eq!(transform.shape, Shape::Foxglove(Foxglove::FrameTransform));
        let value = valid(Foxglove::FrameTransform, &transform.data);
        assert_eq!(value["parent_frame_id"], "odom");
        assert_eq!(value["child_frame_id"], "base_link");
        assert_eq!(value["translation"], json!({"x": 1.5, "y": -0.5, "z": 0.0}));
        assert_eq!(value["rotation"], *q);
    }

    #[test]
    fn a_log_line_is_a_foxglove_log_and_comes_back_exactly() {
        let published = br#"{"timestamp_ns":1700000000500000000,"node":"speaker","level":"warn","message":"said: hello"}"#;
        let encoded = encode(topics::LOG, Encoding::Json, AT, published);
        let [log] = &encoded.messages[..] else {
            panic!("{encoded:?}")
        };
        assert_eq!(log.shape, Shape::Foxglove(Foxglove::Log));
        let value = valid(Foxglove::Log, &log.data);
        assert_eq!(
            value["timestamp"],
            json!({"sec": 1_700_000_000u32, "nsec": 500_000_000})
        );
        assert_eq!(value["level"], 3);
        assert_eq!(value["message"], "said: hello");
        assert_eq!(value["name"], "speaker");
        assert_eq!(
            payload(Unwrap::Embedded, &log.data).unwrap(),
            &published[..]
        );
    }

    #[test]
    fn the_arena_is_a_scene_of_floor_walls_and_objects_and_comes_back_exactly() {
        let arena = super::super::schema::tests::an_arena();
        let published = serde_json::to_vec(&arena).unwrap();
        let encoded = encode(topics::SIM_ARENA, Encoding::Json, AT, &published);
        assert_eq!(encoded.note, None);
        let [scene] = &encoded.messages[..] else {
            panic!("{encoded:?}")
        };
        assert_eq!(scene.shape, Shape::Foxglove(Foxglove::SceneUpdate));
        let value = valid(Foxglove::SceneUpdate, &scene.data);
        let entities = value["entities"].as_array().unwrap();
        let ids: Vec<&str> = entities.iter().map(|e| e["id"].as_str().unwrap()).collect();
        assert_eq!(ids, ["floor", "walls", "object/0", "object/1"]);
        for entity in entities {
            assert_eq!(entity["frame_id"], "odom");
            assert_eq!(entity["lifetime"], json!({"sec": 0, "nsec": 0}));
        }
        let (hx, hy) = (arena.half_extents[0], arena.half_extents[1]);
        let floor = &entities[0]["cubes"][0];
        assert_eq!(floor["size"]["x"], 2.0 * hx);
        assert_eq!(floor["size"]["y"], 2.0 * hy);
        assert_eq!(entities[1]["cubes"].as_array().unwrap().len(), 4);
        let north = &entities[1]["cubes"][0];
        assert_eq!(
            north["pose"]["position"]["y"],
            hy + arena.wall_thickness / 2.0
        );
        assert_eq!(north["size"]["z"], arena.wall_height);
        // The named red box, turned 30° in the file: world (2, 1), 0.5 m up.
        let crate_box = &entities[2];
        assert_eq!(
            crate_box["metadata"],
            json!([{"key": "name", "value": "crate"}])
        );
        let cube = &crate_box["cubes"][0];
        assert_eq!(
            cube["pose"]["position"],
            json!({"x": 2.0, "y": 1.0, "z": 0.5})
        );
        assert_eq!(cube["size"], json!({"x": 1.5, "y": 0.5, "z": 1.0}));
        assert_eq!(
            cube["color"],
            json!({"r": 1.0, "g": 0.0, "b": 0.0, "a": 1.0})
        );
        let q = &cube["pose"]["orientation"];
        assert!(
            (q["z"].as_f64().unwrap() - 15f64.to_radians().sin()).abs() < 1e-12,
            "{q}"
        );
        let post = &entities[3];
        assert_eq!(post["metadata"], json!([]));
        assert_eq!(post["cubes"], json!([]));
        assert_eq!(
            post["cylinders"][0]["size"],
            json!({"x": 0.6, "y": 0.6, "z": 1.5})
        );
        assert_eq!(
            payload(Unwrap::Embedded, &scene.data).unwrap(),
            &published[..]
        );
    }

    #[test]
    fn a_scan_is_a_laser_scan_in_the_body_frame_and_comes_back_exactly() {
        let published = br#"{"timestamp":5.5,"angle_min":-3.141592653589793,"angle_max":3.12413936106985,"angle_increment":0.017453292519943295,"range_min":0.05,"range_max":12.0,"ranges":[6.6955276,12.0,0.05]}"#;
        let encoded = encode(topics::SCAN, Encoding::Json, AT, published);
        let [scan] = &encoded.messages[..] else {
            panic!("{encoded:?}")
        };
        assert_eq!(scan.shape, Shape::Foxglove(Foxglove::LaserScan));
        let value = valid(Foxglove::LaserScan, &scan.data);
        assert_eq!(value["frame_id"], "base_link");
        assert_eq!(value["start_angle"], -std::f64::consts::PI);
        assert_eq!(value["end_angle"], 3.12413936106985);
        assert_eq!(value["ranges"], json!([6.6955276, 12.0, 0.05]));
        assert_eq!(value["intensities"], json!([]));
        assert_eq!(
            value["pose"],
            json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                   "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
        );
        assert_eq!(
            value["mecha10"],
            serde_json::from_slice::<Value>(published).unwrap()
        );
        assert_eq!(
            payload(Unwrap::Embedded, &scan.data).unwrap(),
            &published[..]
        );
    }

    fn image(encoding: ImageEncoding, data: Vec<u8>) -> Vec<u8> {
        Image {
            width: 4,
            height: 2,
            timestamp_ns: 5_440_000_000,
            encoding,
            data,
        }
        .to_bytes()
    }

    #[test]
    fn a_raw_frame_is_a_raw_image_and_rebuilds_byte_for_byte() {
        let pixels: Vec<u8> = (0..24).collect();
        let frame = image(ImageEncoding::Rgb8, pixels.clone());
        // On any topic: a frame is known by its header.
        let encoded = encode("/front/rgb", Encoding::Raw, AT, &frame);
        let [shaped] = &encoded.messages[..] else {
            panic!("{encoded:?}")
        };
        assert_eq!(shaped.shape, Shape::Foxglove(Foxglove::RawImage));
        let value = valid(Foxglove::RawImage, &shaped.data);
        assert_eq!(
            (
                &value["width"],
                &value["height"],
                &value["step"],
                &value["encoding"]
            ),
            (&json!(4), &json!(2), &json!(12), &json!("rgb8"))
        );
        assert_eq!(value["frame_id"], "camera");
        assert_eq!(
            BASE64.decode(value["data"].as_str().unwrap()).unwrap(),
            pixels
        );
        assert_eq!(value["mecha10"], json!({"timestamp_ns": 5_440_000_000u64}));
        assert_eq!(payload(Unwrap::RawImage, &shaped.data).unwrap(), &frame[..]);
    }

    #[test]
    fn a_jpeg_or_png_frame_is_a_compressed_image_and_rebuilds_byte_for_byte() {
        for (encoding, file) in [
            (ImageEncoding::Jpeg, vec![0xFF, 0xD8, 0xFF, 0xE0, 1, 2, 3]),
            (ImageEncoding::Png, b"\x89PNG\r\n\x1a\nrest".to_vec()),
        ] {
            let frame = image(encoding, file.clone());
            let encoded = encode(topics::CAMERA_RGB, Encoding::Raw, AT, &frame);
            let shaped = &encoded.messages[0];
            assert_eq!(shaped.shape, Shape::Foxglove(Foxglove::CompressedImage));
            let value = valid(Foxglove::CompressedImage, &shaped.data);
            assert_eq!(value["format"], encoding.name());
            assert_eq!(
                BASE64.decode(value["data"].as_str().unwrap()).unwrap(),
                file
            );
            assert_eq!(
                value["mecha10"],
                json!({"timestamp_ns": 5_440_000_000u64, "width": 4, "height": 2})
            );
            assert_eq!(
                payload(Unwrap::CompressedImage, &shaped.data).unwrap(),
                &frame[..]
            );
        }
    }

    #[test]
    fn a_raw_image_that_does_not_add_up_is_refused() {
        let frame = image(ImageEncoding::Rgb8, vec![7; 24]);
        let shaped = &encode(topics::CAMERA_RGB, Encoding::Raw, AT, &frame).messages[0];
        let mut value: Value = serde_json::from_slice(&shaped.data).unwrap();
        value["height"] = json!(3);
        let why = payload(Unwrap::RawImage, value.to_string().as_bytes()).unwrap_err();
        assert_eq!(
            why,
            "a 4x3 rgb8 image of step 12 with 24 bytes is not a frame mecha10 publishes"
        );
    }

    #[test]
    fn bytes_that_are_not_a_frame_stay_bytes() {
        let encoded = encode("/blob", Encoding::Raw, AT, b"\x00\x01");
        assert_eq!(encoded, Encoded::one(Shape::Bytes, b"\x00\x01", None));
        let encoded = encode(topics::CAMERA_RGB, Encoding::Raw, AT, b"M10I");
        assert_eq!(encoded.messages[0].shape, Shape::Bytes);
        assert_eq!(
            encoded.note.as_deref(),
            Some("is not a camera frame: not an image frame (missing or short `M10I` header)")
        );
    }

    #[test]
    fn our_types_are_written_as_published_under_their_own_schema() {
        let published = br#"{"behavior":"idle_wander","state":"running","status":"running","tick":29,"error":null,"tree":{"behavior":"idle_wander","tick":29,"status":"running","nodes":[{"id":0,"parent":null,"depth":0,"path":"root","kind":"node","name":"wander","status":"running","active":true}]},"dropped":0,"completions":{"success":0,"failure":0}}"#;
        let encoded = encode(topics::BEHAVIOR_STATUS, Encoding::Json, AT, published);
        let ty = schema::own_type(topics::BEHAVIOR_STATUS).unwrap();
        assert_eq!(encoded, Encoded::one(Shape::Own(ty), published, None));
        let encoded = encode("/my/topic", Encoding::Json, AT, b" {}");
        assert_eq!(
            encoded,
            Encoded::one(Shape::AnyJson { object: true }, b" {}", None)
        );
        let encoded = encode("/my/topic", Encoding::Json, AT, b"[1, 2]");
        assert_eq!(
            encoded,
            Encoded::one(Shape::AnyJson { object: false }, b"[1, 2]", None)
        );
    }

    #[test]
    fn a_message_that_does_not_fit_its_type_is_kept_as_it_is_and_says_why() {
        let odd = br#"{"x": "one"}"#;
        let encoded = encode(topics::ODOM, Encoding::Json, AT, odd);
        assert_eq!(
            encoded.messages,
            Encoded::one(Shape::AnyJson { object: true }, odd, None).messages
        );
        assert_eq!(
            encoded.note.as_deref(),
            Some("does not fit mecha10.Odometry: at $.x: expected number, found a string")
        );
        let encoded = encode(topics::CHATTER, Encoding::Json, AT, b"{oops");
        assert_eq!(encoded.messages[0].shape, Shape::Bytes);
        assert!(encoded.note.unwrap().starts_with("is not JSON: "));
    }

    #[test]
    fn white_space_around_an_odometry_payload_keeps_it_under_our_schema() {
        let published =
            b" {\"timestamp\":1,\"x\":0,\"y\":0,\"theta\":0,\"linear_vel\":0,\"angular_vel\":0}\n";
        let encoded = encode(topics::ODOM, Encoding::Json, AT, published);
        let ty = schema::own_type(topics::ODOM).unwrap();
        assert_eq!(
            encoded,
            Encoded::one(
                Shape::Own(ty),
                published,
                Some("has white space around it".into())
            )
        );
    }

    #[test]
    fn a_scan_with_a_range_beyond_f32_stays_under_our_schema() {
        let published = br#"{"timestamp":1,"angle_min":0,"angle_max":1,"angle_increment":1,"range_min":0,"range_max":1,"ranges":[1,1e300]}"#;
        let encoded = encode(topics::SCAN, Encoding::Json, AT, published);
        assert_eq!(
            encoded.messages[0].shape,
            Shape::Own(schema::own_type(topics::SCAN).unwrap())
        );
        assert_eq!(
            encoded.note.as_deref(),
            Some("has a range too large for a float (ranges[1])")
        );
    }

    #[test]
    fn an_embedded_payload_is_only_read_from_the_front() {
        assert_eq!(
            embedded(br#"{"frame_id":"odom","mecha10":{}}"#).unwrap_err(),
            "the message does not start with its `mecha10` member"
        );
        assert_eq!(
            embedded(br#"{"mecha10":{"a":[1,"}"]},"b":2}"#).unwrap(),
            br#"{"a":[1,"}"]}"#
        );
        assert!(embedded(br#"{"mecha10":{"a":1}"#).is_err());
        assert!(embedded(br#"{"mecha10":{"a":"#).is_err());
    }
}
