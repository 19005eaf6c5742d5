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
}

/// `Result` as node code writes it: the error defaults to [`anyhow::Error`], so `?` works on
/// every error a node meets.
pub type Result<T, E = anyhow::Error> = std::result::Result<T, E>;

/// The located config error inside a node's error, if that is what it is: a node that failed
/// this way cannot be helped by a restart.
pub fn config_error(e: &anyhow::Error) -> Option<&mecha10_jsonc::Error> {
    match e.downcast_ref::<Error>() {
        Some(Error::Config(c)) => Some(c),
        _ => None,
    }
}
