//! Model files: their SHA-256, and whether a file is plausibly an ONNX model.
//!
//! An ONNX file is a protobuf `ModelProto`. The check walks its top-level fields only: each
//! must be well formed, the last must end exactly at the end of the file, and `ir_version`
//! (field 1, a varint) and `graph` (field 7, length-delimited) must be there. It does not look
//! inside the graph: a file that passes can still fail to load, but an HTML error page, a
//! Git LFS pointer, a PyTorch `.pt` or a truncated download does not pass.

use std::io::Read;
use std::path::Path;

use anyhow::Context as _;
use sha2::{Digest, Sha256};

/// A file's SHA-256 in lower-case hex, and its size in bytes.
pub(crate) fn sha256_file(path: &Path) -> anyhow::Result<(String, u64)> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut size = 0u64;
    loop {
        let n = file
            .read(&mut buf)
            .with_context(|| format!("cannot read {}", path.display()))?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
        size += n as u64;
    }
    Ok((hex(&hasher.finalize()), size))
}

/// Lower-case hex of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Why a file is not an ONNX model, or `Ok` if it plausibly is one.
pub(crate) fn check_onnx(path: &Path) -> anyhow::Result<()> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    check_onnx_bytes(&bytes)
        .map_err(|why| anyhow::anyhow!("{} is not an ONNX model: {why}", path.display()))
}

const IR_VERSION: u64 = 1;
const GRAPH: u64 = 7;

fn check_onnx_bytes(bytes: &[u8]) -> Result<(), String> {
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    if bytes.starts_with(b"version https://git-lfs") {
        return Err("it is a Git LFS pointer, not the file it points to".into());
    }
    if bytes.starts_with(b"PK\x03\x04") {
        return Err(
            "it is a zip archive (a PyTorch checkpoint?); export the model to ONNX first".into(),
        );
    }
    let first = bytes
        .iter()
        .take(512)
        .copied()
        .find(|b| !b.is_ascii_whitespace());
    if first == Some(b'<') || first == Some(b'{') {
        return Err("it is text (an HTML or JSON page?), not a protobuf".into());
    }
    let mut at = 0usize;
    let (mut ir_version, mut graph) = (false, false);
    while at < bytes.len() {
        let (key, next) =
            varint(bytes, at).ok_or_else(|| format!("a field key at byte {at} is cut off"))?;
        let (field, wire) = (key >> 3, key & 7);
        if field == 0 {
            return Err(format!("field number 0 at byte {at}"));
        }
        at = match wire {
            0 => {
                varint(bytes, next)
                    .ok_or_else(|| format!("field {field} at byte {at} is cut off"))?
                    .1
            }
            1 => next
                .checked_add(8)
                .filter(|&e| e <= bytes.len())
                .ok_or_else(|| format!("field {field} at byte {at} is cut off"))?,
            2 => {
                let (len, start) = varint(bytes, next)
                    .ok_or_else(|| format!("field {field} at byte {at} is cut off"))?;
                usize::try_from(len)
                    .ok()
                    .and_then(|len| start.checked_add(len))
                    .filter(|&e| e <= bytes.len())
                    .ok_or_else(|| format!("field {field} at byte {at} says {len} bytes follow, more than the file has (a truncated download?)"))?
            }
            5 => next
                .checked_add(4)
                .filter(|&e| e <= bytes.len())
                .ok_or_else(|| format!("field {field} at byte {at} is cut off"))?,
            other => {
                return Err(format!(
                    "byte {at} has wire type {other}, which a protobuf message does not use"
                ))
            }
        };
        match (field, wire) {
            (IR_VERSION, 0) => ir_version = true,
            (GRAPH, 2) => graph = true,
            (IR_VERSION, _) | (GRAPH, _) => {
                return Err(format!(
                    "field {field} has the wrong wire type for a ModelProto"
                ))
            }
            _ => {}
        }
    }
    match (ir_version, graph) {
        (true, true) => Ok(()),
        (false, _) => Err("it has no ir_version field".into()),
        (true, false) => Err("it has no graph".into()),
    }
}

/// The varint at `at` and the offset after it.
fn varint(bytes: &[u8], mut at: usize) -> Option<(u64, usize)> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *bytes.get(at)?;
        at += 1;
        value |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            return Some((value, at));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ir_version: 8`, `producer_name: "t"`, `graph: {name: "g"}`, `opset_import: {version: 13}`.
    const TINY: &[u8] = &[
        0x08, 0x08, 0x12, 0x01, b't', 0x3a, 0x03, 0x12, 0x01, b'g', 0x42, 0x02, 0x10, 0x0d,
    ];

    #[test]
    fn a_model_proto_passes() {
        assert_eq!(check_onnx_bytes(TINY), Ok(()));
    }

    #[test]
    fn what_is_not_a_model_is_named() {
        let fails = |bytes: &[u8], needle: &str| {
            let why = check_onnx_bytes(bytes).unwrap_err();
            assert!(why.contains(needle), "{why:?} lacks {needle:?}");
        };
        fails(b"", "empty");
        fails(b"<!DOCTYPE html><html>", "text");
        fails(b"version https://git-lfs.github.com/spec/v1\n", "Git LFS");
        fails(b"PK\x03\x04rest", "zip");
        fails(&TINY[..TINY.len() - 1], "more than the file has");
        fails(&[0x08, 0x80], "cut off");
        fails(&TINY[..8], "more than the file has");
        fails(&TINY[..5], "no graph");
        fails(&TINY[2..], "no ir_version");
        fails(&[0x0f, 0x00], "wire type 7");
    }

    #[test]
    fn sha256_of_a_known_text() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("abc");
        std::fs::write(&path, "abc").unwrap();
        assert_eq!(
            sha256_file(&path).unwrap(),
            (
                "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad".to_string(),
                3
            )
        );
    }
}
