//! Real graphs from PyPI packages (rapidocr's MobileNetV3 classifier, nudenet's YOLOv8n) and
//! the small models: the two backends agree, and our YOLOv8 decoding matches numpy's.
#![cfg(feature = "onnxruntime")]

mod project;
mod python;

use std::path::Path;

use mecha10_vision::{
    decode_yolov8, load_backend, BackendKind, Classifier, DetectionThresholds, Detector, Frame,
    FrameTransform, LoadRequest, ModelConfig, OutputTensor, PreprocessSpec, Preprocessing,
    Preprocessor, Task,
};
use project::{small_models, test_image, TestProject, BACKENDS};

/// Runs `model` on both backends at `size` on the preprocessed test image; returns the
/// outputs of each.
fn run_both(model: &Path, size: [u32; 2], task: Task) -> Vec<Vec<OutputTensor>> {
    let project = TestProject::new();
    let request = LoadRequest {
        path: model,
        shown: model,
        input_size: size,
        hint: "",
        model_field: "model_path",
        input_size_field: "input_size",
    };
    let rgb = test_image(200, 150);
    let mut preprocessor =
        Preprocessor::new(PreprocessSpec::new(size, &Preprocessing::default(), task));
    let (input, _) = preprocessor.run(Frame::new(&rgb, 200, 150).unwrap());
    BACKENDS
        .iter()
        .map(|kind| {
            let mut backend = load_backend(*kind, &request, &project.options())
                .unwrap_or_else(|e| panic!("{kind:?} cannot load {}: {e}", model.display()));
            backend.run(input).unwrap()
        })
        .collect()
}

/// Every value within 1e-4, relative to the value where it is above 1 (box coordinates in
/// pixels are in the hundreds).
fn assert_agree(name: &str, runs: &[Vec<OutputTensor>]) {
    let (tract, ort) = (&runs[0], &runs[1]);
    assert_eq!(tract.len(), ort.len(), "{name}: output count");
    for (t, o) in tract.iter().zip(ort) {
        assert_eq!(t.shape, o.shape, "{name}: shapes");
        let worst = t
            .data
            .iter()
            .zip(&o.data)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1e-4,
            "{name}: tract and onnxruntime differ by {worst}"
        );
        eprintln!("{name}: {:?}, worst difference {worst:e}", t.shape);
    }
}

#[test]
fn tract_and_onnxruntime_agree_on_small_models_and_real_graphs() {
    let venv = python::venv();
    let cases = [
        (
            small_models().join("classifier.onnx"),
            [32, 24],
            Task::Classification,
        ),
        (
            small_models().join("classifier_probs.onnx"),
            [17, 9],
            Task::Classification,
        ),
        (
            small_models().join("detector.onnx"),
            [64, 64],
            Task::Detection,
        ),
        (venv.rapidocr_classifier(), [192, 48], Task::Classification),
        (venv.nudenet_yolov8n(), [320, 320], Task::Detection),
    ];
    for (model, size, task) in cases {
        let name = model.file_name().unwrap().to_string_lossy().into_owned();
        assert_agree(&name, &run_both(&model, size, task));
    }
}

#[test]
fn the_real_mobilenet_v3_classifier_runs_as_a_custom_model_on_both_backends() {
    let venv = python::venv();
    let project = TestProject::new();
    project.copy(&venv.rapidocr_classifier(), "models/cls/cls.onnx");
    project.write("models/cls/labels.txt", "0\n180\n");
    let rgb = test_image(320, 80);
    let mut answers = Vec::new();
    for &backend in BACKENDS {
        let config = ModelConfig {
            model_path: Some("models/cls/cls.onnx".into()),
            labels_path: Some("models/cls/labels.txt".into()),
            input_size: Some([192, 48]),
            preprocessing: Some(Preprocessing {
                mean: Some([0.5; 3]),
                std: Some([0.5; 3]),
                ..Preprocessing::default()
            }),
            backend,
            ..ModelConfig::default()
        };
        let model = config
            .resolve(project.root(), Task::Classification)
            .unwrap();
        let mut classifier = Classifier::load(model, &project.options()).unwrap();
        let got = classifier
            .classify(Frame::new(&rgb, 320, 80).unwrap(), 2)
            .unwrap();
        let sum: f32 = got.top_k.iter().map(|c| c.confidence).sum();
        assert!((sum - 1.0).abs() < 1e-4, "{got:?}");
        answers.push(got);
    }
    assert_eq!(answers[0].class_index, answers[1].class_index);
    assert!((answers[0].confidence - answers[1].confidence).abs() < 1e-4);
}

/// nudenet's 18 classes, in its order.
const NUDENET_LABELS: [&str; 18] = [
    "FEMALE_GENITALIA_COVERED",
    "FACE_FEMALE",
    "BUTTOCKS_EXPOSED",
    "FEMALE_BREAST_EXPOSED",
    "FEMALE_GENITALIA_EXPOSED",
    "MALE_BREAST_EXPOSED",
    "ANUS_EXPOSED",
    "FEET_EXPOSED",
    "BELLY_COVERED",
    "FEET_COVERED",
    "ARMPITS_COVERED",
    "ARMPITS_EXPOSED",
    "FACE_MALE",
    "BELLY_EXPOSED",
    "MALE_GENITALIA_EXPOSED",
    "ANUS_COVERED",
    "FEMALE_BREAST_COVERED",
    "BUTTOCKS_COVERED",
];

#[derive(Debug, serde::Deserialize)]
struct Reference {
    shape: Vec<usize>,
    detections: Vec<ReferenceDetection>,
}

#[derive(Debug, serde::Deserialize)]
struct ReferenceDetection {
    class_index: usize,
    confidence: f32,
    bbox: [f32; 4],
}

fn read_f32(path: &Path) -> Vec<f32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
fn yolov8_decoding_matches_an_independent_numpy_decode_on_nudenet() {
    let venv = python::venv();
    let project = TestProject::new();
    let (width, height) = (320u32, 240u32);
    let rgb = test_image(width, height);
    let image = project.write("frame.rgb", &rgb);
    let out = project.root().join("reference");
    let thresholds = DetectionThresholds {
        confidence: 0.001,
        iou: 0.45,
    };
    let arg = |s: String| std::ffi::OsString::from(s);
    venv.run(
        "yolo_reference.py",
        &[
            venv.nudenet_yolov8n().as_os_str(),
            image.as_os_str(),
            &arg(width.to_string()),
            &arg(height.to_string()),
            &arg("320".into()),
            &arg(thresholds.confidence.to_string()),
            &arg(thresholds.iou.to_string()),
            out.as_os_str(),
        ],
    );
    let reference: Reference =
        serde_json::from_str(&std::fs::read_to_string(out.join("output.json")).unwrap()).unwrap();
    assert!(
        reference.detections.len() >= 3,
        "the test image should give a few boxes to compare: {reference:?}"
    );
    let labels: Vec<String> = NUDENET_LABELS.iter().map(|s| s.to_string()).collect();

    // Our letterbox gives numpy's tensor exactly.
    let spec = PreprocessSpec::new([320, 320], &Preprocessing::default(), Task::Detection);
    let mut preprocessor = Preprocessor::new(spec);
    let (input, transform) = preprocessor.run(Frame::new(&rgb, width, height).unwrap());
    let theirs = read_f32(&out.join("input.f32"));
    assert_eq!(input.len(), theirs.len());
    let worst = input
        .iter()
        .zip(&theirs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        worst < 1e-6,
        "preprocessing differs from numpy's by {worst}"
    );
    assert_eq!(
        transform,
        FrameTransform {
            scale_x: 1.0,
            scale_y: 1.0,
            pad_x: 0.0,
            pad_y: 40.0
        }
    );

    // Our decoding of onnxruntime's very output gives numpy's boxes, box for box.
    let output = OutputTensor {
        shape: reference.shape.clone(),
        data: read_f32(&out.join("output.f32")),
    };
    let ours = decode_yolov8(&output, &labels, thresholds, &transform, [width, height]).unwrap();
    let same = |ours: &[mecha10_vision::Detection], tolerance: f32, what: &str| {
        assert_eq!(
            ours.len(),
            reference.detections.len(),
            "{what}: {ours:#?}\nvs numpy {:#?}",
            reference.detections
        );
        for (i, (a, b)) in ours.iter().zip(&reference.detections).enumerate() {
            let boxed = [a.bbox.x, a.bbox.y, a.bbox.width, a.bbox.height];
            let close = a.class_index == b.class_index
                && (a.confidence - b.confidence).abs() <= tolerance
                && boxed
                    .iter()
                    .zip(b.bbox)
                    .all(|(x, y)| (x - y).abs() <= tolerance * 100.0);
            assert!(close, "{what}, box {i}: ours {a:?}, numpy's {b:?}");
            assert_eq!(a.label, NUDENET_LABELS[b.class_index]);
        }
    };
    same(&ours, 1e-6, "decoding onnxruntime's output");

    // And the whole detector on the onnxruntime backend, frame in, boxes out, agrees too.
    project.named_model(
        "nudenet",
        &venv.nudenet_yolov8n(),
        &NUDENET_LABELS,
        r#"{ "task": "detection", "input_size": [320, 320], "output": "yolov8" }"#,
    );
    let config = ModelConfig {
        model: Some(mecha10_vision::ModelRef {
            name: "nudenet".into(),
            use_int8: false,
        }),
        backend: BackendKind::Onnxruntime,
        ..ModelConfig::default()
    };
    let model = config.resolve(project.root(), Task::Detection).unwrap();
    let mut detector = Detector::load(model, thresholds, &project.options()).unwrap();
    let found = detector
        .detect(Frame::new(&rgb, width, height).unwrap())
        .unwrap();
    same(&found, 1e-5, "the onnxruntime detector");
    eprintln!("{} boxes match numpy's", found.len());
}
