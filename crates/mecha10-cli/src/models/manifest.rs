//! `models/<name>/config.json`: what a model takes and gives, read by the vision nodes.
//!
//! ```json
//! { "task": "classification",
//!   "input_size": [224, 224],
//!   "preprocessing": { "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225],
//!                      "channel_order": "RGB", "resize": "stretch" },
//!   "output": "logits",
//!   "source": { "url": "https://...", "sha256": "<hex of the file we have>" } }
//! ```
//!
//! `input_size` is `[width, height]`; `mean` and `std` apply after pixels are scaled to 0..1.

use std::path::Path;

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

/// The manifest's file name inside `models/<name>/`.
pub(crate) const MANIFEST_FILE: &str = "config.json";

/// A model's manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Manifest {
    pub(crate) task: Task,
    pub(crate) input_size: [u32; 2],
    pub(crate) preprocessing: Preprocessing,
    pub(crate) output: OutputLayout,
    pub(crate) source: Source,
}

/// What the model does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Task {
    Classification,
    Detection,
}

/// How a frame becomes the model's input tensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Preprocessing {
    pub(crate) mean: [f64; 3],
    pub(crate) std: [f64; 3],
    pub(crate) channel_order: ChannelOrder,
    pub(crate) resize: Resize,
}

/// The order of the colour channels the model takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub(crate) enum ChannelOrder {
    #[serde(rename = "RGB")]
    #[value(name = "RGB", alias = "rgb")]
    Rgb,
    #[serde(rename = "BGR")]
    #[value(name = "BGR", alias = "bgr")]
    Bgr,
}

/// How a frame is brought to `input_size`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Resize {
    /// Scaled to the input size, ignoring the aspect ratio.
    Stretch,
    /// Scaled to fit, keeping the aspect ratio, and padded.
    Letterbox,
}

/// What the model's output tensor holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub(crate) enum OutputLayout {
    /// One score per class, already a probability distribution.
    Probabilities,
    /// One unnormalised score per class (softmax gives probabilities).
    Logits,
    /// YOLOv8 detections, `[1, 4 + classes, boxes]`.
    Yolov8,
}

/// Where the model file came from and the SHA-256 of the copy in the project.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Source {
    pub(crate) url: String,
    pub(crate) sha256: String,
}

impl Task {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            Task::Classification => "classification",
            Task::Detection => "detection",
        }
    }
}

impl OutputLayout {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            OutputLayout::Probabilities => "probabilities",
            OutputLayout::Logits => "logits",
            OutputLayout::Yolov8 => "yolov8",
        }
    }
}

impl Preprocessing {
    /// One line, in the manifest's own words.
    pub(crate) fn summary(&self) -> String {
        let order = match self.channel_order {
            ChannelOrder::Rgb => "RGB",
            ChannelOrder::Bgr => "BGR",
        };
        let resize = match self.resize {
            Resize::Stretch => "stretch",
            Resize::Letterbox => "letterbox",
        };
        format!(
            "mean {:?}, std {:?}, {order}, resize {resize}",
            self.mean, self.std
        )
    }
}

impl Manifest {
    /// Reads `dir/config.json`.
    pub(crate) fn read(dir: &Path) -> anyhow::Result<Manifest> {
        let document = mecha10_jsonc::Document::read(&dir.join(MANIFEST_FILE))?;
        Ok(document.deserialize()?)
    }

    /// Writes `dir/config.json`.
    pub(crate) fn write(&self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join(MANIFEST_FILE);
        let mut text = serde_json::to_string_pretty(self).context("cannot encode the manifest")?;
        text.push('\n');
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_wire_format_is_the_documented_one() {
        let manifest = Manifest {
            task: Task::Classification,
            input_size: [224, 224],
            preprocessing: Preprocessing {
                mean: [0.485, 0.456, 0.406],
                std: [0.229, 0.224, 0.225],
                channel_order: ChannelOrder::Rgb,
                resize: Resize::Stretch,
            },
            output: OutputLayout::Logits,
            source: Source {
                url: "https://example.com/m.onnx".into(),
                sha256: "ab".into(),
            },
        };
        let json = serde_json::to_value(&manifest).unwrap();
        assert_eq!(
            json,
            serde_json::json!({
                "task": "classification",
                "input_size": [224, 224],
                "preprocessing": {
                    "mean": [0.485, 0.456, 0.406],
                    "std": [0.229, 0.224, 0.225],
                    "channel_order": "RGB",
                    "resize": "stretch"
                },
                "output": "logits",
                "source": { "url": "https://example.com/m.onnx", "sha256": "ab" }
            })
        );
        let back: Manifest = serde_json::from_value(json).unwrap();
        assert_eq!(back, manifest);
        for (layout, text) in [
            (OutputLayout::Probabilities, "probabilities"),
            (OutputLayout::Yolov8, "yolov8"),
        ] {
            assert_eq!(serde_json::to_value(layout).unwrap(), text);
        }
        assert_eq!(
            serde_json::to_value(Resize::Letterbox).unwrap(),
            "letterbox"
        );
        assert_eq!(serde_json::to_value(ChannelOrder::Bgr).unwrap(), "BGR");
        assert_eq!(serde_json::to_value(Task::Detection).unwrap(), "detection");
    }
}
