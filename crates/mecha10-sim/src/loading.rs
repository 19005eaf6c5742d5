//! What model and environment loading share: the built-in files, name lookup, and validation
//! errors that point into whichever file a bad value came from.

use std::path::Path;

use mecha10_core::bounded::Range;
use mecha10_jsonc::{Document, Error, JsonPath};

use crate::error::{Result, SimError};

/// Built-in models: `(name, display path, JSON text)`.
pub(crate) const BUILTIN_MODELS: &[(&str, &str, &str)] = &[(
    "rover",
    "@mecha10/simulation-models/rover/model.json",
    include_str!("../../../assets/simulation/models/rover/model.json"),
)];

/// Built-in environments: `(name, display path, JSON text)`.
pub(crate) const BUILTIN_ENVIRONMENTS: &[(&str, &str, &str)] = &[(
    "basic_arena",
    "@mecha10/simulation-environments/basic_arena/environment.json",
    include_str!("../../../assets/simulation/environments/basic_arena/environment.json"),
)];

/// The built-in document called `name`, with or without its package prefix
/// (`@mecha10/simulation-models/rover` or `rover`).
pub(crate) fn builtin(
    table: &[(&str, &str, &str)],
    prefix: &str,
    name: &str,
    unknown: impl Fn(String, Option<String>) -> SimError,
) -> Result<Document> {
    let short = name.strip_prefix(prefix).unwrap_or(name).trim_matches('/');
    match table.iter().find(|(n, _, _)| *n == short) {
        Some((_, display, text)) => Ok(Document::parse(*display, *text)?),
        None => {
            let suggestion =
                mecha10_jsonc::suggest(short, table.iter().map(|(n, _, _)| *n)).map(str::to_owned);
            Err(unknown(name.to_owned(), suggestion))
        }
    }
}

/// Reads a local override file.
pub(crate) fn read(path: &Path) -> Result<Document> {
    Ok(Document::read(path)?)
}

/// Reports a value that breaks a rule, in the file it came from.
pub(crate) struct Checker<'a> {
    pub(crate) builtin: &'a Document,
    pub(crate) local: Option<&'a Document>,
}

impl Checker<'_> {
    /// The error for a rule involving the values at `paths` (each relative to its own file):
    /// located at the first of them the local file sets, else at the first in the built-in.
    pub(crate) fn fail(&self, paths: &[JsonPath], message: impl Into<String>) -> SimError {
        let message = message.into();
        for path in paths {
            if let Some(local) = self.local {
                if local.get(path).is_some() {
                    return Error::at(local, path, message, None).into();
                }
            }
        }
        let path = paths.first().cloned().unwrap_or_default();
        Error::at(self.builtin, &path, message, None).into()
    }

    /// `value` must lie in `range` (one of [`mecha10_core::bounded::ranges`], so every
    /// number a model or an environment takes has a documented range).
    pub(crate) fn range(&self, path: &JsonPath, value: f64, range: &Range) -> Result<()> {
        range
            .check(value)
            .map(|_| ())
            .map_err(|why| self.fail(std::slice::from_ref(path), why))
    }

    /// `value` must lie in `lo..=hi` of `noun` (an angle, a count: limits of one field).
    pub(crate) fn within(
        &self,
        path: &JsonPath,
        value: f64,
        noun: &'static str,
        lo: f64,
        hi: f64,
    ) -> Result<()> {
        self.range(path, value, &Range::new(noun, lo, hi))
    }
}

/// Overwrites `slot` when the patch sets a value.
pub(crate) fn set<T>(slot: &mut T, value: Option<T>) {
    if let Some(value) = value {
        *slot = value;
    }
}
