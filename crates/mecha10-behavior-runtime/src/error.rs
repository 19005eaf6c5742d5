//! [`LoadError`]: why a behavior file did not load.

use std::fmt;

/// Why a behavior did not load. Every mistake found is kept, each naming its file,
/// line:column and JSON path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// The file (or a subtree file) is missing, not JSON, or not a valid behavior.
    #[error("{}", Rendered(.0))]
    Invalid(Vec<mecha10_jsonc::Error>),
}

impl LoadError {
    /// Every mistake, in file order.
    pub fn errors(&self) -> &[mecha10_jsonc::Error] {
        match self {
            LoadError::Invalid(errors) => errors,
        }
    }

    /// Every mistake, taken out.
    pub fn into_errors(self) -> Vec<mecha10_jsonc::Error> {
        match self {
            LoadError::Invalid(errors) => errors,
        }
    }
}

/// Renders each error with its source line and caret, one after the other.
struct Rendered<'a>(&'a [mecha10_jsonc::Error]);

impl fmt::Display for Rendered<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let count = self.0.len();
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str("\n")?;
            }
            write!(f, "{}", e.render())?;
        }
        if count > 1 {
            write!(f, "\n({count} errors)")?;
        }
        Ok(())
    }
}
