//! [`SimError`]: what can go wrong building or reporting a simulation.

use std::path::PathBuf;

/// The result type of this crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;

/// Why a simulation could not be built or its results written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A model or environment file is not valid; the error names file, line:column and field.
    #[error(transparent)]
    Config(#[from] mecha10_jsonc::Error),
    /// A built-in model name that does not exist.
    #[error("unknown simulation model `{name}`{}", did_you_mean(.suggestion, crate::loading::BUILTIN_MODELS))]
    UnknownModel {
        /// The name as given.
        name: String,
        /// The closest built-in name, if one is close.
        suggestion: Option<String>,
    },
    /// A built-in environment name that does not exist.
    #[error("unknown simulation environment `{name}`{}", did_you_mean(.suggestion, crate::loading::BUILTIN_ENVIRONMENTS))]
    UnknownEnvironment {
        /// The name as given.
        name: String,
        /// The closest built-in name, if one is close.
        suggestion: Option<String>,
    },
    /// World settings that cannot work, such as a spawn point that does not exist.
    #[error("{0}")]
    InvalidConfig(String),
    /// A file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The trajectory picture could not be encoded.
    #[error("cannot encode the trajectory picture: {0}")]
    Png(#[from] png::EncodingError),
}

/// The closest name, or else the names there are (`@mecha10/simulation-models/` may be left
/// off).
fn did_you_mean(suggestion: &Option<String>, table: &[(&str, &str, &str)]) -> String {
    match suggestion {
        Some(name) => format!("; did you mean `{name}`?"),
        None => {
            let names: Vec<&str> = table.iter().map(|(n, _, _)| *n).collect();
            format!("; the built-in ones are {}", names.join(", "))
        }
    }
}
