//! Errors of reading a project's files.

/// What can go wrong reading a project's files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A JSON file of the project is wrong (names file, line:column and field).
    #[error(transparent)]
    File(#[from] mecha10_jsonc::Error),
    /// A custom node's crate cannot be read as one.
    #[error("{message}")]
    NodeCrate {
        /// What is wrong, naming the node or the manifest.
        message: String,
        /// What to do about it.
        hint: Option<String>,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
