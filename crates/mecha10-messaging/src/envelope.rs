//! The envelope every message travels in, and its wire format.
//!
//! On zenoh the payload is the sample's payload (so a large image can sit in shared memory
//! untouched) and the rest of the envelope is the sample's attachment, in this layout:
//!
//! | bytes | field |
//! |---|---|
//! | 0 | format version, `2` |
//! | 1 | encoding: `1` JSON, `2` raw bytes |
//! | 2 | flags: bit 0 set when the message did not also go through the publisher's ring |
//! | 3..11 | `seq`, u64 little-endian |
//! | 11..19 | `timestamp_ns`, u64 little-endian, nanoseconds since the UNIX epoch |
//! | 19..27 | origin: the publisher's identity, the same as in its shared-memory ring |
//! | 27.. | publisher name, UTF-8 |

use std::borrow::Cow;
use std::fmt;
use std::sync::Arc;

use serde::de::DeserializeOwned;

use crate::error::{Error, Result};
use crate::topic::TopicPath;

/// How a payload's bytes are to be read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Encoding {
    /// UTF-8 JSON text: what `mecha10 topics echo` shows, the default for typed messages.
    Json,
    /// Opaque bytes: images and other large binary data, never JSON number arrays.
    Raw,
}

// The wire codes are only read and written by the zenoh transport.
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
impl Encoding {
    pub(crate) fn code(self) -> u8 {
        match self {
            Encoding::Json => 1,
            Encoding::Raw => 2,
        }
    }

    pub(crate) fn from_code(code: u8) -> Result<Self> {
        match code {
            1 => Ok(Encoding::Json),
            2 => Ok(Encoding::Raw),
            other => Err(Error::Envelope(format!("unknown encoding code {other}"))),
        }
    }
}

/// The bytes of a message.
///
/// Cloning is cheap: the bytes are shared, whether they live on the heap or in a zenoh buffer
/// (which may be shared memory).
#[derive(Clone)]
pub struct Payload(PayloadBytes);

#[derive(Clone)]
enum PayloadBytes {
    Heap(bytes::Bytes),
    #[cfg(feature = "zenoh")]
    Zenoh(zenoh::bytes::ZBytes),
    Shared(Arc<dyn SharedBytes>),
}

/// Bytes a same-machine transport lends a payload: they stay in its shared memory, and out
/// of its reuse, until the last clone of the payload is dropped. The transport recognises
/// its own (a publisher resending a chunk it filled) by downcasting.
#[cfg_attr(not(m10_shm), allow(dead_code))]
pub(crate) trait SharedBytes: std::any::Any + Send + Sync {
    fn bytes(&self) -> &[u8];
}

/// A buffer a same-machine transport lends a publisher to fill.
#[cfg_attr(not(m10_shm), allow(dead_code))]
pub(crate) trait SharedBuf: Send {
    fn bytes(&self) -> &[u8];
    fn bytes_mut(&mut self) -> &mut [u8];
    /// The filled buffer, handed over as a payload's bytes.
    fn into_shared(self: Box<Self>) -> Arc<dyn SharedBytes>;
}

impl Payload {
    /// The payload's bytes; borrowed where they are contiguous, which is almost always.
    pub fn bytes(&self) -> Cow<'_, [u8]> {
        match &self.0 {
            PayloadBytes::Heap(b) => Cow::Borrowed(b),
            #[cfg(feature = "zenoh")]
            PayloadBytes::Zenoh(z) => z.to_bytes(),
            PayloadBytes::Shared(c) => Cow::Borrowed(c.bytes()),
        }
    }

    /// Number of bytes.
    pub fn len(&self) -> usize {
        match &self.0 {
            PayloadBytes::Heap(b) => b.len(),
            #[cfg(feature = "zenoh")]
            PayloadBytes::Zenoh(z) => z.len(),
            PayloadBytes::Shared(c) => c.bytes().len(),
        }
    }

    /// Whether there are no bytes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the bytes are in shared memory another process wrote (received without a
    /// copy), rather than on this process's heap.
    pub fn is_shared_memory(&self) -> bool {
        match &self.0 {
            PayloadBytes::Heap(_) => false,
            #[cfg(feature = "zenoh")]
            PayloadBytes::Zenoh(z) => z.as_shm().is_some(),
            PayloadBytes::Shared(_) => true,
        }
    }

    #[cfg(feature = "zenoh")]
    pub(crate) fn to_zbytes(&self) -> zenoh::bytes::ZBytes {
        match &self.0 {
            PayloadBytes::Heap(b) => zenoh::bytes::ZBytes::from(b.clone()),
            PayloadBytes::Zenoh(z) => z.clone(),
            PayloadBytes::Shared(c) => zenoh::bytes::ZBytes::from(c.bytes().to_vec()),
        }
    }

    #[cfg(feature = "zenoh")]
    pub(crate) fn from_zbytes(z: zenoh::bytes::ZBytes) -> Self {
        Self(PayloadBytes::Zenoh(z))
    }

    #[cfg_attr(not(m10_shm), allow(dead_code))]
    pub(crate) fn from_shared(c: Arc<dyn SharedBytes>) -> Self {
        Self(PayloadBytes::Shared(c))
    }

    /// The same-machine transport's memory holding these bytes, if they are in some.
    #[cfg_attr(not(m10_shm), allow(dead_code))]
    pub(crate) fn shared(&self) -> Option<&dyn SharedBytes> {
        match &self.0 {
            PayloadBytes::Shared(c) => Some(&**c),
            _ => None,
        }
    }
}

impl From<Vec<u8>> for Payload {
    fn from(v: Vec<u8>) -> Self {
        Self(PayloadBytes::Heap(bytes::Bytes::from(v)))
    }
}

impl From<&[u8]> for Payload {
    fn from(v: &[u8]) -> Self {
        Self(PayloadBytes::Heap(bytes::Bytes::copy_from_slice(v)))
    }
}

impl From<bytes::Bytes> for Payload {
    fn from(v: bytes::Bytes) -> Self {
        Self(PayloadBytes::Heap(v))
    }
}

/// A buffer to fill and then publish with [`Publisher::publish_buffer`](crate::Publisher::publish_buffer).
///
/// When the bus reaches other processes, the buffer lives in shared memory, so a large message
/// (a camera frame) crosses to a subscriber on the same machine without being copied: the
/// bytes the producer writes are the bytes the subscriber reads.
pub struct PayloadBuf(BufBytes);

enum BufBytes {
    Heap(Vec<u8>),
    #[cfg(feature = "zenoh")]
    Shm(zenoh::shm::ZShmMut),
    Shared(Box<dyn SharedBuf>),
}

impl PayloadBuf {
    pub(crate) fn heap(len: usize) -> Self {
        Self(BufBytes::Heap(vec![0; len]))
    }

    #[cfg(feature = "zenoh")]
    pub(crate) fn shm(buf: zenoh::shm::ZShmMut) -> Self {
        Self(BufBytes::Shm(buf))
    }

    #[cfg_attr(not(m10_shm), allow(dead_code))]
    pub(crate) fn shared(buf: Box<dyn SharedBuf>) -> Self {
        Self(BufBytes::Shared(buf))
    }

    /// Whether the buffer is in shared memory.
    pub fn is_shared_memory(&self) -> bool {
        match &self.0 {
            BufBytes::Heap(_) => false,
            #[cfg(feature = "zenoh")]
            BufBytes::Shm(_) => true,
            BufBytes::Shared(_) => true,
        }
    }
}

impl std::ops::Deref for PayloadBuf {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match &self.0 {
            BufBytes::Heap(v) => v,
            #[cfg(feature = "zenoh")]
            BufBytes::Shm(s) => s,
            BufBytes::Shared(r) => r.bytes(),
        }
    }
}

impl std::ops::DerefMut for PayloadBuf {
    fn deref_mut(&mut self) -> &mut [u8] {
        match &mut self.0 {
            BufBytes::Heap(v) => v,
            #[cfg(feature = "zenoh")]
            BufBytes::Shm(s) => s,
            BufBytes::Shared(r) => r.bytes_mut(),
        }
    }
}

impl From<PayloadBuf> for Payload {
    fn from(buf: PayloadBuf) -> Self {
        match buf.0 {
            BufBytes::Heap(v) => Payload::from(v),
            #[cfg(feature = "zenoh")]
            BufBytes::Shm(s) => Payload::from_zbytes(zenoh::bytes::ZBytes::from(s)),
            BufBytes::Shared(r) => Payload::from_shared(r.into_shared()),
        }
    }
}

impl fmt::Debug for PayloadBuf {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "PayloadBuf({} bytes, shared memory: {})",
            self.len(),
            self.is_shared_memory()
        )
    }
}

#[cfg(feature = "zenoh")]
impl From<zenoh::bytes::ZBytes> for Payload {
    fn from(z: zenoh::bytes::ZBytes) -> Self {
        Self::from_zbytes(z)
    }
}

impl fmt::Debug for Payload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Payload({} bytes)", self.len())
    }
}

/// One message on the bus with what is known of where it came from.
#[derive(Debug, Clone)]
pub struct Envelope {
    /// The topic it was published on.
    pub topic: TopicPath,
    /// The name of the publishing node.
    pub publisher: Arc<str>,
    /// When it was published: nanoseconds since the UNIX epoch on the publisher's wall clock.
    pub timestamp_ns: u64,
    /// The publisher's sequence number on this topic, from 0, without gaps at the source: a
    /// gap seen by a subscriber is a dropped message.
    pub seq: u64,
    /// How to read `payload`.
    pub encoding: Encoding,
    /// The message itself.
    pub payload: Payload,
}

impl Envelope {
    /// Decodes a JSON payload into `T`.
    pub fn decode<T: DeserializeOwned>(&self) -> Result<T> {
        if self.encoding != Encoding::Json {
            return Err(Error::Envelope(format!(
                "message on `{}` is {:?}, not JSON",
                self.topic, self.encoding
            )));
        }
        let bytes = self.payload.bytes();
        serde_json::from_slice(&bytes).map_err(|source| {
            // Only on failure: decoded again, tracking the path, to name the field at fault.
            let mut de = serde_json::Deserializer::from_slice(&bytes);
            let field = match serde_path_to_error::deserialize::<_, T>(&mut de) {
                Err(e) => Some(e.path().to_string()).filter(|p| !p.is_empty() && p != "."),
                Ok(_) => None,
            };
            let name = std::any::type_name::<T>();
            let expected = name
                .split('<')
                .next()
                .and_then(|n| n.rsplit("::").next())
                .filter(|n| !n.is_empty());
            Error::Codec {
                topic: self.topic.to_string(),
                action: "decoded",
                expected,
                field,
                source,
            }
        })
    }

    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn encode_header(&self, wire: Wire) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_FIXED + self.publisher.len());
        out.push(WIRE_VERSION);
        out.push(self.encoding.code());
        out.push(wire.flags);
        out.extend_from_slice(&self.seq.to_le_bytes());
        out.extend_from_slice(&self.timestamp_ns.to_le_bytes());
        out.extend_from_slice(&wire.origin.to_le_bytes());
        out.extend_from_slice(self.publisher.as_bytes());
        out
    }

    #[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
    pub(crate) fn decode_header(
        topic: TopicPath,
        header: &[u8],
        payload: Payload,
    ) -> Result<(Envelope, Wire)> {
        if header.len() < HEADER_FIXED {
            return Err(Error::Envelope(format!(
                "header of {} bytes, expected at least {HEADER_FIXED}",
                header.len()
            )));
        }
        if header[0] != WIRE_VERSION {
            return Err(Error::Envelope(format!(
                "wire format version {}, this build reads version {WIRE_VERSION}",
                header[0]
            )));
        }
        let encoding = Encoding::from_code(header[1])?;
        let word = |at: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&header[at..at + 8]);
            u64::from_le_bytes(b)
        };
        let publisher = std::str::from_utf8(&header[HEADER_FIXED..])
            .map_err(|_| Error::Envelope("publisher name is not UTF-8".into()))?;
        let envelope = Envelope {
            topic,
            publisher: Arc::from(publisher),
            timestamp_ns: word(11),
            seq: word(3),
            encoding,
            payload,
        };
        Ok((
            envelope,
            Wire {
                origin: word(19),
                flags: header[2],
            },
        ))
    }
}

/// What the zenoh header carries beyond the envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
pub(crate) struct Wire {
    /// The publisher's identity (its ring's origin), or 0.
    pub(crate) origin: u64,
    /// [`Wire::NOT_IN_RING`] or 0.
    pub(crate) flags: u8,
}

#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
impl Wire {
    /// This message went through zenoh only, also for subscribers that read the ring.
    pub(crate) const NOT_IN_RING: u8 = 1;
}

#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
const WIRE_VERSION: u8 = 2;
#[cfg_attr(not(feature = "zenoh"), allow(dead_code))]
const HEADER_FIXED: usize = 27;

/// Nanoseconds since the UNIX epoch, now.
pub fn wall_clock_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Envelope {
        Envelope {
            topic: TopicPath::new("/odom").unwrap(),
            publisher: Arc::from("sim"),
            timestamp_ns: 0x0102_0304_0506_0708,
            seq: 42,
            encoding: Encoding::Json,
            payload: Payload::from(&b"{\"x\":1}"[..]),
        }
    }

    #[test]
    fn header_wire_format_is_pinned() {
        let header = sample().encode_header(Wire {
            origin: 0x1122,
            flags: Wire::NOT_IN_RING,
        });
        assert_eq!(
            header,
            [
                2, 1, 1, 42, 0, 0, 0, 0, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, 0x22, 0x11, 0, 0, 0, 0,
                0, 0, b's', b'i', b'm'
            ]
        );
    }

    #[test]
    fn header_round_trips() {
        let e = sample();
        let wire = Wire {
            origin: 99,
            flags: 0,
        };
        let (back, back_wire) =
            Envelope::decode_header(e.topic.clone(), &e.encode_header(wire), e.payload.clone())
                .unwrap();
        assert_eq!(back_wire, wire);
        assert_eq!(back.seq, 42);
        assert_eq!(back.timestamp_ns, e.timestamp_ns);
        assert_eq!(&*back.publisher, "sim");
        assert_eq!(back.encoding, Encoding::Json);
        assert_eq!(back.decode::<serde_json::Value>().unwrap()["x"], 1);
    }

    #[test]
    fn malformed_headers_are_errors_not_panics() {
        let t = TopicPath::new("/x").unwrap();
        let p = Payload::from(Vec::new());
        assert!(Envelope::decode_header(t.clone(), &[1, 1, 0], p.clone()).is_err());
        let mut h = sample().encode_header(Wire::default());
        h[0] = 9;
        assert!(Envelope::decode_header(t.clone(), &h, p.clone()).is_err());
        h[0] = 2;
        h[1] = 77;
        assert!(Envelope::decode_header(t, &h, p).is_err());
    }

    #[test]
    fn raw_payload_is_not_decoded_as_json() {
        let mut e = sample();
        e.encoding = Encoding::Raw;
        assert!(e.decode::<serde_json::Value>().is_err());
    }
}
