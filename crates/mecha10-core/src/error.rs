//! Errors of the node API.

/// What can go wrong inside the node API.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] mecha10_messaging::Error),
    /// Code used a semantic topic name the node's `topics` config does not define.
    #[error("node `{node}` has no topic named `{name}` under `topics.{direction}` (configured: {configured})")]
    UnknownTopicName {
        /// The node.
        node: String,
        /// The semantic name the code used.
        name: String,
        /// `publishes` or `subscribes`.
        direction: &'static str,
        /// The names that are configured.
        configured: String,
    },
    /// A config file is wrong; the error names file, line, column and field.
    #[error(transparent)]
    Config(#[from] mecha10_jsonc::Error),
    /// A config could not be found or read.
    #[error("{0}")]
    ConfigLookup(String),
    /// A node's `init` found a field of its config wrong in a way decoding could not see (one
    /// field against another, a file a field names). Made by [`invalid_field`]; the node's
    /// runner turns it into a [`Error::Config`] located in the config file.
    #[error("{field}: {message}")]
    InvalidField {
        /// The field as a dotted path under the node's section, e.g. `model.name`.
        field: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Two node types of one name are linked into one binary.
    #[error("two nodes are named `{name}`: one in `{first}`, one in `{second}`")]
    DuplicateNode {
        /// The name.
        name: String,
        /// The module path of one.
        first: String,
        /// The module path of the other.
        second: String,
    },
}

/// The error for a wrong field of a node's config, for `init` to return: the node stops
/// with the config exit code, not to be restarted, and the message points into the file.
///
/// ```
/// # use mecha10_core::config::*;
/// let error = mecha10_core::invalid_field("range_max", "must be above `range_min` (5)");
/// assert_eq!(error.to_string(), "range_max: must be above `range_min` (5)");
/// ```
pub fn invalid_field(field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::InvalidField {
        field: field.into(),
        message: message.into(),
    }
}

/// `Result` as node code writes it: the error defaults to [`anyhow::Error`], so `?` works on
/// every error a node meets.
pub type Result<T, E = anyhow::Error> = std::result::Result<T, E>;

/// The located config error inside a node's error, if that is what it is: a node that failed
/// this way cannot be helped by a restart.
///
/// It is found anywhere in the error's chain, as a [`mecha10_jsonc::Error`] itself or inside
/// an [`Error::Config`], so that a node's own wrapping (`.context(..)`, a crate's error enum
/// with a `#[source]`) does not turn a config error into a crash to be restarted forever.
pub fn config_error(e: &anyhow::Error) -> Option<&mecha10_jsonc::Error> {
    e.chain().find_map(|cause| {
        if let Some(located) = cause.downcast_ref::<mecha10_jsonc::Error>() {
            return Some(located);
        }
        match cause.downcast_ref::<Error>() {
            Some(Error::Config(c)) => Some(c),
            _ => None,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn located() -> mecha10_jsonc::Error {
        let doc = mecha10_jsonc::Document::parse("c.json", "{\"a\": 1}").unwrap();
        mecha10_jsonc::Error::at(&doc, &mecha10_jsonc::JsonPath::root().key("a"), "bad", None)
    }

    #[test]
    fn config_errors_are_found_however_they_are_wrapped() {
        let plain = anyhow::Error::from(located());
        assert!(config_error(&plain).is_some());
        let core = anyhow::Error::from(Error::Config(located()));
        assert!(config_error(&core).is_some());
        let wrapped = anyhow::Error::from(located()).context("loading the simulation");
        assert!(config_error(&wrapped).is_some());
        let other = anyhow::anyhow!("the camera is unplugged");
        assert!(config_error(&other).is_none());
    }
}
