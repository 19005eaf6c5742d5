//! The layout of a recording: what `mecha10 record` writes into an MCAP file and what
//! `mecha10 replay` and `record info` read back (docs/VISUALIZE.md, "What a recording holds").
//!
//! - The header's profile is [`PROFILE`].
//! - One channel per topic and publisher (a topic with one publisher, the usual case, is one
//!   channel), carrying the publisher's name and the bus encoding in its metadata
//!   ([`ChannelKey`]).
//! - JSON messages: message encoding `json`, a `jsonschema` schema named after the topic's
//!   message type where it is known ([`message_type`]), else after the topic.
//! - Raw messages (camera frames): message encoding [`RAW_ENCODING`], no schema.
//! - Each message's log time and publish time are the envelope's publish time (ns since the
//!   UNIX epoch); its sequence is the envelope's `seq`, modulo 2^32.

use std::collections::BTreeMap;

use mecha10_core::messages::topics;
use mecha10_messaging::Encoding;

/// The MCAP header's profile of our recordings.
pub(crate) const PROFILE: &str = "mecha10";
/// The message encoding of a raw (non-JSON) channel: the bus payload's bytes as published.
pub(crate) const RAW_ENCODING: &str = "mecha10.raw";
/// The channel metadata key with the publishing node's name.
const PUBLISHER_KEY: &str = "mecha10.publisher";
/// The channel metadata key with the bus encoding (`json` or `raw`).
const ENCODING_KEY: &str = "mecha10.encoding";

/// What makes a channel: the topic, who published on it, and how.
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

/// The message type of a framework topic, where we know it.
pub(crate) fn message_type(topic: &str) -> Option<&'static str> {
    Some(match topic {
        topics::CMD_VEL => "Twist",
        topics::ODOM => "Odometry",
        topics::OBSTACLE => "ObstacleDistance",
        topics::SCAN => "LaserScan",
        topics::IMU => "Imu",
        topics::CHATTER => "Chatter",
        topics::TELEOP_CMD => "TeleopCommand",
        topics::TELEOP_ESTOP => "EStop",
        topics::TELEOP_STATUS => "TeleopStatus",
        topics::MOTOR_STATUS => "MotorStatus",
        topics::BEHAVIOR_STATUS => "BehaviorStatus",
        _ => return None,
    })
}

impl ChannelKey {
    /// The channel to write for this key.
    pub(crate) fn encode(&self) -> ChannelRecord {
        let metadata = BTreeMap::from([
            (PUBLISHER_KEY.to_owned(), self.publisher.clone()),
            (
                ENCODING_KEY.to_owned(),
                encoding_name(self.encoding).to_owned(),
            ),
        ]);
        let (message_encoding, schema) = match self.encoding {
            Encoding::Json => {
                let name = match message_type(&self.topic) {
                    Some(ty) => format!("mecha10.{ty}"),
                    None => format!("mecha10.topic{}", self.topic),
                };
                // Minimal and honest: any JSON value. The message types' own schemas (and
                // Foxglove's well-known ones) are for a later step.
                let data = serde_json::json!({
                    "$schema": "https://json-schema.org/draft/2020-12/schema",
                    "title": name,
                    "description": format!("a message on {}", self.topic),
                });
                (
                    "json",
                    Some(SchemaRecord {
                        name,
                        encoding: "jsonschema".to_owned(),
                        data: data.to_string().into_bytes(),
                    }),
                )
            }
            _ => (RAW_ENCODING, None),
        };
        ChannelRecord {
            topic: self.topic.clone(),
            message_encoding: message_encoding.to_owned(),
            metadata,
            schema,
        }
    }

    /// The key of a channel we wrote.
    pub(crate) fn decode(channel: &ChannelRecord) -> Result<ChannelKey, ForeignChannel> {
        let encoding = match (
            channel.message_encoding.as_str(),
            channel.metadata.get(ENCODING_KEY).map(String::as_str),
        ) {
            ("json", Some("json") | None) => Encoding::Json,
            (RAW_ENCODING, Some("raw") | None) => Encoding::Raw,
            (other, _) => {
                return Err(ForeignChannel(format!(
                    "channel {} has message encoding `{other}`, which mecha10 cannot publish",
                    channel.topic
                )))
            }
        };
        let publisher = channel
            .metadata
            .get(PUBLISHER_KEY)
            .cloned()
            .unwrap_or_else(|| "mecha10-replay".to_owned());
        Ok(ChannelKey {
            topic: channel.topic.clone(),
            publisher,
            encoding,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(topic: &str, encoding: Encoding) -> ChannelKey {
        ChannelKey {
            topic: topic.to_owned(),
            publisher: "speaker".to_owned(),
            encoding,
        }
    }

    #[test]
    fn a_json_channel_round_trips_with_its_exact_bytes() {
        let record = key("/chatter", Encoding::Json).encode();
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
        assert_eq!(
            String::from_utf8(schema.data).unwrap(),
            r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","description":"a message on /chatter","title":"mecha10.Chatter"}"#
        );
        assert_eq!(
            ChannelKey::decode(&record),
            Ok(key("/chatter", Encoding::Json))
        );
        assert_eq!(
            ChannelKey::decode(&record).unwrap().encode(),
            record,
            "re-encoding gives the same channel"
        );
    }

    #[test]
    fn a_raw_channel_has_no_schema_and_round_trips() {
        let record = key("/camera/rgb", Encoding::Raw).encode();
        assert_eq!(record.message_encoding, "mecha10.raw");
        assert_eq!(record.schema, None);
        assert_eq!(record.metadata["mecha10.encoding"], "raw");
        assert_eq!(
            ChannelKey::decode(&record),
            Ok(key("/camera/rgb", Encoding::Raw))
        );
    }

    #[test]
    fn an_unknown_topic_names_its_schema_after_itself() {
        let record = key("/test/burst", Encoding::Json).encode();
        assert_eq!(record.schema.unwrap().name, "mecha10.topic/test/burst");
    }

    #[test]
    fn a_foreign_encoding_is_refused_by_name() {
        let mut record = key("/points", Encoding::Json).encode();
        record.message_encoding = "cdr".to_owned();
        record.metadata.clear();
        assert_eq!(
            ChannelKey::decode(&record),
            Err(ForeignChannel(
                "channel /points has message encoding `cdr`, which mecha10 cannot publish".into()
            ))
        );
    }
}
