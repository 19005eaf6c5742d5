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
    /// A framework node's config, or a file it names, is wrong: found by the same checks the
    /// node runs when it starts.
    #[error("{}", node_check_message(node, *environment, error))]
    NodeCheck {
        /// The node, as `mecha10.json` names it.
        node: String,
        /// The environment checked.
        environment: mecha10_core::config::Environment,
        /// What the check found; a located config error where there is one.
        #[source]
        error: mecha10_nodes::PreflightError,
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

fn node_check_message(
    node: &str,
    environment: mecha10_core::config::Environment,
    error: &mecha10_nodes::PreflightError,
) -> String {
    match error.located() {
        // The located error names its file and field; which node it is about is in the file
        // name, and the environment in the field's path.
        Some(located) => located.to_string(),
        None => format!("{node} ({environment}): {error:#}"),
    }
}

impl From<mecha10_project::Error> for Error {
    fn from(e: mecha10_project::Error) -> Error {
        match e {
            mecha10_project::Error::File(located) => Error::File(located),
            mecha10_project::Error::NodeCrate { message, hint } => Error::Plan { message, hint },
            other => Error::Plan {
                message: other.to_string(),
                hint: None,
            },
        }
    }
}

impl Error {
    /// The located config error this error is or carries, if any.
    pub fn located(&self) -> Option<&mecha10_jsonc::Error> {
        match self {
            Error::File(f) | Error::Core(mecha10_core::Error::Config(f)) => Some(f),
            Error::NodeCheck { error, .. } => error.located(),
            _ => None,
        }
    }

    /// The hint to print after the error, if any.
    pub fn hint(&self) -> Option<&str> {
        match self {
            Error::Plan { hint, .. } => hint.as_deref(),
            _ => self.located().and_then(mecha10_jsonc::Error::hint),
        }
    }

    pub(crate) fn io(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> Error {
        let context = context.into();
        move |source| Error::Io { context, source }
    }
}

/// `Result` with the runtime's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
