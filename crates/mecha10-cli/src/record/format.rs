//! The layout of a recording: what `mecha10 record` writes into an MCAP file and what
//! `mecha10 replay` and `record info` read back (docs/VISUALIZE.md, "What a recording holds").
//!
//! - The header's profile is [`PROFILE`].
//! - One channel per topic, publisher and [`Shape`] (a topic with one publisher, the usual
//!   case, is one channel), carrying the publisher's name and the bus encoding in its
//!   metadata ([`ChannelKey`]).
//! - JSON messages (message encoding `json`) under a `jsonschema` schema: Foxglove's for
//!   camera frames, `/scan` and `/odom` (with a `/tf` channel beside `/odom`, marked
//!   [`DERIVED_KEY`]), our type's where we know the topic's type (`mecha10.Odometry`, ...),
//!   else one named after the topic that takes any JSON (`mecha10.topic/my/topic`).
//! - Payloads that are not JSON: message encoding [`RAW_ENCODING`], no schema.
//! - Each message's log time and publish time are the envelope's publish time (ns since the
//!   UNIX epoch); its sequence is the envelope's `seq`, modulo 2^32.
//!
//! A channel's schema name says how its payloads come back ([`Recorded`]), so files from
//! before the Foxglove shapes (`mecha10.*` schemas, camera frames as `mecha10.raw`) replay
//! as they always did.

use std::collections::BTreeMap;

use mecha10_messaging::Encoding;

use super::foxglove::Foxglove;
use super::schema;
use super::shape::{Shape, Unwrap};

/// The MCAP header's profile of our recordings.
pub(crate) const PROFILE: &str = "mecha10";
/// The message encoding of a channel of payloads that are not JSON: their bytes as published.
pub(crate) const RAW_ENCODING: &str = "mecha10.raw";
/// The topic of the transforms written beside `/odom`.
const TRANSFORM_TOPIC: &str = "/tf";
/// The channel metadata key with the publishing node's name.
const PUBLISHER_KEY: &str = "mecha10.publisher";
/// The channel metadata key with the bus encoding (`json` or `raw`).
const ENCODING_KEY: &str = "mecha10.encoding";
/// The channel metadata key of a channel written beside another topic, whose name it holds:
/// nothing on the bus was published on it, so nothing is replayed from it.
const DERIVED_KEY: &str = "mecha10.derived_from";

/// What makes a channel, with its [`Shape`]: the topic, who published on it, and how.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct ChannelKey {
    pub(crate) topic: String,
    pub(crate) publisher: String,
    pub(crate) encoding: Encoding,
}

/// A channel as MCAP records it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ChannelRecord {
    pub(crate) topic: String,
    pub(crate) message_encoding: String,
    pub(crate) metadata: BTreeMap<String, String>,
    /// The schema's name, encoding and data; none for raw channels.
    pub(crate) schema: Option<SchemaRecord>,
}

/// A channel's schema as MCAP records it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct SchemaRecord {
    pub(crate) name: String,
    pub(crate) encoding: String,
    pub(crate) data: Vec<u8>,
}

/// What a channel of a file is to `mecha10 replay`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Recorded {
    /// Messages to publish on `key.topic`, their payloads got back by `unwrap`.
    Replay { key: ChannelKey, unwrap: Unwrap },
    /// Written beside another topic (`/tf` beside `/odom`): nothing to publish.
    Derived,
}

/// Why a channel is not one of ours.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ForeignChannel(pub(crate) String);

impl std::fmt::Display for ForeignChannel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

fn encoding_name(encoding: Encoding) -> &'static str {
    match encoding {
        Encoding::Json => "json",
        _ => "raw",
    }
}

impl ChannelKey {
    /// The channel to write for this key's messages of `shape`.
    pub(crate) fn encode(&self, shape: Shape) -> ChannelRecord {
        let mut metadata = BTreeMap::from([
            (PUBLISHER_KEY.to_owned(), self.publisher.clone()),
            (
                ENCODING_KEY.to_owned(),
                encoding_name(self.encoding).to_owned(),
            ),
        ]);
        let mut topic = self.topic.clone();
        let schema = match shape {
            Shape::Foxglove(Foxglove::FrameTransform) => {
                metadata.insert(DERIVED_KEY.to_owned(), std::mem::take(&mut topic));
                topic = TRANSFORM_TOPIC.to_owned();
                Some((
                    Foxglove::FrameTransform.name().to_owned(),
                    Foxglove::FrameTransform.schema(),
                ))
            }
            Shape::Foxglove(fox) => Some((fox.name().to_owned(), fox.schema())),
            Shape::Own(ty) => Some((ty.schema_name(), ty.schema().clone())),
            Shape::AnyJson { object } => {
                let name = format!("mecha10.topic{}", self.topic);
                let schema = schema::any_json(&name, &self.topic, object);
                Some((name, schema))
            }
            Shape::Bytes => None,
        };
        let message_encoding = match shape {
            Shape::Bytes => RAW_ENCODING,
            _ => "json",
        };
        ChannelRecord {
            topic,
            message_encoding: message_encoding.to_owned(),
            metadata,
            schema: schema.map(|(name, data)| SchemaRecord {
                name,
                encoding: "jsonschema".to_owned(),
                data: data.to_string().into_bytes(),
            }),
        }
    }

    /// What a channel of a file is: ours (this format or the one before it) to replay, one
    /// written beside another, or not ours.
    pub(crate) fn decode(channel: &ChannelRecord) -> Result<Recorded, ForeignChannel> {
        if channel.metadata.contains_key(DERIVED_KEY) {
            return Ok(Recorded::Derived);
        }
        let foreign = |why: String| Err(ForeignChannel(format!("channel {} {why}", channel.topic)));
        let by_message = match channel.message_encoding.as_str() {
            "json" => Encoding::Json,
            RAW_ENCODING => Encoding::Raw,
            other => {
                return foreign(format!(
                    "has message encoding `{other}`, which mecha10 cannot publish"
                ))
            }
        };
        // The bus encoding: a camera frame is raw on the bus and JSON in the file.
        let encoding = match channel.metadata.get(ENCODING_KEY).map(String::as_str) {
            Some("json") => Encoding::Json,
            Some("raw") => Encoding::Raw,
            None => by_message,
            Some(other) => return foreign(format!("has the unknown bus encoding `{other}`")),
        };
        let schema_name = channel.schema.as_ref().map(|s| s.name.as_str());
        let unwrap = match schema_name.map(|name| (name, Foxglove::named(name))) {
            Some((_, Some(Foxglove::RawImage))) => Unwrap::RawImage,
            Some((_, Some(Foxglove::CompressedImage))) => Unwrap::CompressedImage,
            Some((
                _,
                Some(
                    Foxglove::LaserScan
                    | Foxglove::PoseInFrame
                    | Foxglove::SceneUpdate
                    | Foxglove::Log,
                ),
            )) => Unwrap::Embedded,
            Some((name, _)) if name.starts_with("foxglove.") => {
                return foreign(format!(
                    "has the schema {name}, which mecha10 does not replay"
                ))
            }
            _ => Unwrap::Verbatim,
        };
        let publisher = channel
            .metadata
            .get(PUBLISHER_KEY)
            .cloned()
            .unwrap_or_else(|| "mecha10-replay".to_owned());
        Ok(Recorded::Replay {
            key: ChannelKey {
                topic: channel.topic.clone(),
                publisher,
                encoding,
            },
            unwrap,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_core::messages::topics;

    fn key(topic: &str, encoding: Encoding) -> ChannelKey {
        ChannelKey {
            topic: topic.to_owned(),
            publisher: "speaker".to_owned(),
            encoding,
        }
    }

    fn replay(key: ChannelKey, unwrap: Unwrap) -> Result<Recorded, ForeignChannel> {
        Ok(Recorded::Replay { key, unwrap })
    }

    #[test]
    fn a_channel_of_our_type_names_its_schema_after_the_type_and_round_trips() {
        let ty = schema::own_type(topics::CHATTER).unwrap();
        let record = key("/chatter", Encoding::Json).encode(Shape::Own(ty));
        assert_eq!(record.message_encoding, "json");
        assert_eq!(
            record.metadata,
            BTreeMap::from([
                ("mecha10.encoding".to_owned(), "json".to_owned()),
                ("mecha10.publisher".to_owned(), "speaker".to_owned()),
            ])
        );
        let schema = record.schema.clone().unwrap();
        assert_eq!(schema.name, "mecha10.Chatter");
        assert_eq!(schema.encoding, "jsonschema");
        let data: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(&data, ty.schema());
        assert_eq!(
            ChannelKey::decode(&record),
            replay(key("/chatter", Encoding::Json), Unwrap::Verbatim)
        );
    }

    #[test]
    fn a_camera_channel_is_json_in_the_file_and_raw_on_the_bus() {
        for (fox, unwrap) in [
            (Foxglove::RawImage, Unwrap::RawImage),
            (Foxglove::CompressedImage, Unwrap::CompressedImage),
        ] {
            let record = key("/camera/rgb", Encoding::Raw).encode(Shape::Foxglove(fox));
            assert_eq!(record.message_encoding, "json");
            assert_eq!(record.metadata["mecha10.encoding"], "raw");
            assert_eq!(record.schema.as_ref().unwrap().name, fox.name());
            assert_eq!(
                ChannelKey::decode(&record),
                replay(key("/camera/rgb", Encoding::Raw), unwrap)
            );
        }
    }

    #[test]
    fn scan_and_odom_give_back_their_embedded_payload() {
        for (topic, fox) in [
            ("/scan", Foxglove::LaserScan),
            ("/odom", Foxglove::PoseInFrame),
        ] {
            let record = key(topic, Encoding::Json).encode(Shape::Foxglove(fox));
            assert_eq!(record.topic, topic);
            assert_eq!(
                ChannelKey::decode(&record),
                replay(key(topic, Encoding::Json), Unwrap::Embedded)
            );
        }
    }

    #[test]
    fn the_transform_beside_odom_is_on_tf_and_never_replayed() {
        let record = key("/odom", Encoding::Json).encode(Shape::Foxglove(Foxglove::FrameTransform));
        assert_eq!(record.topic, "/tf");
        assert_eq!(record.metadata["mecha10.derived_from"], "/odom");
        assert_eq!(
            record.schema.as_ref().unwrap().name,
            "foxglove.FrameTransform"
        );
        assert_eq!(ChannelKey::decode(&record), Ok(Recorded::Derived));
    }

    #[test]
    fn an_unknown_topic_names_its_schema_after_itself() {
        let record = key("/test/burst", Encoding::Json).encode(Shape::AnyJson { object: true });
        assert_eq!(record.schema.unwrap().name, "mecha10.topic/test/burst");
    }

    #[test]
    fn bytes_have_no_schema_and_keep_their_bus_encoding() {
        let record = key("/blob", Encoding::Raw).encode(Shape::Bytes);
        assert_eq!(record.message_encoding, "mecha10.raw");
        assert_eq!(record.schema, None);
        assert_eq!(
            ChannelKey::decode(&record),
            replay(key("/blob", Encoding::Raw), Unwrap::Verbatim)
        );
        // JSON that was not JSON after all is published as JSON again.
        let record = key("/chatter", Encoding::Json).encode(Shape::Bytes);
        assert_eq!(
            ChannelKey::decode(&record),
            replay(key("/chatter", Encoding::Json), Unwrap::Verbatim)
        );
    }

    /// The channels of the format before the Foxglove shapes, as its writer made them.
    #[test]
    fn recordings_from_before_the_foxglove_shapes_replay_as_they_did() {
        let metadata = |encoding: &str| {
            BTreeMap::from([
                ("mecha10.encoding".to_owned(), encoding.to_owned()),
                (
                    "mecha10.publisher".to_owned(),
                    "simulation-bridge".to_owned(),
                ),
            ])
        };
        let camera = ChannelRecord {
            topic: "/camera/rgb".into(),
            message_encoding: "mecha10.raw".into(),
            metadata: metadata("raw"),
            schema: None,
        };
        let odom = ChannelRecord {
            topic: "/odom".into(),
            message_encoding: "json".into(),
            metadata: metadata("json"),
            schema: Some(SchemaRecord {
                name: "mecha10.Odometry".into(),
                encoding: "jsonschema".into(),
                data: br#"{"$schema":"https://json-schema.org/draft/2020-12/schema","description":"a message on /odom","title":"mecha10.Odometry"}"#.to_vec(),
            }),
        };
        let from = |topic: &str, encoding| ChannelKey {
            topic: topic.to_owned(),
            publisher: "simulation-bridge".to_owned(),
            encoding,
        };
        assert_eq!(
            ChannelKey::decode(&camera),
            replay(from("/camera/rgb", Encoding::Raw), Unwrap::Verbatim)
        );
        assert_eq!(
            ChannelKey::decode(&odom),
            replay(from("/odom", Encoding::Json), Unwrap::Verbatim)
        );
    }

    #[test]
    fn a_foreign_encoding_or_foxglove_schema_is_refused_by_name() {
        let mut record = key("/points", Encoding::Json).encode(Shape::AnyJson { object: true });
        record.message_encoding = "cdr".to_owned();
        record.metadata.clear();
        assert_eq!(
            ChannelKey::decode(&record),
            Err(ForeignChannel(
                "channel /points has message encoding `cdr`, which mecha10 cannot publish".into()
            ))
        );
        let mut record = key("/map", Encoding::Json).encode(Shape::AnyJson { object: true });
        record.schema.as_mut().unwrap().name = "foxglove.Grid".into();
        assert_eq!(
            ChannelKey::decode(&record),
            Err(ForeignChannel(
                "channel /map has the schema foxglove.Grid, which mecha10 does not replay".into()
            ))
        );
    }
}
