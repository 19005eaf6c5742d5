//! The model part of a vision node's config, and resolving it to files on disk.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::backend::built_engine;
use crate::error::{Error, ModelFile, Result};
use crate::manifest::{
    check_input_size, ModelManifest, OutputKind, Preprocessing, ResizeMode, Task, LABELS_FILE,
    MANIFEST_FILE, MODELS_DIR, MODEL_FILE, MODEL_INT8_FILE,
};

/// The fields of a vision node's config that choose its model, in either form:
///
/// - by name: `"model": { "name": "mobilenet-v2" }`, from `models/<name>/` under the project
///   root (`model.onnx`, `labels.txt`, `config.json`);
/// - custom: `"model_path"`, `"labels_path"`, `"input_size"` and optionally `"preprocessing"`.
///
/// `input_size` and `preprocessing` may also be given with a named model, overriding its
/// manifest field by field. `backend` picks the inference engine in both forms.
///
/// A node's config struct can hold it as `#[serde(flatten)] model: ModelConfig` and keep
/// `#[serde(deny_unknown_fields)]` on itself: a typo at either level is still refused.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// A model from `models/<name>/`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelRef>,
    /// A custom `.onnx` file, relative to the project root or absolute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_path: Option<PathBuf>,
    /// A custom labels file (one label a line, in class order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub labels_path: Option<PathBuf>,
    /// `[width, height]` of the model's input, in pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_size: Option<[u32; 2]>,
    /// How a frame becomes the model's input.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preprocessing: Option<Preprocessing>,
    /// The inference engine; default `auto` (tract in a build with it, else onnxruntime).
    #[serde(default)]
    pub backend: BackendKind,
}

/// `"model": { "name": ..., "use_int8": ... }`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelRef {
    /// The directory name under `models/`.
    pub name: String,
    /// Load `model-int8.onnx` (written by `mecha10 models quantize`) instead of `model.onnx`.
    #[serde(default)]
    pub use_int8: bool,
}

/// Which inference engine runs the model.
///
/// The default is `auto` rather than one engine, because the engines a build has are its
/// cargo features while a project's config files are shared: `mecha10 add` writes `auto`, and
/// the same file runs on tract where mecha10 was installed with `--features tract` and on
/// onnxruntime elsewhere.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// tract when this build has it (cargo feature `tract`), else onnxruntime: see
    /// [`BackendKind::engine`].
    #[default]
    Auto,
    /// `tract-onnx`: pure Rust; only in a build with the cargo feature `tract`.
    Tract,
    /// ONNX Runtime, loaded at run time from the project's `.venv` or `ORT_DYLIB_PATH`
    /// (cargo feature `onnxruntime`, on by default).
    Onnxruntime,
}

impl BackendKind {
    /// `auto`, `tract` or `onnxruntime`, as config spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            BackendKind::Auto => "auto",
            BackendKind::Tract => "tract",
            BackendKind::Onnxruntime => "onnxruntime",
        }
    }

    /// The engine this value runs on in this build: `auto` is tract when the build has it,
    /// else onnxruntime; the others are themselves.
    pub const fn engine(self) -> BackendKind {
        match self {
            BackendKind::Auto if cfg!(feature = "tract") => BackendKind::Tract,
            BackendKind::Auto => BackendKind::Onnxruntime,
            engine => engine,
        }
    }

    /// Whether this build can run this value: its engine's cargo feature was compiled in.
    pub const fn is_built(self) -> bool {
        match self {
            BackendKind::Auto => cfg!(feature = "tract") || cfg!(feature = "onnxruntime"),
            BackendKind::Tract => cfg!(feature = "tract"),
            BackendKind::Onnxruntime => cfg!(feature = "onnxruntime"),
        }
    }
}

/// A model config checked against the disk: the files exist, labels and manifest are read.
///
/// The graph itself is only opened by a backend ([`crate::load_backend`]); a [`Classifier`]
/// or [`Detector`] then checks it against the labels and input size.
///
/// [`Classifier`]: crate::Classifier
/// [`Detector`]: crate::Detector
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedModel {
    /// The `.onnx` file, joined to the project root.
    pub model_path: PathBuf,
    /// The `.onnx` file as errors show it (as the config names it).
    pub model_shown: PathBuf,
    /// The labels file as errors show it.
    pub labels_shown: PathBuf,
    /// The labels, one per class, in class order.
    pub labels: Vec<String>,
    /// What the model does.
    pub task: Task,
    /// `[width, height]` of the model's input.
    pub input_size: [u32; 2],
    /// Preprocessing with every default filled in.
    pub preprocessing: PreprocessSpec,
    /// The output layout; `None` for a custom classifier, whose output is read as
    /// probabilities when it already sums to one and as logits otherwise.
    pub output: Option<OutputKind>,
    /// The engine to run it on, as the config names it; one this build has
    /// ([`BackendKind::is_built`]).
    pub backend: BackendKind,
    /// How to get or fix the model, for errors found later.
    pub hint: String,
    /// Whether the model came from `model_path` (custom form), for [`Error::field`].
    pub custom: bool,
    /// Whether `input_size` was set in the node config (rather than the manifest).
    pub input_size_from_config: bool,
}

impl ResolvedModel {
    /// The config field a problem with the model file belongs to.
    pub(crate) fn model_field(&self) -> &'static str {
        if self.custom {
            "model_path"
        } else {
            "model"
        }
    }

    /// The config field a problem with the labels belongs to.
    pub(crate) fn labels_field(&self) -> &'static str {
        if self.custom {
            "labels_path"
        } else {
            "model"
        }
    }

    /// The config field a problem with the input size belongs to.
    pub(crate) fn input_size_field(&self) -> &'static str {
        if self.input_size_from_config || self.custom {
            "input_size"
        } else {
            "model"
        }
    }
}

/// Preprocessing with every default filled in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreprocessSpec {
    /// `[width, height]` of the model's input.
    pub input_size: [u32; 2],
    /// Per-channel mean, in the model's channel order.
    pub mean: [f32; 3],
    /// Per-channel standard deviation, in the model's channel order.
    pub std: [f32; 3],
    /// The channel order the model takes.
    pub channel_order: crate::manifest::ChannelOrder,
    /// How the frame is fitted to the input size.
    pub resize: ResizeMode,
}

impl PreprocessSpec {
    /// Fills in the defaults of `preprocessing` for a model of `task`.
    pub fn new(input_size: [u32; 2], preprocessing: &Preprocessing, task: Task) -> PreprocessSpec {
        PreprocessSpec {
            input_size,
            mean: preprocessing.mean.unwrap_or([0.0; 3]),
            std: preprocessing.std.unwrap_or([1.0; 3]),
            channel_order: preprocessing.channel_order.unwrap_or_default(),
            resize: preprocessing.resize.unwrap_or(match task {
                Task::Classification => ResizeMode::Stretch,
                Task::Detection => ResizeMode::Letterbox,
            }),
        }
    }
}

/// How to get a named model, for error messages.
pub fn named_model_hint(name: &str) -> String {
    format!("run `mecha10 models pull {name}`, or `mecha10 models import {name} FILE`")
}

impl ModelConfig {
    /// Checks this config against the files under `project_root`, for a node doing `task`.
    ///
    /// Every error names the file at fault and says how to get the model; [`Error::field`]
    /// names the config field to point at.
    pub fn resolve(&self, project_root: &Path, task: Task) -> Result<ResolvedModel> {
        // First, as the other checks of the config's own values: an engine this build lacks
        // is the config's mistake whatever the files hold.
        built_engine(self.backend)?;
        if let Some(size) = self.input_size {
            if let Some(message) = check_input_size(size) {
                return Err(Error::Config {
                    field: "input_size",
                    message,
                });
            }
        }
        if let Some(message) = self.preprocessing.as_ref().and_then(Preprocessing::check) {
            return Err(Error::Config {
                field: "preprocessing",
                message,
            });
        }
        match (&self.model, &self.model_path) {
            (Some(_), Some(_)) => Err(Error::Config {
                field: "model_path",
                message: "give either `model` (a model under models/) or `model_path`, not both"
                    .to_string(),
            }),
            (None, None) => Err(Error::Config {
                field: "model",
                message: "no model: set `\"model\": { \"name\": \"...\" }` or `model_path`, `labels_path` and `input_size`".to_string(),
            }),
            (Some(named), None) => self.resolve_named(named, project_root, task),
            (None, Some(path)) => self.resolve_custom(path, project_root, task),
        }
    }

    fn resolve_named(
        &self,
        named: &ModelRef,
        project_root: &Path,
        task: Task,
    ) -> Result<ResolvedModel> {
        let name = named.name.as_str();
        let plain = !name.is_empty()
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
            && !name.starts_with('.');
        if !plain {
            return Err(Error::Config {
                field: "model",
                message: format!(
                    "model name `{name}` must be a directory name under models/ (letters, digits, `-`, `_`, `.`)"
                ),
            });
        }
        let hint = named_model_hint(name);
        let dir = Path::new(MODELS_DIR).join(name);
        let model_file = if named.use_int8 {
            MODEL_INT8_FILE
        } else {
            MODEL_FILE
        };
        let model_shown = dir.join(model_file);
        let model_hint = if named.use_int8 {
            format!("run `mecha10 models quantize {name}`, or set `use_int8` to false")
        } else {
            hint.clone()
        };
        check_file(
            project_root,
            &model_shown,
            ModelFile::Model,
            "model",
            &model_hint,
        )?;
        let manifest_shown = dir.join(MANIFEST_FILE);
        let manifest =
            ModelManifest::read(&project_root.join(&manifest_shown), &manifest_shown, &hint)?;
        if manifest.task != task {
            return Err(Error::WrongTask {
                field: "model",
                path: manifest_shown,
                message: format!(
                    "is a {} model, but this node needs a {} model",
                    manifest.task.as_str(),
                    task.as_str()
                ),
            });
        }
        let labels_shown = dir.join(LABELS_FILE);
        let labels = read_labels(project_root, &labels_shown, "model", &hint)?;
        let preprocessing = self
            .preprocessing
            .clone()
            .unwrap_or_default()
            .or(&manifest.preprocessing);
        let input_size = self.input_size.unwrap_or(manifest.input_size);
        Ok(ResolvedModel {
            model_path: project_root.join(&model_shown),
            model_shown,
            labels_shown,
            labels,
            task,
            input_size,
            preprocessing: PreprocessSpec::new(input_size, &preprocessing, task),
            output: Some(manifest.output),
            backend: self.backend,
            hint,
            custom: false,
            input_size_from_config: self.input_size.is_some(),
        })
    }

    fn resolve_custom(
        &self,
        model_path: &Path,
        project_root: &Path,
        task: Task,
    ) -> Result<ResolvedModel> {
        let hint = "check `model_path` in the node's config, or download the model (see docs/AI_GUIDE.md, \"Using Custom ML Models\")".to_string();
        check_file(
            project_root,
            model_path,
            ModelFile::Model,
            "model_path",
            &hint,
        )?;
        let Some(labels_path) = &self.labels_path else {
            return Err(Error::Config {
                field: "model_path",
                message:
                    "a custom `model_path` needs `labels_path`: one label a line, in class order"
                        .to_string(),
            });
        };
        let labels_hint =
            "check `labels_path` in the node's config: one label a line, in class order";
        let labels = read_labels(project_root, labels_path, "labels_path", labels_hint)?;
        let Some(input_size) = self.input_size else {
            return Err(Error::Config {
                field: "model_path",
                message: "a custom `model_path` needs `input_size`: [width, height] in pixels"
                    .to_string(),
            });
        };
        let preprocessing = self.preprocessing.clone().unwrap_or_default();
        Ok(ResolvedModel {
            model_path: project_root.join(model_path),
            model_shown: model_path.to_path_buf(),
            labels_shown: labels_path.clone(),
            labels,
            task,
            input_size,
            preprocessing: PreprocessSpec::new(input_size, &preprocessing, task),
            output: match task {
                Task::Classification => None,
                Task::Detection => Some(OutputKind::Yolov8),
            },
            backend: self.backend,
            hint,
            custom: true,
            input_size_from_config: true,
        })
    }
}

fn check_file(
    root: &Path,
    shown: &Path,
    file: ModelFile,
    field: &'static str,
    hint: &str,
) -> Result<()> {
    match std::fs::metadata(root.join(shown)) {
        Ok(meta) if meta.is_file() => Ok(()),
        Ok(_) => Err(Error::Unreadable {
            field,
            file,
            path: shown.to_path_buf(),
            source: std::io::Error::other("is a directory, not a file"),
            hint: hint.to_string(),
        }),
        Err(source) if source.kind() == std::io::ErrorKind::NotFound => Err(Error::NotFound {
            field,
            file,
            path: shown.to_path_buf(),
            hint: hint.to_string(),
        }),
        Err(source) => Err(Error::Unreadable {
            field,
            file,
            path: shown.to_path_buf(),
            source,
            hint: hint.to_string(),
        }),
    }
}

/// Reads a labels file: one label a line (`\n` or `\r\n`, a leading BOM ignored),
/// surrounding blanks trimmed, trailing empty lines dropped.
fn read_labels(root: &Path, shown: &Path, field: &'static str, hint: &str) -> Result<Vec<String>> {
    check_file(root, shown, ModelFile::Labels, field, hint)?;
    let text = std::fs::read_to_string(root.join(shown)).map_err(|source| Error::Unreadable {
        field,
        file: ModelFile::Labels,
        path: shown.to_path_buf(),
        source,
        hint: hint.to_string(),
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut labels: Vec<String> = text.lines().map(|l| l.trim().to_string()).collect();
    while labels.last().is_some_and(String::is_empty) {
        labels.pop();
    }
    if labels.is_empty() {
        return Err(Error::Unreadable {
            field,
            file: ModelFile::Labels,
            path: shown.to_path_buf(),
            source: std::io::Error::other("it is empty"),
            hint: hint.to_string(),
        });
    }
    Ok(labels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node's config as the vision nodes write it: its own fields, plus the model's.
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct NodeConfig {
        top_k: u32,
        #[serde(flatten)]
        model: ModelConfig,
    }

    #[test]
    fn a_node_config_can_flatten_the_model_fields_and_still_refuse_typos() {
        let node: NodeConfig = serde_json::from_str(
            r#"{ "top_k": 3, "model": { "name": "mobilenet-v2", "use_int8": true },
                 "backend": "onnxruntime" }"#,
        )
        .unwrap();
        assert_eq!(node.top_k, 3);
        assert_eq!(node.model.backend, BackendKind::Onnxruntime);
        assert_eq!(
            node.model.model,
            Some(ModelRef {
                name: "mobilenet-v2".into(),
                use_int8: true
            })
        );
        let custom: NodeConfig = serde_json::from_str(
            r#"{ "top_k": 1, "model_path": "m.onnx", "labels_path": "l.txt", "input_size": [224, 224],
                 "preprocessing": { "mean": [0.5, 0.5, 0.5], "channel_order": "BGR", "resize": "letterbox" } }"#,
        )
        .unwrap();
        assert_eq!(custom.model.input_size, Some([224, 224]));
        let typo = serde_json::from_str::<NodeConfig>(r#"{ "top_k": 1, "model_pth": "m.onnx" }"#);
        assert!(typo
            .unwrap_err()
            .to_string()
            .contains("unknown field `model_pth`"));
        let nested = serde_json::from_str::<NodeConfig>(
            r#"{ "top_k": 1, "model": { "name": "m", "int8": true } }"#,
        );
        assert!(nested
            .unwrap_err()
            .to_string()
            .contains("unknown field `int8`"));
    }

    #[test]
    fn backend_defaults_to_auto_which_is_tract_only_in_a_build_with_it() {
        let config: ModelConfig = serde_json::from_str(r#"{ "model": { "name": "m" } }"#).unwrap();
        assert_eq!(config.backend, BackendKind::Auto);
        let written = serde_json::to_value(&config).unwrap();
        assert_eq!(written["backend"], "auto");
        assert!(serde_json::from_str::<ModelConfig>(r#"{ "backend": "cuda" }"#).is_err());
        let auto = if cfg!(feature = "tract") {
            BackendKind::Tract
        } else {
            BackendKind::Onnxruntime
        };
        assert_eq!(BackendKind::Auto.engine(), auto);
        assert_eq!(BackendKind::Tract.engine(), BackendKind::Tract);
        assert_eq!(BackendKind::Onnxruntime.engine(), BackendKind::Onnxruntime);
        assert_eq!(BackendKind::Tract.is_built(), cfg!(feature = "tract"));
        assert_eq!(
            BackendKind::Onnxruntime.is_built(),
            cfg!(feature = "onnxruntime")
        );
    }
}
