//! The fields every vision node's config has, declared once.
//!
//! serde's `flatten` cannot be combined with `deny_unknown_fields` (a flattened struct sees
//! every key and cannot tell the outer struct's from a typo), and the configs stay flat
//! structs that callers build with field syntax. So [`vision_config!`] writes a node's
//! config struct from its own fields and this module's model fields: one derive, with
//! `deny_unknown_fields` over all of them, and [`ModelFields`] to hand the model fields on.

use std::path::{Path, PathBuf};

use mecha10_core::invalid_field;
use mecha10_vision::{BackendKind, BackendOptions, ModelConfig, ModelRef, Preprocessing};

/// The model fields of a vision node's config, gathered by its `model_fields()`.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct ModelFields {
    pub(crate) model: Option<ModelRef>,
    pub(crate) model_path: Option<PathBuf>,
    pub(crate) labels_path: Option<PathBuf>,
    pub(crate) input_size: Option<[u32; 2]>,
    pub(crate) preprocessing: Option<Preprocessing>,
    pub(crate) backend: BackendKind,
    pub(crate) threads: Option<u32>,
}

impl ModelFields {
    /// `models/<name>/` on the default backend, the rest unset.
    pub(crate) fn named(name: &str) -> ModelFields {
        ModelFields {
            model: Some(ModelRef {
                name: name.to_string(),
                use_int8: false,
            }),
            ..ModelFields::default()
        }
    }

    pub(crate) fn model_config(&self) -> ModelConfig {
        ModelConfig {
            model: self.model.clone(),
            model_path: self.model_path.clone(),
            labels_path: self.labels_path.clone(),
            input_size: self.input_size,
            preprocessing: self.preprocessing.clone(),
            backend: self.backend,
        }
    }

    pub(crate) fn backend_options(&self, root: &Path) -> mecha10_core::Result<BackendOptions> {
        let threads = match self.threads {
            None => None,
            Some(n @ 1..=256) => Some(n as usize),
            Some(n) => {
                return Err(invalid_field("threads", format!("{n} threads: use 1 to 256")).into())
            }
        };
        Ok(BackendOptions {
            project_root: root.to_path_buf(),
            onnxruntime_library: None,
            threads,
        })
    }
}

/// A vision node's config struct: the node's own fields, each with its default, and
/// `..ModelFields = <default>` where the model fields go (in the file's order).
///
/// It derives `Serialize` and `Deserialize` with `deny_unknown_fields` and `default`, and
/// `Default` from the given defaults, and adds `model_fields()`.
macro_rules! vision_config {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$before_meta:meta])* pub $before:ident : $before_ty:ty = $before_default:expr, )*
            ..ModelFields = $model_default:expr,
            $( $(#[$after_meta:meta])* pub $after:ident : $after_ty:ty = $after_default:expr, )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $( $(#[$before_meta])* pub $before: $before_ty, )*
            /// A model from `models/<name>/`: `{ "name": ..., "use_int8": false }`. A file
            /// that gives neither this nor `model_path` gets the node's default model.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub model: Option<mecha10_vision::ModelRef>,
            /// A custom `.onnx` file, relative to the project (instead of `model`).
            #[serde(skip_serializing_if = "Option::is_none")]
            pub model_path: Option<std::path::PathBuf>,
            /// A custom labels file, one label a line, in class order.
            #[serde(skip_serializing_if = "Option::is_none")]
            pub labels_path: Option<std::path::PathBuf>,
            /// `[width, height]` of the model's input; a named model's manifest gives it.
            #[serde(skip_serializing_if = "Option::is_none")]
            pub input_size: Option<[u32; 2]>,
            /// Mean, std, channel order and resize mode; a named model's manifest gives them.
            #[serde(skip_serializing_if = "Option::is_none")]
            pub preprocessing: Option<mecha10_vision::Preprocessing>,
            /// `auto` (default: tract in a build with the `tract` feature, else onnxruntime),
            /// `tract` (pure Rust) or `onnxruntime` (the library `mecha10 setup` installs).
            pub backend: mecha10_vision::BackendKind,
            /// Threads for one inference on onnxruntime, 1 to 256; default: its own choice.
            #[serde(skip_serializing_if = "Option::is_none")]
            pub threads: Option<u32>,
            $( $(#[$after_meta])* pub $after: $after_ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                let model: $crate::vision::config::ModelFields = $model_default;
                $name {
                    $( $before: $before_default, )*
                    model: model.model,
                    model_path: model.model_path,
                    labels_path: model.labels_path,
                    input_size: model.input_size,
                    preprocessing: model.preprocessing,
                    backend: model.backend,
                    threads: model.threads,
                    $( $after: $after_default, )*
                }
            }
        }

        impl $name {
            /// The model fields, as one value: the default model when the config names
            /// neither `model` nor `model_path`.
            pub(crate) fn model_fields(&self) -> $crate::vision::config::ModelFields {
                let model = match (&self.model, &self.model_path) {
                    (None, None) => {
                        let default: $crate::vision::config::ModelFields = $model_default;
                        default.model
                    }
                    (given, _) => given.clone(),
                };
                $crate::vision::config::ModelFields {
                    model,
                    model_path: self.model_path.clone(),
                    labels_path: self.labels_path.clone(),
                    input_size: self.input_size,
                    preprocessing: self.preprocessing.clone(),
                    backend: self.backend,
                    threads: self.threads,
                }
            }
        }
    };
}
pub(crate) use vision_config;

#[cfg(test)]
mod tests {
    use mecha10_jsonc::{Document, JsonPath};

    use super::super::{ImageClassifierConfig, ObjectDetectorConfig};
    use super::*;

    fn decode<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
        let doc = Document::parse("configs/nodes/@mecha10/x/config.json", text).unwrap();
        doc.deserialize_at::<T>(&JsonPath::root().key("dev"))
            .map_err(|e| format!("{e:#}"))
    }

    #[test]
    fn both_configs_read_the_model_fields_and_their_own() {
        let text = r#"{"dev": {
            "model_path": "models/mine/model.onnx", "labels_path": "models/mine/labels.txt",
            "input_size": [96, 64], "backend": "onnxruntime", "threads": 2,
            "preprocessing": {"mean": [0.5, 0.5, 0.5], "std": [0.25, 0.25, 0.25], "channel_order": "BGR"},
            "processing_rate_hz": 3
        }}"#;
        let classifier: ImageClassifierConfig = decode(text).unwrap();
        let detector: ObjectDetectorConfig = decode(text).unwrap();
        let fields = classifier.model_fields();
        assert_eq!(fields, detector.model_fields());
        assert_eq!(
            fields.model, None,
            "a `model_path` stands instead of the default"
        );
        assert_eq!(
            fields.model_path.as_deref(),
            Some(Path::new("models/mine/model.onnx"))
        );
        assert_eq!(fields.input_size, Some([96, 64]));
        assert_eq!(fields.backend, BackendKind::Onnxruntime);
        assert_eq!(fields.threads, Some(2));
        assert_eq!(classifier.processing_rate_hz.get(), 3.0);
        assert_eq!(classifier.top_k, 5, "the classifier's own default");
        assert_eq!(
            detector.iou_threshold.get(),
            0.45,
            "the detector's own default"
        );
    }

    #[test]
    fn the_specs_custom_model_section_resolves_to_its_files() {
        // "Using Custom ML Models", step 2, as a section of either node's file.
        let text = r#"{"dev": {
            "model_path": "models/my-custom-model/model.onnx",
            "labels_path": "models/my-custom-model/labels.txt",
            "input_size": [224, 224],
            "preprocessing": {
                "mean": [0.485, 0.456, 0.406],
                "std": [0.229, 0.224, 0.225],
                "channel_order": "RGB"
            }
        }}"#;
        let project = tempfile::tempdir().unwrap();
        let root = project.path();
        let dir = root.join("models/my-custom-model");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("model.onnx"), b"graph").unwrap();
        std::fs::write(dir.join("labels.txt"), "cat\ndog\n").unwrap();
        let fields = decode::<ImageClassifierConfig>(text)
            .unwrap()
            .model_fields();
        let resolved = fields
            .model_config()
            .resolve(root, mecha10_vision::Task::Classification);
        let detector = decode::<ObjectDetectorConfig>(text).unwrap().model_fields();
        let detected = detector
            .model_config()
            .resolve(root, mecha10_vision::Task::Detection);
        let resolved = resolved.unwrap();
        assert!(resolved
            .model_shown
            .ends_with("models/my-custom-model/model.onnx"));
        assert!(detected.is_ok(), "{detected:?}");

        // Both given in the file is a mistake the resolver names.
        let both = r#"{"dev": {"model": {"name": "mobilenet-v2"}, "model_path": "m.onnx"}}"#;
        let err = decode::<ImageClassifierConfig>(both)
            .unwrap()
            .model_fields()
            .model_config()
            .resolve(
                Path::new("/nonexistent"),
                mecha10_vision::Task::Classification,
            )
            .unwrap_err();
        assert_eq!(err.field(), Some("model_path"), "{err}");
    }

    #[test]
    fn the_defaults_name_each_nodes_model() {
        let model = |f: ModelFields| f.model.map(|m| m.name);
        assert_eq!(
            model(ImageClassifierConfig::default().model_fields()).as_deref(),
            Some("mobilenet-v2")
        );
        assert_eq!(
            model(ObjectDetectorConfig::default().model_fields()).as_deref(),
            Some("yolov8n")
        );
        // A file without either gets it too, and `mecha10 add` writes it.
        let bare: ImageClassifierConfig = decode(r#"{"dev": {}}"#).unwrap();
        assert_eq!(model(bare.model_fields()).as_deref(), Some("mobilenet-v2"));
        let written = serde_json::to_value(ObjectDetectorConfig::default()).unwrap();
        assert_eq!(written["model"]["name"], "yolov8n");
    }

    /// A config that names an engine the build lacks fails `build`'s check at its `backend`,
    /// saying how to get it; `auto` passes in every build. `cargo test -p mecha10-nodes` builds
    /// without tract and sees the refusal; the workspace's tests build with it.
    #[test]
    fn a_backend_the_build_lacks_is_refused_at_build_with_its_place_and_how_to_get_it() {
        use mecha10_core::config::{Environment, ResolvedConfig};
        let project = tempfile::tempdir().unwrap();
        let dir = project.path().join("models/m");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("model.onnx"), b"graph").unwrap();
        std::fs::write(dir.join("labels.txt"), "a\nb\n").unwrap();
        std::fs::write(
            dir.join("config.json"),
            r#"{ "task": "classification", "input_size": [8, 8], "output": "logits" }"#,
        )
        .unwrap();
        let file = "configs/nodes/@mecha10/image-classifier/config.json";
        let check = |backend: &str| {
            let text = format!(
                "{{\"dev\": {{\n  \"model\": {{ \"name\": \"m\" }},\n  \"backend\": \"{backend}\"\n}}}}"
            );
            let config = ResolvedConfig {
                file: file.into(),
                document: std::sync::Arc::new(Document::parse(file, &text).unwrap()),
                section: JsonPath::root().key("dev"),
                environment: Environment::Dev,
            };
            let check = crate::framework_node("image-classifier")
                .unwrap()
                .check_config;
            check(project.path(), Environment::Dev, Some(&config)).map_err(|e| e.to_string())
        };
        assert_eq!(check("auto"), Ok(()));
        let tract = check("tract");
        if BackendKind::Tract.is_built() {
            assert_eq!(tract, Ok(()));
        } else {
            let error = tract.unwrap_err();
            let expected = format!(
                "{file}:3:14: dev.backend: tract backend unavailable: this build of mecha10 has \
                 no tract backend (its cargo feature `tract`); reinstall mecha10 with `cargo \
                 install --path crates/mecha10-cli --locked --features tract`, or use \
                 `\"backend\": \"onnxruntime\"` (or `\"auto\"`) after `mecha10 setup`"
            );
            assert!(error.starts_with(&expected), "{error}\nwanted: {expected}");
        }
    }

    /// `auto` in a build without tract is onnxruntime; when its library is missing, the node's
    /// error says so, and that reinstalling with tract needs no library.
    #[test]
    fn auto_without_tract_or_an_onnxruntime_library_says_both_ways_to_run_the_model() {
        if BackendKind::Tract.is_built() || !BackendKind::Onnxruntime.is_built() {
            return;
        }
        let project = tempfile::tempdir().unwrap();
        let model = mecha10_vision::ModelConfig {
            model_path: Some("m.onnx".into()),
            labels_path: Some("labels.txt".into()),
            input_size: Some([8, 8]),
            ..mecha10_vision::ModelConfig::default()
        };
        std::fs::write(project.path().join("m.onnx"), b"graph").unwrap();
        std::fs::write(project.path().join("labels.txt"), "a\n").unwrap();
        let resolved = model
            .resolve(project.path(), mecha10_vision::Task::Classification)
            .unwrap();
        let options = BackendOptions {
            project_root: project.path().to_path_buf(),
            onnxruntime_library: Some(project.path().join("no-libonnxruntime.so")),
            threads: None,
        };
        let error = mecha10_vision::Classifier::load(resolved, &options).unwrap_err();
        assert_eq!(error.field(), Some("backend"));
        let error = error.to_string();
        assert!(
            error.starts_with("onnxruntime backend unavailable: cannot load libonnxruntime: ")
                && error.contains("; run `mecha10 setup`")
                && error.ends_with(
                    "; `\"auto\"` is onnxruntime in this build of mecha10, which has no tract \
                     backend: reinstalling mecha10 with `cargo install --path crates/mecha10-cli \
                     --locked --features tract` gives it the pure-Rust one, which needs no .venv"
                ),
            "{error}"
        );
    }

    #[test]
    fn an_unknown_field_is_a_located_error_naming_it_with_a_did_you_mean() {
        let cases = [
            (
                "{\"dev\": {\n  \"model_pth\": \"m.onnx\"\n}}",
                "configs/nodes/@mecha10/x/config.json:2:3: dev.model_pth: unknown field `model_pth`; did you mean `model_path`?",
            ),
            (
                "{\"dev\": {\n  \"processing_rate\": 5\n}}",
                "configs/nodes/@mecha10/x/config.json:2:3: dev.processing_rate: unknown field `processing_rate`; did you mean `processing_rate_hz`?",
            ),
            (
                "{\"dev\": {\n  \"preprocessing\": {\"channel_order\": \"RGB\", \"men\": [0, 0, 0]}\n}}",
                "configs/nodes/@mecha10/x/config.json:2:45: dev.preprocessing.men: unknown field `men`; did you mean `mean`?",
            ),
        ];
        for (text, expected) in cases {
            for err in [
                decode::<ImageClassifierConfig>(text).unwrap_err(),
                decode::<ObjectDetectorConfig>(text).unwrap_err(),
            ] {
                assert!(err.starts_with(expected), "{err}\nwanted: {expected}");
            }
        }
        // Each node's own fields are its own: the detector has no `top_k`.
        let err = decode::<ObjectDetectorConfig>("{\"dev\": {\n  \"top_k\": 3\n}}").unwrap_err();
        assert!(
            err.starts_with(
                "configs/nodes/@mecha10/x/config.json:2:3: dev.top_k: unknown field `top_k`"
            ),
            "{err}"
        );
    }
}
