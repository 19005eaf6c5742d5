//! `models/<name>/config.json`: what a model is and how to feed it.
//!
//! `mecha10 models pull` and `import` write this file; the vision nodes read it.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, ModelFile, Result};

/// The name of the manifest file inside `models/<name>/`.
pub const MANIFEST_FILE: &str = "config.json";
/// The name of the model graph inside `models/<name>/`.
pub const MODEL_FILE: &str = "model.onnx";
/// The name of the int8-quantized graph inside `models/<name>/` (`mecha10 models quantize`).
pub const MODEL_INT8_FILE: &str = "model-int8.onnx";
/// The name of the labels file inside `models/<name>/`: one label a line, in class order.
pub const LABELS_FILE: &str = "labels.txt";
/// The directory under the project root that holds named models.
pub const MODELS_DIR: &str = "models";

/// The manifest of a named model, `models/<name>/config.json`.
///
/// ```json
/// { "task": "classification",
///   "input_size": [224, 224],
///   "preprocessing": { "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225],
///                      "channel_order": "RGB", "resize": "stretch" },
///   "output": "logits",
///   "source": { "url": "https://...", "sha256": "..." } }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelManifest {
    /// What the model does.
    pub task: Task,
    /// The `[width, height]` the model takes, in pixels.
    pub input_size: [u32; 2],
    /// How a frame becomes the model's input; every field has a default.
    #[serde(default)]
    pub preprocessing: Preprocessing,
    /// What the model's first output holds.
    pub output: OutputKind,
    /// Where the file came from, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<ModelSource>,
}

/// What a model does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Task {
    /// One label for the whole frame.
    Classification,
    /// Labelled boxes.
    Detection,
}

impl Task {
    /// `classification` or `detection`, as the manifest spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            Task::Classification => "classification",
            Task::Detection => "detection",
        }
    }
}

/// What a model's first output holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OutputKind {
    /// `[1, C]` class probabilities (already softmaxed).
    Probabilities,
    /// `[1, C]` raw class scores; softmax gives confidences.
    Logits,
    /// `[1, 4 + C, N]`: per anchor `cx, cy, w, h` in input pixels, then `C` class scores.
    Yolov8,
}

impl OutputKind {
    /// `probabilities`, `logits` or `yolov8`, as the manifest spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            OutputKind::Probabilities => "probabilities",
            OutputKind::Logits => "logits",
            OutputKind::Yolov8 => "yolov8",
        }
    }
}

/// Where a model file came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSource {
    /// The address it was downloaded from, or where an imported file came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub url: Option<String>,
    /// Lowercase hex SHA-256 of the file as we have it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sha256: Option<String>,
}

/// How a frame becomes the model's input. Unset fields take their defaults.
///
/// Pixels are first scaled to `0..1`, then `(x - mean) / std` per channel.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preprocessing {
    /// Per-channel mean, in the model's channel order; default `[0, 0, 0]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<[f32; 3]>,
    /// Per-channel standard deviation, in the model's channel order; default `[1, 1, 1]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<[f32; 3]>,
    /// The channel order the model takes; default `RGB`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel_order: Option<ChannelOrder>,
    /// How the frame is fitted to the input size; default `stretch` for classification,
    /// `letterbox` for detection.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resize: Option<ResizeMode>,
}

impl Preprocessing {
    /// Fields set in `self` win; the rest come from `base`.
    pub fn or(&self, base: &Preprocessing) -> Preprocessing {
        Preprocessing {
            mean: self.mean.or(base.mean),
            std: self.std.or(base.std),
            channel_order: self.channel_order.or(base.channel_order),
            resize: self.resize.or(base.resize),
        }
    }
}

/// The order of the three colour planes in the model's input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ChannelOrder {
    /// Red, green, blue.
    #[default]
    #[serde(rename = "RGB")]
    Rgb,
    /// Blue, green, red (OpenCV-trained models).
    #[serde(rename = "BGR")]
    Bgr,
}

/// How a frame is fitted to the model's input size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResizeMode {
    /// Resize each axis independently to the input size (bilinear).
    Stretch,
    /// Keep the aspect ratio, centre, and pad with gray 114 as YOLOv8 does.
    Letterbox,
}

impl ModelManifest {
    /// Parses a manifest from its text; `name` is what errors call the file.
    pub fn parse(name: &str, text: &str) -> Result<ModelManifest> {
        let document = mecha10_jsonc::Document::parse(name, text)
            .map_err(|error| Error::Manifest(Box::new(error)))?;
        Self::from_document(&document)
    }

    /// Reads `path`. `shown` is the path errors name (relative to the project root), `hint`
    /// says how to get the file.
    pub fn read(path: &Path, shown: &Path, hint: &str) -> Result<ModelManifest> {
        let text = match std::fs::read_to_string(path) {
            Ok(text) => text,
            Err(source) if source.kind() == std::io::ErrorKind::NotFound => {
                return Err(Error::NotFound {
                    field: "model",
                    file: ModelFile::Manifest,
                    path: shown.to_path_buf(),
                    hint: hint.to_string(),
                })
            }
            Err(source) => {
                return Err(Error::Unreadable {
                    field: "model",
                    file: ModelFile::Manifest,
                    path: shown.to_path_buf(),
                    source,
                    hint: hint.to_string(),
                })
            }
        };
        Self::parse(&shown.display().to_string(), &text)
    }

    fn from_document(document: &mecha10_jsonc::Document) -> Result<ModelManifest> {
        let manifest: ModelManifest = document
            .deserialize()
            .map_err(|error| Error::Manifest(Box::new(error)))?;
        let root = mecha10_jsonc::JsonPath::root();
        let invalid = |path: mecha10_jsonc::JsonPath, message: String| {
            Error::Manifest(Box::new(mecha10_jsonc::Error::at(
                document, &path, message, None,
            )))
        };
        if let Some(message) = check_input_size(manifest.input_size) {
            return Err(invalid(root.key("input_size"), message));
        }
        if let Some(message) = manifest.preprocessing.check() {
            return Err(invalid(root.key("preprocessing"), message));
        }
        let fits = match manifest.task {
            Task::Classification => manifest.output != OutputKind::Yolov8,
            Task::Detection => manifest.output == OutputKind::Yolov8,
        };
        if !fits {
            return Err(invalid(
                root.key("output"),
                format!(
                    "output `{}` does not fit task `{}`; classification takes `probabilities` or `logits`, detection takes `yolov8`",
                    manifest.output.as_str(),
                    manifest.task.as_str()
                ),
            ));
        }
        Ok(manifest)
    }

    /// The manifest as pretty JSON, as `mecha10 models` writes it.
    pub fn to_json_pretty(&self) -> String {
        // A struct of plain fields always serializes.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// Largest input side accepted, so a typo cannot ask for gigabytes of tensor.
pub(crate) const MAX_INPUT_SIDE: u32 = 8192;

/// Why `size` is not a usable input size, if it is not.
pub(crate) fn check_input_size(size: [u32; 2]) -> Option<String> {
    let ok = (1..=MAX_INPUT_SIDE).contains(&size[0]) && (1..=MAX_INPUT_SIDE).contains(&size[1]);
    (!ok).then(|| {
        format!(
            "input_size [{}, {}] must be [width, height], each 1 to {MAX_INPUT_SIDE}",
            size[0], size[1]
        )
    })
}

impl Preprocessing {
    /// Why these values cannot be used, if they cannot.
    pub(crate) fn check(&self) -> Option<String> {
        if let Some(std) = self.std {
            if std.iter().any(|s| !s.is_finite() || *s <= 0.0) {
                return Some(format!(
                    "preprocessing.std {std:?} must be three positive numbers"
                ));
            }
        }
        if let Some(mean) = self.mean {
            if mean.iter().any(|m| !m.is_finite()) {
                return Some(format!(
                    "preprocessing.mean {mean:?} must be three finite numbers"
                ));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_manifest_round_trips() {
        let text = r#"{ "task": "classification", "input_size": [224, 224],
            "preprocessing": { "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225],
                               "channel_order": "RGB", "resize": "stretch" },
            "output": "probabilities",
            "source": { "url": "https://example.com/m.onnx", "sha256": "ab12" } }"#;
        let manifest = ModelManifest::parse("config.json", text).unwrap();
        assert_eq!(manifest.task, Task::Classification);
        assert_eq!(manifest.preprocessing.resize, Some(ResizeMode::Stretch));
        assert_eq!(
            manifest.preprocessing.channel_order,
            Some(ChannelOrder::Rgb)
        );
        let again = ModelManifest::parse("again", &manifest.to_json_pretty()).unwrap();
        assert_eq!(again, manifest);
    }

    #[test]
    fn preprocessing_and_source_are_optional() {
        let text = r#"// comments are fine
            { "task": "detection", "input_size": [640, 640], "output": "yolov8" }"#;
        let manifest = ModelManifest::parse("config.json", text).unwrap();
        assert_eq!(manifest.preprocessing, Preprocessing::default());
        assert_eq!(manifest.source, None);
    }

    #[test]
    fn an_unknown_field_is_located() {
        let text =
            "{ \"task\": \"detection\",\n  \"input_sise\": [640, 640], \"output\": \"yolov8\" }";
        let error = ModelManifest::parse("models/y/config.json", text).unwrap_err();
        let shown = error.to_string();
        assert!(shown.contains("models/y/config.json:2:"), "{shown}");
        assert_eq!(error.field(), Some("model"));
    }

    #[test]
    fn output_must_fit_task() {
        let text = r#"{ "task": "detection", "input_size": [640, 640], "output": "logits" }"#;
        let shown = ModelManifest::parse("c.json", text)
            .unwrap_err()
            .to_string();
        assert!(shown.contains("does not fit task `detection`"), "{shown}");
    }

    #[test]
    fn zero_std_and_zero_size_are_refused() {
        let text = r#"{ "task": "classification", "input_size": [224, 224], "output": "logits",
            "preprocessing": { "std": [0.2, 0, 0.2] } }"#;
        let shown = ModelManifest::parse("c.json", text)
            .unwrap_err()
            .to_string();
        assert!(shown.contains("three positive numbers"), "{shown}");
        let text = r#"{ "task": "classification", "input_size": [0, 224], "output": "logits" }"#;
        let shown = ModelManifest::parse("c.json", text)
            .unwrap_err()
            .to_string();
        assert!(shown.contains("each 1 to 8192"), "{shown}");
    }
}
