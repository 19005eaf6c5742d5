//! Loading a [`RobotModel`]: a built-in model, with a local `model.json` merged over it.
//!
//! The local file is merged over the built-in one as JSON ([`mecha10_jsonc::Merged`]):
//! objects member by member at every depth, `sensors.cameras` by camera `name` (a new name
//! adds a camera that starts from the built-in's first camera), every other array replaced
//! whole. The result is decoded once into a [`RobotModel`], whose unknown fields are refused,
//! and its values checked ([`RobotModel::check`]); each mistake is reported in the file that
//! holds it, at its line and column, with a "did you mean" for a misspelt name.

use std::path::Path;

use mecha10_jsonc::{Arrays, Document, JsonPath};

use crate::error::{Result, SimError};
use crate::loading;
use crate::model::RobotModel;

const PREFIX: &str = "@mecha10/simulation-models/";

impl RobotModel {
    /// Names of the built-in models.
    pub fn builtin_names() -> Vec<&'static str> {
        loading::BUILTIN_MODELS.iter().map(|(n, _, _)| *n).collect()
    }

    /// The built-in model `name`: `rover` or `@mecha10/simulation-models/rover`.
    ///
    /// ```
    /// let rover = mecha10_sim::RobotModel::builtin("@mecha10/simulation-models/rover")?;
    /// assert_eq!(rover.physical_properties.dimensions, [0.5, 0.3, 0.2]);
    /// # Ok::<(), mecha10_sim::SimError>(())
    /// ```
    pub fn builtin(name: &str) -> Result<RobotModel> {
        build(&builtin_doc(name)?, None)
    }

    /// The built-in model `builtin` with the local file `local` (when given) merged over it.
    pub fn load(builtin: &str, local: Option<&Path>) -> Result<RobotModel> {
        let base = builtin_doc(builtin)?;
        match local {
            Some(path) => build(&base, Some(&loading::read(path)?)),
            None => build(&base, None),
        }
    }

    /// The built-in model `builtin` with an already parsed local `model.json` merged over it.
    pub fn with_overrides(builtin: &str, local: &Document) -> Result<RobotModel> {
        build(&builtin_doc(builtin)?, Some(local))
    }
}

fn builtin_doc(name: &str) -> Result<Document> {
    loading::builtin(loading::BUILTIN_MODELS, PREFIX, name, |name, suggestion| {
        SimError::UnknownModel { name, suggestion }
    })
}

fn build(base: &Document, local: Option<&Document>) -> Result<RobotModel> {
    loading::decode(base, local, arrays, RobotModel::check)
}

/// Cameras name themselves; the other arrays (`[x, y, z]`, `[width, height]`) are values.
fn arrays(path: &JsonPath) -> Arrays {
    if *path == JsonPath::root().key("sensors").key("cameras") {
        Arrays::MatchBy {
            key: "name",
            noun: "camera",
        }
    } else {
        Arrays::Replace
    }
}

#[cfg(test)]
mod tests;
