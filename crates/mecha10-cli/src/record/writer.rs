//! Writing a recording: envelopes into MCAP files laid out as `format` says, each in the
//! shape `shape` gives it, with the counts `mecha10 record` prints when it stops. A
//! recording split by size or duration is a row of files, each complete with its own schemas
//! and channels.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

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

/// When a recording starts its next file: once the current one holds `size` bytes, or
/// messages published `duration` or more after its first. Neither: one file.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub(crate) struct Split {
    pub(crate) size: Option<u64>,
    pub(crate) duration: Option<Duration>,
}

impl Split {
    fn is_on(&self) -> bool {
        self.size.is_some() || self.duration.is_some()
    }
}

/// The `index`th file of a split recording asked for as `output`: `run.mcap` gives
/// `run_000.mcap`, `run_001.mcap`, ... (a name without `.mcap` gets it added).
pub(crate) fn split_file(output: &Path, index: u32) -> PathBuf {
    let name = output
        .file_name()
        .map_or_else(|| "recording".into(), |n| n.to_string_lossy().into_owned());
    let stem = name.strip_suffix(".mcap").unwrap_or(&name);
    output.with_file_name(format!("{stem}_{index:03}.mcap"))
}

/// One file of a recording, as the summary lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct FileCounts {
    pub(crate) path: PathBuf,
    /// Bus messages (a `/tf` made beside an `/odom` is not one).
    pub(crate) messages: u64,
    /// The file's size.
    pub(crate) bytes: u64,
}

/// A finished recording: its files, and what each topic got.
#[derive(Debug)]
pub(crate) struct Finished {
    pub(crate) files: Vec<FileCounts>,
    pub(crate) topics: BTreeMap<String, TopicCounts>,
}

/// A file as the `mcap` writer writes it, counting the bytes that reach it: chunks are
/// handed over whole, compressed, so this is the file's size up to the chunk being built.
struct CountedFile {
    inner: BufWriter<File>,
    written: Arc<AtomicU64>,
}

impl Write for CountedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.written.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

// Never called: the writer is made with `disable_seeking`; `mcap::Writer` asks for `Seek`.
impl Seek for CountedFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

/// The file being written.
struct OpenFile {
    path: PathBuf,
    writer: mcap::Writer<CountedFile>,
    written: Arc<AtomicU64>,
    /// The publish time of its first message.
    first_ns: Option<u64>,
    messages: u64,
}

impl OpenFile {
    fn create(path: &Path, compression: Option<mcap::Compression>) -> anyhow::Result<Self> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let written = Arc::new(AtomicU64::new(0));
        let writer = mcap::WriteOptions::new()
            .profile(PROFILE)
            .compression(compression)
            // Chunks are built in memory and written whole: a recorder killed mid-chunk
            // leaves the file's earlier chunks intact, and nothing half-written but the tail.
            .disable_seeking(true)
            .create(CountedFile {
                inner: BufWriter::new(file),
                written: written.clone(),
            })
            .with_context(|| format!("cannot start the recording {}", path.display()))?;
        Ok(Self {
            path: path.to_owned(),
            writer,
            written,
            first_ns: None,
            messages: 0,
        })
    }

    fn finish(mut self) -> anyhow::Result<FileCounts> {
        self.writer
            .finish()
            .with_context(|| format!("cannot finish the recording {}", self.path.display()))?;
        // Flushed here, not on drop, which would lose the error (a full disk).
        self.writer
            .into_inner()
            .flush()
            .with_context(|| format!("cannot write the recording {}", self.path.display()))?;
        Ok(FileCounts {
            messages: self.messages,
            bytes: self.written.load(Ordering::Relaxed),
            path: self.path,
        })
    }
}

/// A recording being written: one file, or a row of them.
pub(crate) struct RecordingWriter {
    output: PathBuf,
    compression: Option<mcap::Compression>,
    split: Split,
    file: OpenFile,
    finished: Vec<FileCounts>,
    /// What is kept of each key: one lookup per message finds all of it.
    keys: HashMap<ChannelKey, KeyState>,
}

/// What the writer keeps of one channel key (a publisher of a topic, in one encoding).
#[derive(Debug)]
struct KeyState {
    /// Its channels in the file numbered `file` (the count of files finished before it).
    channels: Vec<(Shape, u16)>,
    file: usize,
    /// The shapes it has had a channel of, in any file: a lesser shape's note is given once
    /// per recording.
    shaped: Vec<Shape>,
    /// The last sequence number seen from this publisher of this topic, across files, shared
    /// with the key of its other encoding if it has one (one publisher numbers all it sends);
    /// [`NO_SEQ`] before its first message.
    last_seq: Arc<AtomicU64>,
    counts: TopicCounts,
}

/// [`KeyState::last_seq`] before a first message.
const NO_SEQ: u64 = u64::MAX;

impl KeyState {
    /// The state of a key seen for the first time, sharing the sequence number of the same
    /// publisher's key in another encoding, if `keys` has one.
    fn new(key: &ChannelKey, keys: &HashMap<ChannelKey, KeyState>) -> Self {
        let sibling = keys
            .iter()
            .find(|(k, _)| k.topic == key.topic && k.publisher == key.publisher)
            .map(|(_, state)| state.last_seq.clone());
        KeyState {
            channels: Vec::new(),
            file: 0,
            shaped: Vec::new(),
            last_seq: sibling.unwrap_or_else(|| Arc::new(AtomicU64::new(NO_SEQ))),
            counts: TopicCounts::default(),
        }
    }
}

impl RecordingWriter {
    /// Creates the recording asked for as `output` (replacing what is there): that file, or
    /// with `split` on, its first file (`split_file`). `compression`: none, or zstd.
    pub(crate) fn create(
        output: &Path,
        compression: Option<mcap::Compression>,
        split: Split,
    ) -> anyhow::Result<Self> {
        let first = if split.is_on() {
            split_file(output, 0)
        } else {
            output.to_owned()
        };
        Ok(Self {
            file: OpenFile::create(&first, compression)?,
            output: output.to_owned(),
            compression,
            split,
            finished: Vec::new(),
            keys: HashMap::new(),
        })
    }

    /// The file being written.
    pub(crate) fn current_file(&self) -> &Path {
        &self.file.path
    }

    /// Whether a message published at `timestamp_ns` goes into a new file.
    fn is_full(&self, timestamp_ns: u64) -> bool {
        if self.file.messages == 0 {
            return false;
        }
        let size = self
            .split
            .size
            .is_some_and(|size| self.file.written.load(Ordering::Relaxed) >= size);
        let duration = match (self.split.duration, self.file.first_ns) {
            (Some(d), Some(first)) => {
                timestamp_ns.saturating_sub(first) >= d.as_nanos().min(u64::MAX as u128) as u64
            }
            _ => false,
        };
        size || duration
    }

    /// Finishes the current file and starts the next.
    fn next_file(&mut self) -> anyhow::Result<()> {
        let path = split_file(&self.output, self.finished.len() as u32 + 1);
        let next = OpenFile::create(&path, self.compression)?;
        let done = std::mem::replace(&mut self.file, next);
        self.finished.push(done.finish()?);
        Ok(())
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
        if self.is_full(timestamp_ns) {
            self.next_file()?;
        }
        let encoded = shape::encode(&key.topic, key.encoding, timestamp_ns, payload);
        let file_index = self.finished.len();
        let sent = Sent {
            seq,
            timestamp_ns,
            bytes: payload.len() as u64,
        };
        let written = match self.keys.get_mut(key) {
            Some(state) => write_shaped(&mut self.file, file_index, state, key, &encoded, sent),
            None => {
                let mut state = KeyState::new(key, &self.keys);
                let written =
                    write_shaped(&mut self.file, file_index, &mut state, key, &encoded, sent);
                self.keys.insert(key.clone(), state);
                written
            }
        };
        self.file.messages += 1;
        self.file.first_ns.get_or_insert(timestamp_ns);
        written
    }

    /// Writes one bus message as published by its publisher, logged at `time_ns` (its
    /// publish time, or a batch's simulated time), as [`RecordingWriter::write`] does.
    pub(crate) fn write_envelope(
        &mut self,
        envelope: &mecha10_messaging::Envelope,
        time_ns: u64,
    ) -> anyhow::Result<Option<String>> {
        let key = ChannelKey {
            topic: envelope.topic.as_str().to_owned(),
            publisher: envelope.publisher.to_string(),
            encoding: envelope.encoding,
        };
        self.write(&key, envelope.seq, time_ns, &envelope.payload.bytes())
    }

    /// Ends the current chunk and writes it to the file.
    pub(crate) fn flush(&mut self) -> anyhow::Result<()> {
        // The `mcap` writer flushes the file too.
        self.file
            .writer
            .flush()
            .with_context(|| format!("cannot write the recording {}", self.file.path.display()))
    }

    /// Writes the summary and closes the file (the last one); what was recorded.
    pub(crate) fn finish(mut self) -> anyhow::Result<Finished> {
        self.finished.push(self.file.finish()?);
        let mut topics: BTreeMap<String, TopicCounts> = BTreeMap::new();
        for (key, state) in self.keys {
            let counts = topics.entry(key.topic).or_default();
            counts.messages += state.counts.messages;
            counts.bytes += state.counts.bytes;
            counts.drops += state.counts.drops;
        }
        Ok(Finished {
            files: self.finished,
            topics,
        })
    }
}

/// A bus message as the counts see it: its publisher's sequence number, its publish time and
/// its payload's size.
#[derive(Debug, Clone, Copy)]
struct Sent {
    seq: u64,
    timestamp_ns: u64,
    bytes: u64,
}

/// Writes one bus message's shaped messages into `file`, on the channels of `state` (made on
/// their first message in this file), and counts it; a warning the first time the key's
/// messages take a lesser shape.
fn write_shaped(
    file: &mut OpenFile,
    file_index: usize,
    state: &mut KeyState,
    key: &ChannelKey,
    encoded: &shape::Encoded<'_>,
    sent: Sent,
) -> anyhow::Result<Option<String>> {
    let Sent {
        seq,
        timestamp_ns,
        bytes,
    } = sent;
    if state.file != file_index {
        state.channels.clear();
        state.file = file_index;
    }
    let mut warning = None;
    for message in &encoded.messages {
        let known = state
            .channels
            .iter()
            .find(|(shape, _)| *shape == message.shape);
        let channel_id = match known {
            Some((_, id)) => *id,
            None => {
                let record = key.encode(message.shape);
                let schema_id = match &record.schema {
                    Some(s) => file.writer.add_schema(&s.name, &s.encoding, &s.data)?,
                    None => 0,
                };
                let id = file.writer.add_channel(
                    schema_id,
                    &record.topic,
                    &record.message_encoding,
                    &record.metadata,
                )?;
                // Once per recording, not once per file of it.
                let first = !state.shaped.contains(&message.shape);
                if first {
                    state.shaped.push(message.shape);
                }
                if let Some(note) = encoded.note.as_ref().filter(|_| first) {
                    warning = Some(format!(
                        "{} from `{}`: a message {note}; such messages are recorded as published, under {}",
                        key.topic,
                        key.publisher,
                        record.schema.as_ref().map_or("no schema", |s| s.name.as_str())
                    ));
                }
                state.channels.push((message.shape, id));
                id
            }
        };
        file.writer.write_to_known_channel(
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
    // A sequence that goes back is a restarted publisher, not a drop.
    let last = state.last_seq.swap(seq, Ordering::Relaxed);
    if last != NO_SEQ && seq > last {
        state.counts.drops += seq - last - 1;
    }
    state.counts.messages += 1;
    state.counts.bytes += bytes;
    Ok(warning)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_messaging::Encoding;

    #[test]
    fn a_misfit_is_reported_once_per_channel() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer =
            RecordingWriter::create(&dir.path().join("r.mcap"), None, Split::default()).unwrap();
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
        assert_eq!(writer.finish().unwrap().topics["/odom"].messages, 3);
    }

    #[test]
    fn gaps_in_a_publishers_sequence_are_counted_as_drops() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer =
            RecordingWriter::create(&dir.path().join("r.mcap"), None, Split::default()).unwrap();
        let key = |publisher: &str| ChannelKey {
            topic: "/odom".into(),
            publisher: publisher.into(),
            encoding: Encoding::Json,
        };
        for (publisher, seq) in [("a", 0), ("a", 1), ("a", 4), ("b", 7), ("a", 0), ("a", 2)] {
            writer.write(&key(publisher), seq, 0, b"{}").unwrap();
        }
        assert_eq!(
            writer.finish().unwrap().topics["/odom"],
            TopicCounts {
                messages: 6,
                bytes: 12,
                drops: 3
            }
        );
    }

    #[test]
    fn one_publisher_numbers_both_its_encodings_alike() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer =
            RecordingWriter::create(&dir.path().join("r.mcap"), None, Split::default()).unwrap();
        let key = |encoding| ChannelKey {
            topic: "/mixed".into(),
            publisher: "a".into(),
            encoding,
        };
        for seq in 0..6 {
            let (encoding, payload): (Encoding, &[u8]) = if seq % 2 == 0 {
                (Encoding::Json, b"{}")
            } else {
                (Encoding::Raw, b"\x01\x02")
            };
            writer.write(&key(encoding), seq, 0, payload).unwrap();
        }
        // A gap seen from either encoding is one.
        writer.write(&key(Encoding::Raw), 9, 0, b"\x01").unwrap();
        let counts = writer.finish().unwrap().topics["/mixed"];
        assert_eq!((counts.messages, counts.drops), (7, 3));
    }

    fn chatter() -> ChannelKey {
        ChannelKey {
            topic: "/chatter".into(),
            publisher: "speaker".into(),
            encoding: Encoding::Json,
        }
    }

    #[test]
    fn split_files_are_named_like_rosbag2s() {
        assert_eq!(
            split_file(Path::new("runs/run.mcap"), 0),
            Path::new("runs/run_000.mcap")
        );
        assert_eq!(split_file(Path::new("run"), 12), Path::new("run_012.mcap"));
        assert_eq!(
            split_file(Path::new("run.mcap"), 1234),
            Path::new("run_1234.mcap")
        );
    }

    #[test]
    fn a_split_by_duration_starts_a_file_per_span_each_complete() {
        let dir = tempfile::tempdir().unwrap();
        let split = Split {
            size: None,
            duration: Some(Duration::from_millis(100)),
        };
        let mut writer = RecordingWriter::create(&dir.path().join("r.mcap"), None, split).unwrap();
        // 10 ms apart for 0.35 s: files from 0, 100, 200 and 300 ms.
        for i in 0..35u64 {
            writer
                .write(&chatter(), i, 1_000_000_000 + i * 10_000_000, b"{}")
                .unwrap();
        }
        let finished = writer.finish().unwrap();
        let names: Vec<String> = finished
            .files
            .iter()
            .map(|f| f.path.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            ["r_000.mcap", "r_001.mcap", "r_002.mcap", "r_003.mcap"]
        );
        let counts: Vec<u64> = finished.files.iter().map(|f| f.messages).collect();
        assert_eq!(counts, [10, 10, 10, 5]);
        assert_eq!(
            finished.topics["/chatter"].drops, 0,
            "sequences run on across files"
        );
        for file in &finished.files {
            let bytes = std::fs::read(&file.path).unwrap();
            assert_eq!(bytes.len() as u64, file.bytes);
            let scan = super::super::reader::scan(&bytes);
            assert_eq!(scan.damage, None, "{}", file.path.display());
            assert_eq!(scan.messages.len() as u64, file.messages);
            assert_eq!(scan.channels.len(), 1, "each file has its channel");
            assert!(scan.channels.values().all(|c| c.schema.is_some()));
        }
    }

    #[test]
    fn a_split_by_size_starts_the_next_file_once_the_written_bytes_pass_it() {
        let dir = tempfile::tempdir().unwrap();
        let split = Split {
            size: Some(2_000),
            duration: None,
        };
        let mut writer = RecordingWriter::create(&dir.path().join("r.mcap"), None, split).unwrap();
        let payload = [b'7'; 100];
        for i in 0..100u64 {
            writer.write(&chatter(), i, i, &payload).unwrap();
            // A chunk per message: the written size grows with each.
            writer.flush().unwrap();
        }
        let finished = writer.finish().unwrap();
        assert!(finished.files.len() >= 3, "{:?}", finished.files);
        let total: u64 = finished.files.iter().map(|f| f.messages).sum();
        assert_eq!(total, 100);
        for file in &finished.files[..finished.files.len() - 1] {
            // Full once past 2,000 bytes; the summary section comes on top.
            assert!(file.bytes >= 2_000, "{file:?}");
            assert!(file.bytes < 2_000 + 2_000, "{file:?}");
        }
    }
}
