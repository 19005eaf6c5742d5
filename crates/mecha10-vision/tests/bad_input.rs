//! Bad models and bad config: each gives its documented error, names the file and the
//! config field, and does not panic.

mod project;
mod python;

use mecha10_vision::{
    BackendKind, Classifier, DetectionThresholds, Detector, Error, Frame, ModelConfig, ModelFile,
    ModelRef, Task,
};
use project::{small_models, TestProject, BACKENDS};

fn named(name: &str, backend: BackendKind) -> ModelConfig {
    ModelConfig {
        model: Some(ModelRef {
            name: name.into(),
            use_int8: false,
        }),
        backend,
        ..ModelConfig::default()
    }
}

fn custom(model: &str, labels: &str, size: [u32; 2], backend: BackendKind) -> ModelConfig {
    ModelConfig {
        model_path: Some(model.into()),
        labels_path: Some(labels.into()),
        input_size: Some(size),
        backend,
        ..ModelConfig::default()
    }
}

/// Deterministic noise, for a corrupt `.onnx`.
fn noise(len: usize) -> Vec<u8> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    (0..len)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state as u8
        })
        .collect()
}

const CLASSIFIER_MANIFEST: &str =
    r#"{ "task": "classification", "input_size": [16, 16], "output": "logits" }"#;

#[test]
fn a_missing_named_model_says_how_to_get_it() {
    let project = TestProject::new();
    let error = named("mobilenet-v2", BackendKind::Tract)
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(
        error.to_string(),
        "models/mobilenet-v2/model.onnx: not found; run `mecha10 models pull mobilenet-v2`, or `mecha10 models import mobilenet-v2 FILE`"
    );
    assert_eq!(error.field(), Some("model"));
    assert!(matches!(
        error,
        Error::NotFound {
            file: ModelFile::Model,
            ..
        }
    ));
}

#[test]
fn missing_labels_and_manifest_of_a_named_model_are_named() {
    let project = TestProject::new();
    project.write("models/m/model.onnx", "x");
    let error = named("m", BackendKind::Tract)
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(
        error.to_string(),
        "models/m/config.json: not found; run `mecha10 models pull m`, or `mecha10 models import m FILE`"
    );
    project.write("models/m/config.json", CLASSIFIER_MANIFEST);
    let error = named("m", BackendKind::Tract)
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert!(matches!(
        error,
        Error::NotFound {
            file: ModelFile::Labels,
            ..
        }
    ));
    assert!(error
        .to_string()
        .starts_with("models/m/labels.txt: not found; run `mecha10 models pull m`"));
    assert_eq!(error.field(), Some("model"));
    project.write("models/m/labels.txt", "\n\n");
    let error = named("m", BackendKind::Tract)
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert!(
        error
            .to_string()
            .contains("labels.txt: cannot be read: it is empty"),
        "{error}"
    );
}

#[test]
fn a_bad_manifest_is_located_and_a_wrong_task_refused() {
    let project = TestProject::new();
    project.write("models/m/model.onnx", "x");
    project.write("models/m/labels.txt", "a\n");
    project.write(
        "models/m/config.json",
        "{\n  \"task\": \"classification\",\n  \"input_size\": [16, 16],\n  \"output\": \"softmax\"\n}",
    );
    let error = named("m", BackendKind::Tract)
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert!(
        error.to_string().starts_with("models/m/config.json:4:"),
        "{error}"
    );
    assert_eq!(error.field(), Some("model"));
    project.write("models/m/config.json", CLASSIFIER_MANIFEST);
    let error = named("m", BackendKind::Tract)
        .resolve(project.root(), Task::Detection)
        .unwrap_err();
    assert_eq!(
        error.to_string(),
        "models/m/config.json: is a classification model, but this node needs a detection model"
    );
}

#[test]
fn a_custom_model_reports_at_its_own_fields() {
    let project = TestProject::new();
    let config = custom("nets/c.onnx", "nets/labels.txt", [8, 8], BackendKind::Tract);
    let error = config
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(error.field(), Some("model_path"));
    assert!(
        error
            .to_string()
            .starts_with("nets/c.onnx: not found; check `model_path`"),
        "{error}"
    );
    project.write("nets/c.onnx", "x");
    let error = config
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(error.field(), Some("labels_path"));
    assert!(
        error.to_string().starts_with("nets/labels.txt: not found"),
        "{error}"
    );
    let no_size = ModelConfig {
        input_size: None,
        ..config.clone()
    };
    project.write("nets/labels.txt", "a\n");
    let error = no_size
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(
        error.to_string(),
        "a custom `model_path` needs `input_size`: [width, height] in pixels"
    );
    let both = ModelConfig {
        model: Some(ModelRef {
            name: "m".into(),
            use_int8: false,
        }),
        ..config.clone()
    };
    let error = both
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(error.field(), Some("model_path"));
    let neither = ModelConfig::default()
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(neither.field(), Some("model"));
    let zero = ModelConfig {
        input_size: Some([0, 8]),
        ..config
    };
    let error = zero
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(error.field(), Some("input_size"));
}

#[test]
fn labels_from_windows_editors_are_read_as_meant() {
    let project = TestProject::new();
    project.write("nets/c.onnx", "x");
    project.write("nets/labels.txt", "\u{feff}cat\r\n dog \r\n\r\n\r\n");
    let model = custom("nets/c.onnx", "nets/labels.txt", [8, 8], BackendKind::Tract)
        .resolve(project.root(), Task::Classification)
        .unwrap();
    assert_eq!(model.labels, ["cat", "dog"]);
}

#[test]
fn a_model_name_cannot_leave_the_models_directory() {
    let project = TestProject::new();
    let error = named("../../etc", BackendKind::Tract)
        .resolve(project.root(), Task::Classification)
        .unwrap_err();
    assert_eq!(error.field(), Some("model"));
    assert!(error
        .to_string()
        .contains("must be a directory name under models/"));
}

#[test]
fn a_corrupt_onnx_file_is_an_error_on_both_backends() {
    let project = TestProject::new();
    let real = std::fs::read(small_models().join("classifier.onnx")).unwrap();
    let files = [
        ("noise", noise(4096)),
        ("empty", Vec::new()),
        ("truncated", real[..real.len() / 2].to_vec()),
    ];
    for (name, bytes) in files {
        project.write(&format!("models/{name}/model.onnx"), bytes);
        project.write(&format!("models/{name}/labels.txt"), "a\nb\nc\nd\n");
        project.write(&format!("models/{name}/config.json"), CLASSIFIER_MANIFEST);
        for &backend in BACKENDS {
            let model = named(name, backend)
                .resolve(project.root(), Task::Classification)
                .unwrap();
            let error = Classifier::load(model, &project.options()).unwrap_err();
            let shown = error.to_string();
            eprintln!("{name} on {backend:?}: {shown}");
            assert!(
                matches!(error, Error::CorruptModel { .. }),
                "{name} on {backend:?}: {shown}"
            );
            let prefix = format!("models/{name}/model.onnx: not a valid ONNX model: ");
            let suffix =
                format!("run `mecha10 models pull {name}`, or `mecha10 models import {name} FILE`");
            assert!(
                shown.starts_with(&prefix) && shown.ends_with(&suffix),
                "{name} on {backend:?}: {shown}"
            );
            assert_eq!(error.field(), Some("model"));
        }
    }
}

#[test]
fn a_label_count_that_does_not_match_the_outputs_is_refused() {
    let project = TestProject::new();
    project.copy(&small_models().join("classifier.onnx"), "nets/c.onnx");
    project.write("nets/three.txt", "a\nb\nc\n");
    project.copy(
        &small_models().join("detector.onnx"),
        "models/det/model.onnx",
    );
    project.write("models/det/labels.txt", "a\nb\nc\n");
    project.write(
        "models/det/config.json",
        r#"{ "task": "detection", "input_size": [64, 64], "output": "yolov8" }"#,
    );
    for &backend in BACKENDS {
        let model = custom("nets/c.onnx", "nets/three.txt", [16, 16], backend)
            .resolve(project.root(), Task::Classification)
            .unwrap();
        let error = Classifier::load(model, &project.options()).unwrap_err();
        assert_eq!(
            error.to_string(),
            "nets/three.txt: has 3 labels, but nets/c.onnx outputs 4 classes; one label a line, in class order"
        );
        assert_eq!(error.field(), Some("labels_path"));
        let model = named("det", backend)
            .resolve(project.root(), Task::Detection)
            .unwrap();
        let error =
            Detector::load(model, DetectionThresholds::default(), &project.options()).unwrap_err();
        assert_eq!(
            error.to_string(),
            "models/det/labels.txt: has 3 labels, but models/det/model.onnx outputs 2 classes; one label a line, in class order"
        );
        assert_eq!(error.field(), Some("model"));
    }
}

#[test]
fn an_input_size_the_model_cannot_take_is_refused() {
    let project = TestProject::new();
    project.copy(&small_models().join("fixed64.onnx"), "nets/fixed.onnx");
    project.write("nets/labels.txt", "a\nb\nc\nd\n");
    for &backend in BACKENDS {
        let model = custom("nets/fixed.onnx", "nets/labels.txt", [32, 32], backend)
            .resolve(project.root(), Task::Classification)
            .unwrap();
        let error = Classifier::load(model, &project.options()).unwrap_err();
        assert_eq!(
            error.to_string(),
            "nets/fixed.onnx: cannot take input_size 32x32: its input is [1, 3, 64, 64] (batch, channels, height, width): height is fixed at 64, not 32",
            "{backend:?}"
        );
        assert_eq!(error.field(), Some("input_size"));
        // The size it does take loads.
        let model = custom("nets/fixed.onnx", "nets/labels.txt", [64, 64], backend)
            .resolve(project.root(), Task::Classification)
            .unwrap();
        Classifier::load(model, &project.options()).unwrap();
    }
}

#[test]
fn a_frame_of_the_wrong_size_is_an_error_and_the_classifier_carries_on() {
    let project = TestProject::new();
    project.copy(&small_models().join("classifier.onnx"), "nets/c.onnx");
    project.write("nets/labels.txt", "a\nb\nc\nd\n");
    let model = custom(
        "nets/c.onnx",
        "nets/labels.txt",
        [16, 16],
        BackendKind::Tract,
    )
    .resolve(project.root(), Task::Classification)
    .unwrap();
    let mut classifier = Classifier::load(model, &project.options()).unwrap();
    let error = Frame::new(&[0; 10], 2, 2).unwrap_err();
    assert_eq!(error.field(), None);
    let good = [0u8; 12];
    assert!(classifier
        .classify(Frame::new(&good, 2, 2).unwrap(), 1)
        .is_ok());
}
