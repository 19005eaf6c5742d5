//! What `mecha10 behavior validate` and `mecha10 behavior show` do, as library calls the CLI
//! (and tests) make.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::LoadError;
use crate::loader::BehaviorLoader;

/// The outcome of validating behavior files: each file with its mistakes.
#[derive(Debug, Default)]
pub struct ValidationReport {
    /// Every file checked, in the order asked (all of the behaviors directory: sorted).
    pub files: Vec<FileReport>,
}

/// One file of a [`ValidationReport`].
#[derive(Debug)]
pub struct FileReport {
    /// The file.
    pub path: PathBuf,
    /// Its mistakes (and those of the subtrees it uses); empty when it loads.
    pub errors: Vec<mecha10_jsonc::Error>,
}

impl ValidationReport {
    /// Whether every file loads.
    pub fn is_ok(&self) -> bool {
        self.files.iter().all(|f| f.errors.is_empty())
    }

    /// How many mistakes there are in all.
    pub fn error_count(&self) -> usize {
        self.files.iter().map(|f| f.errors.len()).sum()
    }

    /// The report as the CLI prints it: `ok <file>` for a good file, every mistake rendered
    /// (line, caret, hint) for a bad one, and a summary line.
    pub fn render(&self) -> String {
        let mut out = String::new();
        for file in &self.files {
            if file.errors.is_empty() {
                let _ = writeln!(out, "ok {}", file.path.display());
            }
            for error in &file.errors {
                let _ = writeln!(out, "{}", error.render());
            }
        }
        let bad = self.files.iter().filter(|f| !f.errors.is_empty()).count();
        let _ = match (self.files.len(), bad) {
            (0, _) => writeln!(out, "no behavior files to validate"),
            (n, 0) => writeln!(
                out,
                "{n} behavior file{} valid",
                if n == 1 { "" } else { "s" }
            ),
            (n, bad) => writeln!(
                out,
                "{} error{} in {bad} of {n} behavior file{}",
                self.error_count(),
                if self.error_count() == 1 { "" } else { "s" },
                if n == 1 { "" } else { "s" }
            ),
        };
        out
    }
}

/// Where a `NAME|FILE` argument points: a path if it names an existing file or looks
/// like one (`.json`, or a `/` in it), else a behavior of the behaviors directory.
fn target_path(loader: &BehaviorLoader, target: &str) -> PathBuf {
    let as_path = Path::new(target);
    if as_path.is_file() || target.ends_with(".json") || target.contains('/') {
        as_path.to_owned()
    } else {
        loader.behavior_path(target)
    }
}

/// Validates the behaviors named by `targets` (names in the behaviors directory, or file
/// paths); every behavior of the behaviors directory when `targets` is empty, and every
/// entry there named `*.json` that is not a file, as a mistake (a directory, a link to
/// nothing or to itself).
pub fn validate_behaviors(loader: &BehaviorLoader, targets: &[&str]) -> ValidationReport {
    let paths: Vec<PathBuf> = if targets.is_empty() {
        loader
            .behavior_entries()
            .iter()
            .map(|n| loader.behavior_path(n))
            .collect()
    } else {
        targets.iter().map(|t| target_path(loader, t)).collect()
    };
    let files = paths
        .into_iter()
        .map(|path| {
            let errors = if path.is_file() {
                loader.validate_file(&path)
            } else {
                let name = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                match loader.load_tree_by_name(&name) {
                    Ok(_) => Vec::new(),
                    Err(e) => e.into_errors(),
                }
            };
            FileReport { path, errors }
        })
        .collect();
    ValidationReport { files }
}

/// The outline of the behavior `target` (a name or a file), subtrees expanded: what
/// `mecha10 behavior show` prints.
pub fn show_behavior(loader: &BehaviorLoader, target: &str) -> Result<String, LoadError> {
    let path = target_path(loader, target);
    let tree = if path.is_file() {
        loader.load_tree_from_file(&path)?
    } else {
        loader.load_tree_by_name(target)?
    };
    Ok(tree.outline())
}
