//! The one error type of the crate.

use std::path::PathBuf;

/// `Result` with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong resolving, loading or running a model.
///
/// Errors that come from a node's config say which config field they belong to through
/// [`Error::field`], so a node can point at the offending line of its config file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file the model needs does not exist.
    #[error("{}: not found; {hint}", path.display())]
    NotFound {
        /// The node config field it belongs to (see [`Error::field`]).
        field: &'static str,
        /// What the file is: the model, its labels or its manifest.
        file: ModelFile,
        /// The file, as the config names it (relative to the project root where it was).
        path: PathBuf,
        /// How to get it.
        hint: String,
    },
    /// A file the model needs exists but cannot be read.
    #[error("{}: cannot be read: {source}; {hint}", path.display())]
    Unreadable {
        /// The node config field it belongs to (see [`Error::field`]).
        field: &'static str,
        /// What the file is.
        file: ModelFile,
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
        /// How to get a good copy.
        hint: String,
    },
    /// `models/<name>/config.json` is not a valid manifest; the error names file, line and column.
    #[error("{0}")]
    Manifest(Box<mecha10_jsonc::Error>),
    /// The `.onnx` file is not a model the backend can load.
    #[error("{}: not a valid ONNX model: {reason}; {hint}", path.display())]
    CorruptModel {
        /// The node config field it belongs to (see [`Error::field`]).
        field: &'static str,
        /// The model file.
        path: PathBuf,
        /// The backend's reason.
        reason: String,
        /// How to get a good copy.
        hint: String,
    },
    /// The labels file names a different number of classes than the model outputs.
    #[error(
        "{}: has {labels} labels, but {} outputs {classes} classes; one label a line, in class order",
        labels_path.display(), model_path.display()
    )]
    LabelCount {
        /// The node config field it belongs to (see [`Error::field`]).
        field: &'static str,
        /// The labels file.
        labels_path: PathBuf,
        /// The model file.
        model_path: PathBuf,
        /// Lines in the labels file.
        labels: usize,
        /// Classes the model outputs.
        classes: usize,
    },
    /// The model cannot take an input of the configured size (or is not an image model).
    #[error("{}: cannot take input_size {}x{}: {reason}", path.display(), size[0], size[1])]
    InputSize {
        /// The node config field it belongs to (see [`Error::field`]).
        field: &'static str,
        /// The model file.
        path: PathBuf,
        /// The configured `[width, height]`.
        size: [u32; 2],
        /// What the model takes instead.
        reason: String,
    },
    /// A config value is missing, contradicts another or is out of range.
    #[error("{message}")]
    Config {
        /// The config field it belongs to.
        field: &'static str,
        /// One line saying what is wrong and what to write instead.
        message: String,
    },
    /// The model is for another task or output layout than the node that loads it.
    #[error("{}: {message}", path.display())]
    WrongTask {
        /// The node config field it belongs to (see [`Error::field`]).
        field: &'static str,
        /// The manifest or model file.
        path: PathBuf,
        /// What the model is and what the node needs.
        message: String,
    },
    /// The chosen backend cannot be loaded on this machine.
    #[error("{backend} backend unavailable: {reason}")]
    BackendUnavailable {
        /// `tract` or `onnxruntime`.
        backend: &'static str,
        /// Why, including the files looked for.
        reason: String,
        /// The files that were looked for, in order.
        looked_for: Vec<PathBuf>,
    },
    /// Inference failed on a frame.
    #[error("{}: inference failed: {reason}", path.display())]
    Inference {
        /// The model file.
        path: PathBuf,
        /// The backend's reason.
        reason: String,
    },
    /// The model's output is not the layout its manifest declares.
    #[error("{}: {message}", path.display())]
    OutputLayout {
        /// The node config field it belongs to (see [`Error::field`]).
        field: &'static str,
        /// The model file.
        path: PathBuf,
        /// What was expected and what came.
        message: String,
    },
    /// A frame is not `width * height * 3` bytes of RGB8, or is empty.
    #[error("frame of {width}x{height} needs {expected} bytes of RGB8, got {actual}")]
    Frame {
        /// Frame width in pixels.
        width: u32,
        /// Frame height in pixels.
        height: u32,
        /// `width * height * 3`.
        expected: usize,
        /// The buffer's length.
        actual: usize,
    },
}

/// Which of a model's files an error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelFile {
    /// The `.onnx` graph.
    Model,
    /// `labels.txt`.
    Labels,
    /// `config.json` beside a named model.
    Manifest,
}

impl Error {
    /// The node config field this error belongs to, for locating it in the config file as a
    /// config error: `model`, `model_path`, `labels_path`, `input_size`, `preprocessing` or
    /// `backend`. `None` for errors that happen per frame ([`Error::Inference`],
    /// [`Error::Frame`]).
    ///
    /// A model given by name (`"model": {"name": ...}`) is reported at `model` for all of its
    /// files, unless the node config itself set the value at fault (`input_size`, say).
    pub fn field(&self) -> Option<&'static str> {
        match self {
            Error::NotFound { field, .. }
            | Error::Unreadable { field, .. }
            | Error::CorruptModel { field, .. }
            | Error::LabelCount { field, .. }
            | Error::InputSize { field, .. }
            | Error::WrongTask { field, .. }
            | Error::OutputLayout { field, .. }
            | Error::Config { field, .. } => Some(field),
            Error::Manifest(_) => Some("model"),
            Error::BackendUnavailable { .. } => Some("backend"),
            Error::Inference { .. } | Error::Frame { .. } => None,
        }
    }

    /// This error as a config error located in the node's config `document`, at
    /// [`Error::field`] under `node` (the JSON path of the node's settings for the active
    /// environment, say `dev`). Per-frame errors point at `node` itself.
    ///
    /// ```
    /// use mecha10_jsonc::{Document, JsonPath};
    /// use mecha10_vision::{ModelConfig, Task};
    ///
    /// let text = "{\n  \"dev\": {\n    \"model\": { \"name\": \"mobilenet-v2\" }\n  }\n}";
    /// let document = Document::parse("config.json", text).unwrap();
    /// let node = JsonPath::root().key("dev");
    /// let config: ModelConfig = document.deserialize_at(&node).unwrap();
    /// let error = config.resolve(std::path::Path::new("/nonexistent"), Task::Classification);
    /// let located = error.unwrap_err().locate(&document, &node);
    /// assert!(located.to_string().starts_with(
    ///     "config.json:3:14: dev.model: models/mobilenet-v2/model.onnx: not found; run `mecha10 models pull"
    /// ), "{located}");
    /// ```
    pub fn locate(
        &self,
        document: &mecha10_jsonc::Document,
        node: &mecha10_jsonc::JsonPath,
    ) -> mecha10_jsonc::Error {
        let path = match self.field() {
            Some(field) if document.get(&node.clone().key(field)).is_some() => {
                node.clone().key(field)
            }
            _ => node.clone(),
        };
        mecha10_jsonc::Error::at(document, &path, self.to_string(), None)
    }
}
