//! Errors of the runtime.

/// What can go wrong running a project.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Not inside a Mecha10 project.
    #[error("not a Mecha10 project: {0}")]
    NotAProject(String),
    /// A file of the project is wrong (names file, line:column and field).
    #[error(transparent)]
    File(#[from] mecha10_jsonc::Error),
    /// A node-level error from the node API.
    #[error(transparent)]
    Core(#[from] mecha10_core::Error),
    /// The project asks for something that does not exist.
    #[error("{message}")]
    Plan {
        /// What is wrong.
        message: String,
        /// What to do about it.
        hint: Option<String>,
    },
    /// Building the project's node crates failed.
    #[error("build failed: {0}")]
    Build(String),
    /// Operating-system trouble: spawning, files, signals.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// The hint to print after the error, if any.
    pub fn hint(&self) -> Option<&str> {
        match self {
            Error::Plan { hint, .. } => hint.as_deref(),
            Error::File(e) => e.hint(),
            Error::Core(mecha10_core::Error::Config(e)) => e.hint(),
            _ => None,
        }
    }

    pub(crate) fn io(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> Error {
        let context = context.into();
        move |source| Error::Io { context, source }
    }
}

/// `Result` with the runtime's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
