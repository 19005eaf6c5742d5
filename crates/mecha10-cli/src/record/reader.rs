//! Reading a recording back, record by record from the start, so that a file without its
//! summary (a recorder killed with `kill -9`, a copy cut short) still gives every message
//! before the damage, and the damage is named by its byte offset.
//!
//! The walk is ours rather than `mcap::MessageStream`'s because the stream reports an error
//! without saying where in the file it is; each record is still parsed by the `mcap` crate
//! (`parse_record`, `ChunkReader`).

use std::collections::HashMap;

use mcap::records::Record;

use super::format::{ChannelRecord, SchemaRecord};

/// One message as the file holds it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct RecordedMessage {
    pub(crate) channel_id: u16,
    /// The envelope's publish time, ns since the UNIX epoch.
    pub(crate) log_time: u64,
    pub(crate) publish_time: u64,
    pub(crate) sequence: u32,
    pub(crate) data: Vec<u8>,
}

/// Where and why reading stopped before the end of a well-formed file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Damage {
    /// The byte offset of the record that could not be read.
    pub(crate) offset: u64,
    pub(crate) why: String,
}

/// Everything read from a file, up to its end or its damage.
#[derive(Debug, Default)]
pub(crate) struct Scan {
    pub(crate) profile: Option<String>,
    pub(crate) channels: HashMap<u16, ChannelRecord>,
    /// In file order.
    pub(crate) messages: Vec<RecordedMessage>,
    pub(crate) damage: Option<Damage>,
}

const RECORD_HEADER: usize = 1 + 8;

/// Reads `bytes` as an MCAP file.
pub(crate) fn scan(bytes: &[u8]) -> Scan {
    let mut scan = Scan::default();
    if bytes.len() < mcap::MAGIC.len() || &bytes[..mcap::MAGIC.len()] != mcap::MAGIC {
        scan.damage = Some(Damage {
            offset: 0,
            why: "not an MCAP file: it does not start with MCAP's magic bytes".into(),
        });
        return scan;
    }
    let mut schemas: HashMap<u16, SchemaRecord> = HashMap::new();
    let mut pos = mcap::MAGIC.len();
    loop {
        let left = bytes.len() - pos;
        if left == 0 {
            scan.damage = Some(Damage {
                offset: pos as u64,
                why: "the file ends before its footer (was the recorder killed?)".into(),
            });
            return scan;
        }
        if left < RECORD_HEADER {
            scan.damage = Some(Damage {
                offset: pos as u64,
                why: format!("truncated: the file ends {left} byte(s) into a record's header"),
            });
            return scan;
        }
        let opcode = bytes[pos];
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[pos + 1..pos + RECORD_HEADER]);
        let len = u64::from_le_bytes(len);
        let room = (left - RECORD_HEADER) as u64;
        if len > room {
            scan.damage = Some(Damage {
                offset: pos as u64,
                why: format!(
                    "truncated: a record (opcode {opcode:#04x}) of {len} bytes, of which the file holds {room}"
                ),
            });
            return scan;
        }
        let body = &bytes[pos + RECORD_HEADER..pos + RECORD_HEADER + len as usize];
        let damaged = |why: String| Damage {
            offset: pos as u64,
            why,
        };
        match mcap::parse_record(opcode, body) {
            Err(e) => {
                scan.damage = Some(damaged(format!(
                    "a corrupt record (opcode {opcode:#04x}): {e}"
                )));
                return scan;
            }
            Ok(Record::Footer(_)) => return scan,
            Ok(Record::Chunk { header, data }) => {
                let inner = match mcap::read::ChunkReader::new(header, &data) {
                    Ok(inner) => inner,
                    Err(e) => {
                        scan.damage = Some(damaged(format!("a corrupt chunk: {e}")));
                        return scan;
                    }
                };
                for record in inner {
                    match record {
                        Ok(record) => take(record, &mut scan, &mut schemas),
                        Err(e) => {
                            scan.damage = Some(damaged(format!("a corrupt chunk: {e}")));
                            return scan;
                        }
                    }
                }
            }
            Ok(record) => take(record, &mut scan, &mut schemas),
        }
        pos += RECORD_HEADER + len as usize;
    }
}

fn take(record: Record<'_>, scan: &mut Scan, schemas: &mut HashMap<u16, SchemaRecord>) {
    match record {
        Record::Header(header) => scan.profile = Some(header.profile),
        Record::Schema { header, data } => {
            schemas.insert(
                header.id,
                SchemaRecord {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                },
            );
        }
        Record::Channel(channel) => {
            let record = ChannelRecord {
                schema: schemas.get(&channel.schema_id).cloned(),
                topic: channel.topic,
                message_encoding: channel.message_encoding,
                metadata: channel.metadata,
            };
            scan.channels.insert(channel.id, record);
        }
        Record::Message { header, data } => scan.messages.push(RecordedMessage {
            channel_id: header.channel_id,
            log_time: header.log_time,
            publish_time: header.publish_time,
            sequence: header.sequence,
            data: data.into_owned(),
        }),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::super::format::ChannelKey;
    use super::super::writer::{RecordingWriter, Split};
    use super::*;
    use mecha10_messaging::Encoding;

    fn recording(messages: u64) -> Vec<u8> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.mcap");
        let mut writer = RecordingWriter::create(&path, None, Split::default()).unwrap();
        let key = ChannelKey {
            topic: "/chatter".into(),
            publisher: "speaker".into(),
            encoding: Encoding::Json,
        };
        for i in 0..messages {
            let data = format!(r#"{{"n":{i}}}"#);
            writer
                .write(&key, 1_000 + i, 1_000_000 * i, data.as_bytes())
                .unwrap();
            // One chunk per message, so that a cut file keeps the chunks before the cut.
            writer.flush().unwrap();
        }
        writer.finish().unwrap();
        std::fs::read(&path).unwrap()
    }

    #[test]
    fn a_whole_file_reads_without_damage() {
        let bytes = recording(5);
        let scan = scan(&bytes);
        assert_eq!(scan.damage, None);
        assert_eq!(scan.profile.as_deref(), Some("mecha10"));
        assert_eq!(scan.messages.len(), 5);
        assert_eq!(scan.messages[3].data, br#"{"n":3}"#);
        assert_eq!(scan.messages[3].log_time, 3_000_000);
        assert_eq!(scan.messages[3].sequence, 1_003);
        let channel = &scan.channels[&scan.messages[0].channel_id];
        assert_eq!(channel.topic, "/chatter");
    }

    #[test]
    fn a_cut_file_names_the_offset_and_keeps_the_prefix() {
        let bytes = recording(20);
        let cut = &bytes[..bytes.len() / 2];
        let scan = scan(cut);
        let damage = scan.damage.expect("damage");
        assert!(damage.offset as usize <= cut.len(), "{damage:?}");
        assert!(
            damage.why.starts_with("truncated") || damage.why.starts_with("the file ends"),
            "{damage:?}"
        );
        assert!(
            (5..20).contains(&scan.messages.len()),
            "{}",
            scan.messages.len()
        );
        for (i, m) in scan.messages.iter().enumerate() {
            assert_eq!(m.data, format!(r#"{{"n":{i}}}"#).into_bytes());
        }
    }

    #[test]
    fn a_file_that_is_not_mcap_is_damaged_at_offset_0() {
        let scan = scan(b"hello");
        assert_eq!(scan.damage.map(|d| d.offset), Some(0));
    }

    #[test]
    fn a_corrupt_record_is_named_by_its_offset() {
        let mut bytes = recording(3);
        // The header record starts at 8: make its length absurd.
        bytes[9..17].copy_from_slice(&u64::MAX.to_le_bytes());
        let scan = scan(&bytes);
        assert_eq!(scan.damage.map(|d| d.offset), Some(8));
    }
}
