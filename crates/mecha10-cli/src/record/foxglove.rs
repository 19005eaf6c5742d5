//! Foxglove's well-known schemas that the recorder writes our topics in, written from the
//! field lists Foxglove documents for them, as JSON Schemas for its JSON message encoding:
//! `bytes` fields are base64 strings (`contentEncoding: base64`), times are `{sec, nsec}`.
//!
//! Each shape that stands for one of our messages has an optional `mecha10` member for what
//! the shape has no place for (`shape` says what it holds); its schema is declared here.

use serde_json::{json, Value};

use super::schema::{
    arena, array, boolean, laser_scan, log_line, number, object, odometry, root, string, unsigned,
};

/// The Foxglove schemas the recorder writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Foxglove {
    RawImage,
    CompressedImage,
    LaserScan,
    PoseInFrame,
    FrameTransform,
    SceneUpdate,
    Log,
}

impl Foxglove {
    pub(crate) const ALL: [Foxglove; 7] = [
        Foxglove::RawImage,
        Foxglove::CompressedImage,
        Foxglove::LaserScan,
        Foxglove::PoseInFrame,
        Foxglove::FrameTransform,
        Foxglove::SceneUpdate,
        Foxglove::Log,
    ];

    pub(crate) fn name(self) -> &'static str {
        match self {
            Foxglove::RawImage => "foxglove.RawImage",
            Foxglove::CompressedImage => "foxglove.CompressedImage",
            Foxglove::LaserScan => "foxglove.LaserScan",
            Foxglove::PoseInFrame => "foxglove.PoseInFrame",
            Foxglove::FrameTransform => "foxglove.FrameTransform",
            Foxglove::SceneUpdate => "foxglove.SceneUpdate",
            Foxglove::Log => "foxglove.Log",
        }
    }

    /// The Foxglove schema a channel's schema name is, if any.
    pub(crate) fn named(name: &str) -> Option<Foxglove> {
        Foxglove::ALL.into_iter().find(|f| f.name() == name)
    }

    pub(crate) fn schema(self) -> Value {
        let (about, body) = match self {
            Foxglove::RawImage => (
                "a raw image",
                object(
                    &[
                        ("timestamp", time()),
                        ("frame_id", frame_id()),
                        ("width", unsigned(32, "pixels per row")),
                        ("height", unsigned(32, "rows")),
                        ("encoding", string("how data holds the pixels: rgb8")),
                        ("step", unsigned(32, "bytes per row")),
                        ("data", base64("the pixels, row after row")),
                    ],
                    &[(
                        "mecha10",
                        mecha10(object(&[("timestamp_ns", unsigned(64, CAPTURE_TIME))], &[])),
                    )],
                ),
            ),
            Foxglove::CompressedImage => (
                "a compressed image",
                object(
                    &[
                        ("timestamp", time()),
                        ("frame_id", frame_id()),
                        ("data", base64("the image file")),
                        ("format", string("the file's format: jpeg or png")),
                    ],
                    &[(
                        "mecha10",
                        mecha10(object(
                            &[
                                ("timestamp_ns", unsigned(64, CAPTURE_TIME)),
                                ("width", unsigned(32, "pixels per row")),
                                ("height", unsigned(32, "rows")),
                            ],
                            &[],
                        )),
                    )],
                ),
            ),
            Foxglove::LaserScan => (
                "a single scan from a planar laser range-finder",
                object(
                    &[
                        ("timestamp", time()),
                        ("frame_id", frame_id()),
                        ("pose", pose("the scan's origin in frame_id")),
                        ("start_angle", number("bearing of the first range, rad")),
                        ("end_angle", number("bearing of the last range, rad")),
                        ("ranges", array(json!({"type": "number"}), "m")),
                        (
                            "intensities",
                            array(json!({"type": "number"}), "one per range, or none"),
                        ),
                    ],
                    &[("mecha10", mecha10(laser_scan()))],
                ),
            ),
            Foxglove::PoseInFrame => (
                "a timestamped pose in a named frame",
                object(
                    &[
                        ("timestamp", time()),
                        ("frame_id", frame_id()),
                        ("pose", pose("the pose in frame_id")),
                    ],
                    &[("mecha10", mecha10(odometry()))],
                ),
            ),
            Foxglove::FrameTransform => (
                "the transform from a parent frame to a child frame",
                object(
                    &[
                        ("timestamp", time()),
                        ("parent_frame_id", string("the parent frame")),
                        ("child_frame_id", string("the child frame")),
                        (
                            "translation",
                            vector3("the child's origin in the parent, m"),
                        ),
                        (
                            "rotation",
                            quaternion("the child's orientation in the parent"),
                        ),
                    ],
                    &[],
                ),
            ),
            Foxglove::SceneUpdate => (
                "an update to the entities of a 3D scene",
                object(
                    &[
                        ("deletions", array(scene_deletion(), "entities to delete")),
                        (
                            "entities",
                            array(scene_entity(), "entities to add or replace"),
                        ),
                    ],
                    &[("mecha10", mecha10(arena()))],
                ),
            ),
            Foxglove::Log => (
                "a log message",
                object(
                    &[
                        ("timestamp", time()),
                        (
                            "level",
                            unsigned(8, "0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal"),
                        ),
                        ("message", string("the message")),
                        ("name", string("the node that logged it")),
                        ("file", string("the source file, when known (empty here)")),
                        ("line", unsigned(32, "the source line, when known (0 here)")),
                    ],
                    &[("mecha10", mecha10(log_line()))],
                ),
            ),
        };
        root(self.name(), about, body)
    }
}

const CAPTURE_TIME: &str = "the frame's capture time, ns on its publisher's clock";

/// The member that keeps what Foxglove's shape has no place for.
fn mecha10(mut schema: Value) -> Value {
    schema["description"] = "what mecha10 published, as far as Foxglove's shape has no place for it: `mecha10 replay` publishes it again".into();
    schema
}

fn time() -> Value {
    let mut schema = object(
        &[
            ("sec", unsigned(32, "whole seconds since the UNIX epoch")),
            ("nsec", unsigned(32, "nanoseconds past sec")),
        ],
        &[],
    );
    schema["properties"]["nsec"]["maximum"] = json!(999_999_999);
    schema["description"] = "when mecha10 published the message".into();
    schema
}

/// A length of time: whole seconds and nanoseconds.
fn duration(about: &str) -> Value {
    let mut schema = object(
        &[
            (
                "sec",
                json!({"type": "integer", "description": "whole seconds"}),
            ),
            ("nsec", unsigned(32, "nanoseconds past sec")),
        ],
        &[],
    );
    schema["properties"]["nsec"]["maximum"] = json!(999_999_999);
    schema["description"] = about.into();
    schema
}

fn color() -> Value {
    let channel = |about: &str| {
        let mut schema = number(about);
        schema["minimum"] = json!(0);
        schema["maximum"] = json!(1);
        schema
    };
    let mut schema = object(
        &[
            ("r", channel("red, 0 to 1")),
            ("g", channel("green, 0 to 1")),
            ("b", channel("blue, 0 to 1")),
            ("a", channel("opacity, 0 to 1")),
        ],
        &[],
    );
    schema["description"] = "a colour".into();
    schema
}

fn scene_deletion() -> Value {
    object(
        &[
            ("timestamp", time()),
            (
                "type",
                unsigned(32, "0: the entity of this id; 1: every entity"),
            ),
            ("id", string("the entity to delete")),
        ],
        &[],
    )
}

/// A kind of primitive the recorder never writes: any object.
fn unused_primitive(about: &str) -> Value {
    array(json!({"type": "object", "properties": {}}), about)
}

fn scene_entity() -> Value {
    let key_value = object(
        &[("key", string("the key")), ("value", string("the value"))],
        &[],
    );
    let cube = object(
        &[
            ("pose", pose("the centre and orientation of the box")),
            ("size", vector3("the box's size along its axes, m")),
            ("color", color()),
        ],
        &[],
    );
    let cylinder = object(
        &[
            (
                "pose",
                pose("the centre and orientation; the flat faces are normal to z"),
            ),
            ("size", vector3("the bounding box's size, m")),
            (
                "bottom_scale",
                number("the bottom face's diameter, 0 to 1 of the box"),
            ),
            (
                "top_scale",
                number("the top face's diameter, 0 to 1 of the box"),
            ),
            ("color", color()),
        ],
        &[],
    );
    object(
        &[
            ("timestamp", time()),
            ("frame_id", frame_id()),
            (
                "id",
                string("replaces an earlier entity of the same id on the topic"),
            ),
            ("lifetime", duration("how long it stays; 0 until replaced")),
            (
                "frame_locked",
                boolean("whether it follows frame_id as that frame moves"),
            ),
            ("metadata", array(key_value, "key-value pairs about it")),
            ("arrows", unused_primitive("arrows")),
            ("cubes", array(cube, "boxes")),
            ("spheres", unused_primitive("spheres")),
            ("cylinders", array(cylinder, "cylinders")),
            ("lines", unused_primitive("lines")),
            ("triangles", unused_primitive("triangle lists")),
            ("texts", unused_primitive("texts")),
            ("models", unused_primitive("3D models")),
        ],
        &[],
    )
}

fn frame_id() -> Value {
    string("the frame of reference")
}

fn base64(about: &str) -> Value {
    json!({"type": "string", "contentEncoding": "base64", "description": about})
}

fn vector3(about: &str) -> Value {
    let mut schema = object(
        &[("x", number("m")), ("y", number("m")), ("z", number("m"))],
        &[],
    );
    schema["description"] = about.into();
    schema
}

fn quaternion(about: &str) -> Value {
    let mut schema = object(
        &[
            ("x", number("x")),
            ("y", number("y")),
            ("z", number("z")),
            ("w", number("w")),
        ],
        &[],
    );
    schema["description"] = about.into();
    schema
}

fn pose(about: &str) -> Value {
    let mut schema = object(
        &[
            ("position", vector3("m")),
            ("orientation", quaternion("a unit quaternion")),
        ],
        &[],
    );
    schema["description"] = about.into();
    schema
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shape_names_itself_and_keeps_mecha10_optional() {
        let raw = Foxglove::RawImage.schema();
        assert_eq!(raw["title"], "foxglove.RawImage");
        assert_eq!(raw["properties"]["data"]["contentEncoding"], "base64");
        assert_eq!(
            raw["required"],
            json!([
                "timestamp",
                "frame_id",
                "width",
                "height",
                "encoding",
                "step",
                "data"
            ]),
        );
        assert_eq!(
            raw["properties"]["mecha10"]["required"],
            json!(["timestamp_ns"])
        );
        let scan = Foxglove::LaserScan.schema();
        assert_eq!(
            scan["properties"]["mecha10"]["required"],
            json!([
                "timestamp",
                "angle_min",
                "angle_max",
                "angle_increment",
                "range_min",
                "range_max",
                "ranges"
            ]),
            "a LaserScan's `mecha10` is our LaserScan"
        );
        assert!(Foxglove::FrameTransform.schema()["properties"]
            .get("mecha10")
            .is_none());
        for shape in Foxglove::ALL {
            assert_eq!(Foxglove::named(shape.name()), Some(shape));
        }
        assert_eq!(Foxglove::named("foxglove.Grid"), None);
    }

    #[test]
    fn a_time_is_seconds_and_nanoseconds() {
        let time = &Foxglove::PoseInFrame.schema()["properties"]["timestamp"];
        assert_eq!(time["required"], json!(["sec", "nsec"]));
        assert_eq!(time["properties"]["nsec"]["maximum"], 999_999_999);
        assert_eq!(time["properties"]["sec"]["maximum"], u32::MAX);
    }
}
