//! `mecha10 record recover`: a damaged or unfinished recording written out again as a sound
//! MCAP file, from what `reader::scan` reads of it: the header's profile, every channel with
//! its schema and metadata, and every message before the damage, with its times and
//! sequence, in file order.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use super::reader::{self, Scan};

/// `FILE` with `.recovered.mcap` for its `.mcap` (added to a name without it).
pub(super) fn default_output(file: &Path) -> PathBuf {
    let name = file
        .file_name()
        .map_or_else(|| "recording".into(), |n| n.to_string_lossy().into_owned());
    let stem = name.strip_suffix(".mcap").unwrap_or(&name);
    file.with_file_name(format!("{stem}.recovered.mcap"))
}

/// `mecha10 record recover FILE [-o OUT]`.
pub(super) fn run(file: &Path, output: Option<&Path>) -> anyhow::Result<()> {
    let output = output.map_or_else(|| default_output(file), Path::to_owned);
    if same_file(file, &output) {
        return Err(crate::report::UsageError(format!(
            "-o {}: recover writes a new file; it does not overwrite the one it reads",
            output.display()
        ))
        .into());
    }
    let bytes = std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
    let scan = reader::scan(&bytes);
    if scan.profile.is_none() {
        let why = scan.damage.as_ref().map_or("it has no header", |d| &d.why);
        anyhow::bail!("{}: nothing to recover: {why}", file.display());
    }
    let written = write(&scan, &output)?;
    let from = match &scan.damage {
        Some(d) => format!("damaged at offset {}: {}", d.offset, d.why),
        None => "it was not damaged".into(),
    };
    println!(
        "recovered {written} message(s) on {} channel(s) of {} ({from}) into {}",
        scan.channels.len(),
        file.display(),
        output.display()
    );
    Ok(())
}

/// Whether `a` and `b` name one file (`b` may not exist yet).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// Writes what `scan` read into `output`; the messages written.
fn write(scan: &Scan, output: &Path) -> anyhow::Result<u64> {
    let cannot = || format!("cannot write {}", output.display());
    let file =
        File::create(output).with_context(|| format!("cannot create {}", output.display()))?;
    let mut writer = mcap::WriteOptions::new()
        .profile(scan.profile.clone().unwrap_or_default())
        .compression(Some(mcap::Compression::Zstd))
        .create(BufWriter::new(file))
        .with_context(cannot)?;
    let mut ids: Vec<&u16> = scan.channels.keys().collect();
    ids.sort();
    let mut channels: HashMap<u16, u16> = HashMap::new();
    for id in ids {
        let channel = &scan.channels[id];
        let schema_id = match &channel.schema {
            Some(s) => writer
                .add_schema(&s.name, &s.encoding, &s.data)
                .with_context(cannot)?,
            None => 0,
        };
        let new = writer
            .add_channel(
                schema_id,
                &channel.topic,
                &channel.message_encoding,
                &channel.metadata,
            )
            .with_context(cannot)?;
        channels.insert(*id, new);
    }
    let mut written = 0;
    for m in &scan.messages {
        // A message before its channel is not a file `scan` reads, but `mcap` allows it.
        let Some(&channel_id) = channels.get(&m.channel_id) else {
            continue;
        };
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id,
                    sequence: m.sequence,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                },
                &m.data,
            )
            .with_context(cannot)?;
        written += 1;
    }
    writer.finish().with_context(cannot)?;
    writer.into_inner().flush().with_context(cannot)?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::super::format::ChannelKey;
    use super::super::writer::{RecordingWriter, Split};
    use super::*;
    use mecha10_messaging::Encoding;

    #[test]
    fn the_default_output_replaces_mcap_with_recovered_mcap() {
        assert_eq!(
            default_output(Path::new("runs/a.mcap")),
            Path::new("runs/a.recovered.mcap")
        );
        assert_eq!(
            default_output(Path::new("cut")),
            Path::new("cut.recovered.mcap")
        );
    }

    #[test]
    fn a_cut_file_recovers_its_prefix_into_a_sound_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.mcap");
        let mut writer = RecordingWriter::create(&path, None, Split::default()).unwrap();
        let key = ChannelKey {
            topic: "/chatter".into(),
            publisher: "speaker".into(),
            encoding: Encoding::Json,
        };
        for i in 0..20u64 {
            let data = format!(r#"{{"n":{i}}}"#);
            writer.write(&key, i, 1_000 * i, data.as_bytes()).unwrap();
            writer.flush().unwrap();
        }
        writer.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let cut = &bytes[..bytes.len() / 2];
        let before = reader::scan(cut);
        assert!(before.damage.is_some());
        let out = dir.path().join("out.mcap");
        assert_eq!(write(&before, &out).unwrap(), before.messages.len() as u64);
        let after = reader::scan(&std::fs::read(&out).unwrap());
        assert_eq!(after.damage, None);
        assert_eq!(after.profile.as_deref(), Some("mecha10"));
        assert_eq!(after.messages.len(), before.messages.len());
        for (a, b) in after.messages.iter().zip(&before.messages) {
            assert_eq!(
                (a.log_time, a.publish_time, a.sequence, &a.data),
                (b.log_time, b.publish_time, b.sequence, &b.data)
            );
        }
        let channel = after.channels.values().next().unwrap();
        let original = before.channels.values().next().unwrap();
        assert_eq!(channel.topic, original.topic);
        assert_eq!(channel.metadata, original.metadata);
        assert_eq!(
            channel.schema.as_ref().map(|s| &s.name),
            original.schema.as_ref().map(|s| &s.name)
        );
    }
}
