//! What model and environment loading share: the built-in files, name lookup, the merge of a
//! local file over a built-in one, and the rules a decoded value keeps.

use std::path::Path;

use mecha10_core::bounded::Range;
use mecha10_jsonc::{Arrays, Document, JsonPath, Merged};
use serde::de::DeserializeOwned;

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

/// `local` merged over `builtin` as JSON (arrays as `arrays` says), decoded once into `T`,
/// then held to `check`: a mistake of either kind is reported in the file that holds it.
pub(crate) fn decode<T: DeserializeOwned>(
    builtin: &Document,
    local: Option<&Document>,
    arrays: fn(&JsonPath) -> Arrays,
    check: fn(&T) -> Checked,
) -> Result<T> {
    let mut merged = Merged::new(builtin);
    if let Some(local) = local {
        merged = merged.over(local, arrays)?;
    }
    let value: T = merged.deserialize()?;
    match check(&value) {
        Ok(()) => Ok(value),
        Err(invalid) => {
            let at = merged.latest(&invalid.fields).cloned().unwrap_or_default();
            Err(merged.error_at(&at, invalid.message, None).into())
        }
    }
}

/// Whether a value keeps its rules.
pub(crate) type Checked = std::result::Result<(), Invalid>;

/// A value that breaks a rule: the fields involved (paths in the merged value) and why. It
/// is reported at the first of them that the local file sets, else in the built-in file.
#[derive(Debug)]
pub(crate) struct Invalid {
    fields: Vec<JsonPath>,
    message: String,
}

impl Invalid {
    pub(crate) fn new(fields: Vec<JsonPath>, message: impl Into<String>) -> Invalid {
        Invalid {
            fields,
            message: message.into(),
        }
    }
}

/// The fields of one object, at a path in the merged value, for checking their values.
pub(crate) struct Fields(JsonPath);

impl Fields {
    /// The object at the top level member `name`.
    pub(crate) fn top(name: &str) -> Fields {
        Fields(JsonPath::root().key(name))
    }

    /// The object at `path`.
    pub(crate) fn at(path: JsonPath) -> Fields {
        Fields(path)
    }

    /// The object in member `name` of this one.
    pub(crate) fn object(&self, name: &str) -> Fields {
        Fields(self.path(name))
    }

    /// The path of member `name`.
    pub(crate) fn path(&self, name: &str) -> JsonPath {
        self.0.clone().key(name)
    }

    /// Member `name` must lie in `range` (one of [`mecha10_core::bounded::ranges`], or a
    /// field's own limits: every number a model or an environment takes has a documented
    /// range).
    pub(crate) fn range(&self, name: &str, value: f64, range: &Range) -> Checked {
        range
            .check(value)
            .map(|_| ())
            .map_err(|why| Invalid::new(vec![self.path(name)], why))
    }

    /// Each element of the array member `name` must lie in `range`.
    pub(crate) fn each(
        &self,
        name: &str,
        values: impl IntoIterator<Item = f64>,
        range: &Range,
    ) -> Checked {
        for (i, value) in values.into_iter().enumerate() {
            range
                .check(value)
                .map_err(|why| Invalid::new(vec![self.path(name).index(i)], why))?;
        }
        Ok(())
    }
}
