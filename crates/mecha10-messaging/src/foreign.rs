//! Messages from zenoh programs that are not Mecha10 (a Python script, the zenoh tools, a
//! bridge): a sample on a topic's public key (`mecha10/<topic>`) without the Mecha10 header.
//!
//! Such a sample becomes an [`Envelope`] like any other:
//! - **encoding**: JSON when the sample's zenoh encoding says so (`application/json`,
//!   `text/json`) or its payload parses as JSON, raw bytes otherwise;
//! - **publisher**: `zenoh:<zenoh id of the source>` when the sample names its source, else
//!   [`FOREIGN_PUBLISHER`] (`zenoh:foreign`): never a node's name, which has no `:`;
//! - **timestamp_ns**: the sample's zenoh timestamp, else the time it reached the gateway;
//! - **seq**: the source's own sequence number when the sample carries one, else counted by
//!   the gateway per topic and publisher from 0, so that a gap a subscriber sees is still a
//!   message lost after the gateway.

use std::collections::HashMap;
use std::sync::Arc;

use crate::envelope::{Encoding, Envelope, Payload};
use crate::topic::TopicPath;

/// The publisher name of a foreign message whose source is not known.
pub(crate) const FOREIGN_PUBLISHER: &str = "zenoh:foreign";

/// What a foreign sample says about itself, beside its topic and payload.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct ForeignMeta {
    /// The sample's zenoh encoding as text (`application/json`, `zenoh/bytes`, ...).
    pub(crate) encoding: String,
    /// Its zenoh timestamp, in nanoseconds since the UNIX epoch.
    pub(crate) timestamp_ns: Option<u64>,
    /// Its source: the zenoh id of the session that published it and that session's
    /// sequence number of the sample.
    pub(crate) source: Option<(String, u64)>,
}

/// Turns foreign samples into envelopes, numbering those that do not number themselves.
#[derive(Debug, Default)]
pub(crate) struct ForeignDecoder {
    next_seq: HashMap<(TopicPath, Arc<str>), u64>,
}

impl ForeignDecoder {
    /// The envelope of a sample on `topic` that arrived at `arrival_ns` (wall clock).
    pub(crate) fn envelope(
        &mut self,
        topic: TopicPath,
        payload: Payload,
        meta: &ForeignMeta,
        arrival_ns: u64,
    ) -> Envelope {
        let publisher: Arc<str> = match &meta.source {
            Some((zid, _)) => Arc::from(format!("zenoh:{zid}")),
            None => Arc::from(FOREIGN_PUBLISHER),
        };
        let seq = match meta.source {
            Some((_, sn)) => sn,
            None => {
                let next = self
                    .next_seq
                    .entry((topic.clone(), publisher.clone()))
                    .or_insert(0);
                let seq = *next;
                *next += 1;
                seq
            }
        };
        let encoding = if says_json(&meta.encoding) || parses_as_json(&payload) {
            Encoding::Json
        } else {
            Encoding::Raw
        };
        Envelope {
            topic,
            publisher,
            timestamp_ns: meta.timestamp_ns.unwrap_or(arrival_ns),
            seq,
            encoding,
            payload,
        }
    }
}

/// Whether a zenoh encoding (`application/json;some-schema`) is JSON.
fn says_json(encoding: &str) -> bool {
    let mime = encoding.split(';').next().unwrap_or_default().trim();
    mime.eq_ignore_ascii_case("application/json") || mime.eq_ignore_ascii_case("text/json")
}

fn parses_as_json(payload: &Payload) -> bool {
    serde_json::from_slice::<serde::de::IgnoredAny>(&payload.bytes()).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topic() -> TopicPath {
        TopicPath::new("/chatter").unwrap()
    }

    fn meta(encoding: &str) -> ForeignMeta {
        ForeignMeta {
            encoding: encoding.to_owned(),
            ..ForeignMeta::default()
        }
    }

    #[test]
    fn json_by_its_encoding_even_when_it_does_not_parse() {
        let mut d = ForeignDecoder::default();
        for encoding in [
            "application/json",
            "text/json",
            "application/json;my.Schema",
        ] {
            let e = d.envelope(topic(), Payload::from(&b"{oops"[..]), &meta(encoding), 5);
            assert_eq!(e.encoding, Encoding::Json, "{encoding}");
        }
    }

    #[test]
    fn json_when_it_parses_whatever_the_encoding() {
        let mut d = ForeignDecoder::default();
        let e = d.envelope(
            topic(),
            Payload::from(&br#"{"message": "hi", "count": 1}"#[..]),
            &meta("zenoh/bytes"),
            5,
        );
        assert_eq!(e.encoding, Encoding::Json);
        assert_eq!(e.decode::<serde_json::Value>().unwrap()["message"], "hi");
    }

    #[test]
    fn raw_otherwise() {
        let mut d = ForeignDecoder::default();
        for payload in [&b"\x00\x01\xff"[..], b"hello", b"", b"{\"a\":"] {
            let e = d.envelope(topic(), Payload::from(payload), &meta("zenoh/bytes"), 5);
            assert_eq!(e.encoding, Encoding::Raw, "{payload:?}");
            assert_eq!(&*e.payload.bytes(), payload);
        }
        let e = d.envelope(
            topic(),
            Payload::from(&b"\x89PNG"[..]),
            &meta("image/png"),
            5,
        );
        assert_eq!(e.encoding, Encoding::Raw);
    }

    #[test]
    fn an_anonymous_source_is_foreign_numbered_from_0_per_topic_and_timed_on_arrival() {
        let mut d = ForeignDecoder::default();
        let other = TopicPath::new("/other").unwrap();
        let m = meta("zenoh/bytes");
        let seqs: Vec<u64> = [topic(), topic(), other.clone(), topic(), other]
            .into_iter()
            .map(|t| d.envelope(t, Payload::from(&b"1"[..]), &m, 77).seq)
            .collect();
        assert_eq!(seqs, [0, 1, 0, 2, 1]);
        let e = d.envelope(topic(), Payload::from(&b"1"[..]), &m, 77);
        assert_eq!(&*e.publisher, "zenoh:foreign");
        assert_eq!(e.timestamp_ns, 77);
    }

    #[test]
    fn a_named_source_gives_its_id_sequence_number_and_timestamp() {
        let mut d = ForeignDecoder::default();
        let m = ForeignMeta {
            encoding: "zenoh/bytes".into(),
            timestamp_ns: Some(1_700_000_000_000_000_000),
            source: Some(("a1b2c3".into(), 41)),
        };
        let e = d.envelope(topic(), Payload::from(&b"1"[..]), &m, 77);
        assert_eq!(&*e.publisher, "zenoh:a1b2c3");
        assert_eq!(e.seq, 41);
        assert_eq!(e.timestamp_ns, 1_700_000_000_000_000_000);
    }
}
