//! ONNX inference for Mecha10's vision nodes (`@mecha10/image-classifier`,
//! `@mecha10/object-detector`): model config, preprocessing, backends and decoding.
//!
//! - [`ModelConfig`] is the model part of a node's config: `"model": { "name": ... }` for a
//!   model under `models/<name>/` (described by its [`ModelManifest`], `config.json`), or a
//!   custom `model_path`, `labels_path`, `input_size` and `preprocessing`. Its
//!   [`resolve`](ModelConfig::resolve) checks the files and gives a [`ResolvedModel`]; every
//!   [`Error`] names the file and says how to get the model, and [`Error::field`] the config
//!   field to point at.
//! - [`Preprocessor`] turns an RGB8 [`Frame`] into the model's NCHW `f32` input (stretch or
//!   YOLOv8 letterbox, `(x / 255 - mean) / std`, RGB or BGR), reusing one buffer.
//! - [`InferenceBackend`] runs the graph: ONNX Runtime (cargo feature `onnxruntime`, on by
//!   default, loading the `libonnxruntime` pip installed in the project's `.venv`, or
//!   `ORT_DYLIB_PATH`) or `tract-onnx` (pure Rust; cargo feature `tract`, off by default, as it
//!   is a third of `mecha10`'s compile time). A config's [`BackendKind`] defaults to `auto`:
//!   tract in a build with it, else onnxruntime. Symbolic input dimensions are fixed from
//!   `input_size`.
//! - [`Classifier`] and [`Detector`] own a backend, a preprocessor and the labels, and take a
//!   frame to a [`Classification`] or to [`Detection`]s (YOLOv8 decoding, class-wise
//!   [`non_max_suppression`], boxes mapped back to frame pixels).
//!
//! ```
//! use mecha10_vision::{Frame, PreprocessSpec, Preprocessing, Preprocessor, Task};
//!
//! // A 2x1 frame, red then blue, for a model that takes 2x1 BGR input.
//! let rgb = [255, 0, 0, 0, 0, 255];
//! let preprocessing = Preprocessing {
//!     channel_order: Some(mecha10_vision::ChannelOrder::Bgr),
//!     ..Preprocessing::default()
//! };
//! let spec = PreprocessSpec::new([2, 1], &preprocessing, Task::Classification);
//! let mut preprocessor = Preprocessor::new(spec);
//! let (tensor, _) = preprocessor.run(Frame::new(&rgb, 2, 1)?);
//! // Planes B, G, R; pixels scaled to 0..1.
//! assert_eq!(tensor, &[0.0, 1.0, 0.0, 0.0, 1.0, 0.0]);
//! # Ok::<(), mecha10_vision::Error>(())
//! ```
#![warn(missing_docs, unreachable_pub)]

mod backend;
mod classify;
mod config;
mod detect;
mod error;
mod manifest;
mod preprocess;

#[cfg(feature = "onnxruntime")]
pub use crate::backend::loaded_onnxruntime_library;
pub use crate::backend::{
    load_backend, onnxruntime_libraries_in_venv, BackendOptions, InferenceBackend, LoadRequest,
    OutputTensor,
};
pub use crate::classify::{softmax, top_k, ClassScore, Classification, Classifier};
pub use crate::config::{
    named_model_hint, BackendKind, ModelConfig, ModelRef, PreprocessSpec, ResolvedModel,
};
pub use crate::detect::{
    decode_yolov8, iou, non_max_suppression, yolov8_candidates, BoundingBox, Candidate, Detection,
    DetectionThresholds, Detector,
};
pub use crate::error::{Error, ModelFile, Result};
pub use crate::manifest::{
    ChannelOrder, ModelManifest, ModelSource, OutputKind, Preprocessing, ResizeMode, Task,
    LABELS_FILE, MANIFEST_FILE, MODELS_DIR, MODEL_FILE, MODEL_INT8_FILE,
};
pub use crate::preprocess::{Frame, FrameTransform, Preprocessor, LETTERBOX_GRAY};

#[cfg(test)]
mod tests {
    /// Nodes move their classifier and detector into their task.
    #[test]
    fn classifier_and_detector_are_send() {
        fn send<T: Send>() {}
        send::<super::Classifier>();
        send::<super::Detector>();
        send::<super::Error>();
    }
}
