//! Errors of the bus.

/// What can go wrong on the bus.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A topic path or pattern is malformed.
    #[error("invalid topic `{topic}`: {reason}")]
    InvalidTopic {
        /// The text given as a topic.
        topic: String,
        /// Why it is not a topic.
        reason: String,
    },
    /// A message could not be encoded or decoded.
    #[error("message on `{topic}` could not be {action}{}: {source}", shape(.expected, .field))]
    Codec {
        /// The topic of the message.
        topic: String,
        /// `encoded` or `decoded`.
        action: &'static str,
        /// Decoding: the type it was decoded as, by its last name (`TeleopCommand`).
        expected: Option<&'static str>,
        /// Decoding: the field at fault (`linear`, `points[3].x`), when it is not the whole.
        field: Option<String>,
        /// What the codec said.
        #[source]
        source: serde_json::Error,
    },
    /// A message arrived in a form this build cannot read.
    #[error("malformed envelope: {0}")]
    Envelope(String),
    /// A reliable publication found a reliable subscriber's queue full and no room came
    /// within the publisher's `max_block` (or, once that happened, before the subscriber
    /// took a message again: then it fails at once).
    #[error("reliable publication on `{topic}` not delivered: the queue of {subscriber} ({depth} messages) stayed full for {waited:?} (make it keep up, or raise its `depth` or the publisher's `max_block_secs`)")]
    Blocked {
        /// The topic.
        topic: String,
        /// The subscriber that held it back, by its node's name.
        subscriber: String,
        /// The publisher's `max_block`.
        waited: std::time::Duration,
        /// The subscriber's queue size.
        depth: usize,
    },
    /// The network transport failed.
    #[error("transport: {0}")]
    Transport(String),
    /// [`Bus::connect`](crate::Bus::connect) was called outside a tokio runtime it can run
    /// on: zenoh needs a multi-thread one.
    #[error("{0}")]
    Runtime(String),
}

/// `Result` with the bus's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// ` as T at `field`` for a decoding error, each part when known.
fn shape(expected: &Option<&'static str>, field: &Option<String>) -> String {
    let mut out = String::new();
    if let Some(t) = expected {
        out.push_str(&format!(" as {t}"));
    }
    if let Some(f) = field {
        out.push_str(&format!(" at `{f}`"));
    }
    out
}
