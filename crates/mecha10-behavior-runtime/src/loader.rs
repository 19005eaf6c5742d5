//! [`BehaviorLoader`]: behavior files in, ready-to-tick trees out.

use std::path::{Path, PathBuf};

use mecha10_jsonc::Document;

use crate::behavior::BoxedBehavior;
use crate::build::Builder;
use crate::error::LoadError;
use crate::parse::parse_file;
use crate::registry::NodeRegistry;
use crate::spec::BehaviorSpec;
use crate::tree::BehaviorTree;

/// Loads behavior files with the actions of a [`NodeRegistry`].
///
/// ```
/// use mecha10_behavior_runtime::{register_builtin_actions, BehaviorLoader, NodeRegistry};
///
/// let mut registry = NodeRegistry::new();
/// register_builtin_actions(&mut registry);
/// let loader = BehaviorLoader::new(registry).behaviors_dir("behaviors");
/// assert_eq!(loader.behavior_path("idle_wander"), std::path::Path::new("behaviors/idle_wander.json"));
/// ```
///
/// Subtrees (`{"type": "subtree", "behavior": "avoid"}`) are looked up beside the file
/// that names them; for text given to [`load_from_str`](BehaviorLoader::load_from_str),
/// in the [`behaviors_dir`](BehaviorLoader::behaviors_dir) (the current directory unless
/// set).
#[derive(Debug, Clone)]
pub struct BehaviorLoader {
    registry: NodeRegistry,
    behaviors_dir: PathBuf,
}

impl BehaviorLoader {
    /// A loader for the actions in `registry`.
    pub fn new(registry: NodeRegistry) -> Self {
        Self {
            registry,
            behaviors_dir: PathBuf::from("."),
        }
    }

    /// Where subtrees of text loaded with [`load_from_str`](BehaviorLoader::load_from_str)
    /// are looked up.
    #[must_use]
    pub fn behaviors_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.behaviors_dir = dir.into();
        self
    }

    /// The actions this loader knows.
    pub fn registry(&self) -> &NodeRegistry {
        &self.registry
    }

    /// Loads the behavior file at `path`.
    pub fn load_from_file(&self, path: impl AsRef<Path>) -> Result<BoxedBehavior, LoadError> {
        Ok(Box::new(self.load_tree_from_file(path)?))
    }

    /// Loads behavior text; `name` names it in errors (and is the behavior's name if the
    /// text has none).
    pub fn load_from_str(&self, name: &str, text: &str) -> Result<BoxedBehavior, LoadError> {
        Ok(Box::new(self.load_tree_from_str(name, text)?))
    }

    /// Like [`load_from_file`](BehaviorLoader::load_from_file), keeping the concrete
    /// [`BehaviorTree`] (for snapshots, outlines and the allocation-free tick).
    pub fn load_tree_from_file(&self, path: impl AsRef<Path>) -> Result<BehaviorTree, LoadError> {
        let path = path.as_ref();
        let doc = Document::read(path).map_err(|e| LoadError::Invalid(vec![e]))?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        self.build(&doc, Some(path), dir, &stem)
    }

    /// Like [`load_from_str`](BehaviorLoader::load_from_str), keeping the concrete
    /// [`BehaviorTree`].
    pub fn load_tree_from_str(&self, name: &str, text: &str) -> Result<BehaviorTree, LoadError> {
        let doc = Document::parse(name, text).map_err(|e| LoadError::Invalid(vec![e]))?;
        let stem = Path::new(name)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        self.build(&doc, None, &self.behaviors_dir, &stem)
    }

    /// The file of the behavior called `name` in the behaviors directory:
    /// `<behaviors_dir>/<name>.json` (`name` may already end in `.json`).
    pub fn behavior_path(&self, name: &str) -> PathBuf {
        if name.ends_with(".json") {
            self.behaviors_dir.join(name)
        } else {
            self.behaviors_dir.join(format!("{name}.json"))
        }
    }

    /// The behaviors in the behaviors directory (its `.json` files, without the extension),
    /// sorted.
    pub fn behavior_names(&self) -> Vec<String> {
        crate::build::behavior_names(&self.behaviors_dir)
    }

    /// Every `*.json` entry of the behaviors directory, files or not, without the
    /// extension, sorted.
    pub(crate) fn behavior_entries(&self) -> Vec<String> {
        crate::build::behavior_entries(&self.behaviors_dir)
    }

    /// Loads the behavior called `name` from the behaviors directory; a name that has no
    /// file is an error with the names that do exist and the closest of them.
    pub fn load_tree_by_name(&self, name: &str) -> Result<BehaviorTree, LoadError> {
        let path = self.behavior_path(name);
        match mecha10_core::config::file_exists(Path::new(""), &path) {
            Ok(true) => return self.load_tree_from_file(&path),
            Ok(false) => {}
            Err(e) => {
                let file = path.display().to_string();
                let message = e.to_string();
                let message = message
                    .strip_prefix(&format!("{file}: "))
                    .unwrap_or(&message)
                    .to_string();
                return Err(LoadError::Invalid(vec![mecha10_jsonc::Error::in_file(
                    file, message, None,
                )]));
            }
        }
        let names = self.behavior_names();
        let wanted = name.strip_suffix(".json").unwrap_or(name);
        let mut message = format!("no behavior `{name}` in {}", self.behaviors_dir.display());
        if let Some(guess) = mecha10_jsonc::suggest(wanted, names.iter().map(String::as_str)) {
            message.push_str(&format!("; did you mean `{guess}`?"));
        }
        let hint = if names.is_empty() {
            format!("{} holds no behavior files", self.behaviors_dir.display())
        } else {
            format!("behaviors there: {}", names.join(", "))
        };
        let file = path.display().to_string();
        Err(LoadError::Invalid(vec![mecha10_jsonc::Error::in_file(
            file,
            message,
            Some(hint),
        )]))
    }

    /// Every mistake in the behavior file at `path` (and the subtrees it uses); empty when
    /// it loads.
    pub fn validate_file(&self, path: impl AsRef<Path>) -> Vec<mecha10_jsonc::Error> {
        match self.load_tree_from_file(path) {
            Ok(_) => Vec::new(),
            Err(e) => e.into_errors(),
        }
    }

    fn build(
        &self,
        doc: &Document,
        file: Option<&Path>,
        dir: &Path,
        stem: &str,
    ) -> Result<BehaviorTree, LoadError> {
        let builder = Builder::new(&self.registry);
        let mut errors = Vec::new();
        let Some(parsed) = parse_file(doc, builder.actions(), &mut errors) else {
            return Err(LoadError::Invalid(errors));
        };
        match builder.build(doc, &parsed, file, dir, stem) {
            Ok(tree) if errors.is_empty() => Ok(tree),
            Ok(_) => Err(LoadError::Invalid(errors)),
            Err(more) => {
                errors.extend(more);
                errors.sort_by_key(|e| {
                    (e.file() != doc.name(), e.file().to_owned(), e.line_column())
                });
                Err(LoadError::Invalid(errors))
            }
        }
    }
}

/// Every mistake in the behavior file at `path` with the actions of `registry`; empty
/// when it loads. What `mecha10 behavior validate` reports.
pub fn validate_file(path: impl AsRef<Path>, registry: &NodeRegistry) -> Vec<mecha10_jsonc::Error> {
    BehaviorLoader::new(registry.clone()).validate_file(path)
}

/// Reads the shape of behavior text without building it: no registry, no subtrees, action
/// configs unchecked. Serializing the result gives text that parses back to the same spec.
pub fn parse_behavior(name: &str, text: &str) -> Result<BehaviorSpec, LoadError> {
    let doc = Document::parse(name, text).map_err(|e| LoadError::Invalid(vec![e]))?;
    let mut errors = Vec::new();
    match parse_file(&doc, &[], &mut errors) {
        Some(parsed) if errors.is_empty() => Ok(parsed.spec),
        _ => Err(LoadError::Invalid(errors)),
    }
}
