//! Writing a recording: envelopes into an MCAP file laid out as `format` says, with the
//! counts `mecha10 record` prints when it stops.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::Context as _;

use super::format::{ChannelKey, PROFILE};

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
    channels: HashMap<ChannelKey, u16>,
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

    /// Writes one message: `seq` is the publisher's, `timestamp_ns` its publish time.
    pub(crate) fn write(
        &mut self,
        key: &ChannelKey,
        seq: u64,
        timestamp_ns: u64,
        payload: &[u8],
    ) -> anyhow::Result<()> {
        let channel_id = match self.channels.get(key) {
            Some(id) => *id,
            None => {
                let record = key.encode();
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
                self.channels.insert(key.clone(), id);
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
            payload,
        )?;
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
        Ok(())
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
