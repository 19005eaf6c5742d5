//! Loading an [`Environment`]: a built-in arena, with a local `environment.json` merged over it.
//!
//! The local file is merged over the built-in one as JSON ([`mecha10_jsonc::Merged`]):
//! objects member by member at every depth; arrays, `spawn_points` and `objects` among them,
//! replaced whole (a list names every spawn point or object there is). The result is decoded
//! once into an [`Environment`] and its values checked ([`Environment::check`]); each
//! mistake is reported in the file that holds it.

use std::path::Path;

use mecha10_jsonc::{Arrays, Document};

use crate::environment::Environment;
use crate::error::{Result, SimError};
use crate::loading;

const PREFIX: &str = "@mecha10/simulation-environments/";

impl Environment {
    /// Names of the built-in environments.
    pub fn builtin_names() -> Vec<&'static str> {
        loading::BUILTIN_ENVIRONMENTS
            .iter()
            .map(|(n, _, _)| *n)
            .collect()
    }

    /// The built-in environment `name`: `basic_arena` or
    /// `@mecha10/simulation-environments/basic_arena`.
    pub fn builtin(name: &str) -> Result<Environment> {
        build(&builtin_doc(name)?, None)
    }

    /// The built-in environment `builtin` with the local file `local` (when given) merged
    /// over it.
    pub fn load(builtin: &str, local: Option<&Path>) -> Result<Environment> {
        let base = builtin_doc(builtin)?;
        match local {
            Some(path) => build(&base, Some(&loading::read(path)?)),
            None => build(&base, None),
        }
    }

    /// The built-in environment `builtin` with an already parsed local `environment.json`
    /// merged over it.
    pub fn with_overrides(builtin: &str, local: &Document) -> Result<Environment> {
        build(&builtin_doc(builtin)?, Some(local))
    }
}

fn builtin_doc(name: &str) -> Result<Document> {
    loading::builtin(
        loading::BUILTIN_ENVIRONMENTS,
        PREFIX,
        name,
        |name, suggestion| SimError::UnknownEnvironment { name, suggestion },
    )
}

fn build(base: &Document, local: Option<&Document>) -> Result<Environment> {
    loading::decode(base, local, |_| Arrays::Replace, Environment::check)
}

#[cfg(test)]
mod tests;
