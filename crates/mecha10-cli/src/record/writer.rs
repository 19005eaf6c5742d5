//! Writing a recording: envelopes into an MCAP file laid out as `format` says, each in the
//! shape `shape` gives it, with the counts `mecha10 record` prints when it stops.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::Context as _;

use super::format::{ChannelKey, PROFILE};
use super::shape::{self, Shape};

/// What one topic's recording holds.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TopicCounts {
    pub(crate) messages: u64,
    pub(crate) bytes: u64,
    /// Messages the recorder missed: gaps in a publisher's sequence numbers.
    pub(crate) drops: u64,
}

/// An MCAP file being written.
pub(crate) struct RecordingWriter {
    writer: mcap::Writer<BufWriter<File>>,
    /// The channel of each key's messages of each shape (a key has one shape or two).
    channels: HashMap<ChannelKey, Vec<(Shape, u16)>>,
    /// The last sequence number seen from each (topic, publisher).
    last_seq: HashMap<(String, String), u64>,
    counts: BTreeMap<String, TopicCounts>,
}

impl RecordingWriter {
    /// Creates `path` (replacing it). `compression`: none, or zstd.
    pub(crate) fn create(
        path: &Path,
        compression: Option<mcap::Compression>,
    ) -> anyhow::Result<Self> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let writer = mcap::WriteOptions::new()
            .profile(PROFILE)
            .compression(compression)
            // Chunks are built in memory and written whole: a recorder killed mid-chunk
            // leaves the file's earlier chunks intact, and nothing half-written but the tail.
            .disable_seeking(true)
            .create(BufWriter::new(file))
            .with_context(|| format!("cannot start the recording {}", path.display()))?;
        Ok(Self {
            writer,
            channels: HashMap::new(),
            last_seq: HashMap::new(),
            counts: BTreeMap::new(),
        })
    }

    /// Writes one message: `seq` is the publisher's, `timestamp_ns` its publish time. The
    /// first message that gets a lesser shape than its topic's usual one (a `/odom` message
    /// that does not fit `Odometry`, ...) gives a warning that says why.
    pub(crate) fn write(
        &mut self,
        key: &ChannelKey,
        seq: u64,
        timestamp_ns: u64,
        payload: &[u8],
    ) -> anyhow::Result<Option<String>> {
        let encoded = shape::encode(&key.topic, key.encoding, timestamp_ns, payload);
        let mut warning = None;
        for message in &encoded.messages {
            let known = self
                .channels
                .get(key)
                .and_then(|c| c.iter().find(|(shape, _)| *shape == message.shape));
            let channel_id = match known {
                Some((_, id)) => *id,
                None => {
                    let record = key.encode(message.shape);
                    let schema_id = match &record.schema {
                        Some(s) => self.writer.add_schema(&s.name, &s.encoding, &s.data)?,
                        None => 0,
                    };
                    let id = self.writer.add_channel(
                        schema_id,
                        &record.topic,
                        &record.message_encoding,
                        &record.metadata,
                    )?;
                    if let Some(note) = &encoded.note {
                        warning = Some(format!(
                            "{} from `{}`: a message {note}; such messages are recorded as published, under {}",
                            key.topic,
                            key.publisher,
                            record.schema.as_ref().map_or("no schema", |s| s.name.as_str())
                        ));
                    }
                    self.channels
                        .entry(key.clone())
                        .or_default()
                        .push((message.shape, id));
                    id
                }
            };
            self.writer.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id,
                    // MCAP's sequence is 32 bits; the envelope's wraps into it.
                    sequence: seq as u32,
                    log_time: timestamp_ns,
                    publish_time: timestamp_ns,
                },
                &message.data,
            )?;
        }
        let counts = self.counts.entry(key.topic.clone()).or_default();
        counts.messages += 1;
        counts.bytes += payload.len() as u64;
        let last = self
            .last_seq
            .insert((key.topic.clone(), key.publisher.clone()), seq);
        // A sequence that goes back is a restarted publisher, not a drop.
        if let Some(last) = last.filter(|last| seq > *last) {
            counts.drops += seq - last - 1;
        }
        Ok(warning)
    }

    /// Ends the current chunk and writes it to the file.
    pub(crate) fn flush(&mut self) -> anyhow::Result<()> {
        self.writer.flush().context("cannot write the recording")
    }

    /// Writes the summary and closes the file; the counts per topic.
    pub(crate) fn finish(mut self) -> anyhow::Result<BTreeMap<String, TopicCounts>> {
        self.writer
            .finish()
            .context("cannot finish the recording")?;
        Ok(self.counts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_messaging::Encoding;

    #[test]
    fn a_misfit_is_reported_once_per_channel() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer = RecordingWriter::create(&dir.path().join("r.mcap"), None).unwrap();
        let key = ChannelKey {
            topic: "/odom".into(),
            publisher: "mine".into(),
            encoding: Encoding::Json,
        };
        assert_eq!(
            writer.write(&key, 0, 0, br#"{"x":1}"#).unwrap().as_deref(),
            Some("/odom from `mine`: a message does not fit mecha10.Odometry: at $: the member `timestamp` is missing; such messages are recorded as published, under mecha10.topic/odom")
        );
        assert_eq!(writer.write(&key, 1, 0, br#"{"x":2}"#).unwrap(), None);
        let odom = br#"{"timestamp":1,"x":0,"y":0,"theta":0,"linear_vel":0,"angular_vel":0}"#;
        assert_eq!(writer.write(&key, 2, 0, odom).unwrap(), None);
        assert_eq!(writer.finish().unwrap()["/odom"].messages, 3);
    }

    #[test]
    fn gaps_in_a_publishers_sequence_are_counted_as_drops() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer = RecordingWriter::create(&dir.path().join("r.mcap"), None).unwrap();
        let key = |publisher: &str| ChannelKey {
            topic: "/odom".into(),
            publisher: publisher.into(),
            encoding: Encoding::Json,
        };
        for (publisher, seq) in [("a", 0), ("a", 1), ("a", 4), ("b", 7), ("a", 0), ("a", 2)] {
            writer.write(&key(publisher), seq, 0, b"{}").unwrap();
        }
        assert_eq!(
            writer.finish().unwrap()["/odom"],
            TopicCounts {
                messages: 6,
                bytes: 12,
                drops: 3
            }
        );
    }
}
