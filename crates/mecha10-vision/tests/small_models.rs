//! Classifier and detector end to end on small models whose outputs are known by
//! construction, on both backends, through both config forms.

mod project;
mod python;

use mecha10_vision::{
    softmax, BackendKind, BoundingBox, ChannelOrder, Classifier, DetectionThresholds, Detector,
    Frame, ModelConfig, ModelRef, Preprocessing, Task,
};
use project::{small_model_values, small_models, TestProject, BACKENDS};

fn uniform(width: u32, height: u32, rgb: [u8; 3]) -> Vec<u8> {
    rgb.repeat(width as usize * height as usize)
}

/// What `classifier.onnx` outputs for a uniform frame, worked out from W and B.
fn expected_logits(planes: [f32; 3]) -> [f32; 4] {
    let v = small_model_values();
    let mut logits = v.b;
    for (c, logit) in logits.iter_mut().enumerate() {
        for (p, plane) in planes.iter().enumerate() {
            *logit += plane * v.w[p][c];
        }
    }
    logits
}

#[test]
fn a_custom_classifier_is_a_linear_function_of_the_mean_colour() {
    let project = TestProject::new();
    project.copy(&small_models().join("classifier.onnx"), "custom/c.onnx");
    project.write("custom/labels.txt", "red\ngreen\nblue\ndark\n");
    let mean = [0.5, 0.2, 0.0];
    let std = [0.5, 0.25, 2.0];
    for &backend in BACKENDS {
        for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
            let config = ModelConfig {
                model_path: Some("custom/c.onnx".into()),
                labels_path: Some("custom/labels.txt".into()),
                input_size: Some([32, 24]),
                preprocessing: Some(Preprocessing {
                    mean: Some(mean),
                    std: Some(std),
                    channel_order: Some(order),
                    resize: None,
                }),
                backend,
                ..ModelConfig::default()
            };
            let model = config
                .resolve(project.root(), Task::Classification)
                .unwrap();
            let mut classifier = Classifier::load(model, &project.options()).unwrap();
            assert_eq!(classifier.backend_name(), backend.as_str());
            // A 40x30 frame of (51, 102, 204): scaled 0.2, 0.4, 0.8.
            let frame = uniform(40, 30, [51, 102, 204]);
            let got = classifier
                .classify(Frame::new(&frame, 40, 30).unwrap(), 4)
                .unwrap();
            let channels = match order {
                ChannelOrder::Rgb => [0.2, 0.4, 0.8],
                ChannelOrder::Bgr => [0.8, 0.4, 0.2],
            };
            let planes = [0, 1, 2].map(|p| (channels[p] - mean[p]) / std[p]);
            let mut expected = expected_logits(planes);
            softmax(&mut expected);
            let mut by_class = [0.0; 4];
            for score in &got.top_k {
                by_class[score.class_index] = score.confidence;
            }
            for (a, e) in by_class.iter().zip(expected) {
                assert!(
                    (a - e).abs() < 1e-5,
                    "{backend:?} {order:?}: {by_class:?} vs {expected:?}"
                );
            }
            let best = expected
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .unwrap()
                .0;
            assert_eq!(got.class_index, best);
            assert_eq!(got.label, ["red", "green", "blue", "dark"][best]);
            assert_eq!(got.confidence, got.top_k[0].confidence);
        }
    }
}

#[test]
fn a_named_probabilities_model_is_not_softmaxed_again() {
    let project = TestProject::new();
    project.named_model(
        "tiny",
        &small_models().join("classifier_probs.onnx"),
        &["red", "green", "blue", "dark"],
        r#"{ "task": "classification", "input_size": [16, 16], "output": "probabilities" }"#,
    );
    for &backend in BACKENDS {
        let config = ModelConfig {
            model: Some(ModelRef {
                name: "tiny".into(),
                use_int8: false,
            }),
            backend,
            ..ModelConfig::default()
        };
        let model = config
            .resolve(project.root(), Task::Classification)
            .unwrap();
        let mut classifier = Classifier::load(model, &project.options()).unwrap();
        // Black: planes 0, logits [0, 0, 0, 1.5].
        let frame = uniform(8, 8, [0, 0, 0]);
        let got = classifier
            .classify(Frame::new(&frame, 8, 8).unwrap(), 2)
            .unwrap();
        let mut expected = [0.0, 0.0, 0.0, 1.5];
        softmax(&mut expected);
        assert_eq!(got.label, "dark");
        assert!((got.confidence - expected[3]).abs() < 1e-5, "{got:?}");
        assert_eq!(got.top_k.len(), 2);
        assert!((got.top_k[1].confidence - expected[0]).abs() < 1e-5);
    }
}

#[test]
fn the_detector_thresholds_suppresses_and_maps_boxes_through_the_letterbox() {
    let project = TestProject::new();
    project.named_model(
        "tiny-yolo",
        &small_models().join("detector.onnx"),
        &["cup", "ball"],
        r#"{ "task": "detection", "input_size": [64, 64], "output": "yolov8" }"#,
    );
    // The anchors of make_models.py, in a 64x64 input; a 128x64 frame letterboxes at scale
    // 0.5 with 16 rows of padding above: frame = ((x, y - 16) / 0.5).
    assert_eq!(
        small_model_values().detections[0],
        [20., 30., 10., 10., 0.9, 0.1]
    );
    let expected = [
        ("cup", 0, 0.9, [30.0, 18.0, 20.0, 20.0]),
        // anchor 1 (cup 0.8) overlaps anchor 0 by IoU 0.82: suppressed
        ("ball", 1, 0.7, [32.0, 18.0, 20.0, 20.0]),
        ("ball", 1, 0.6, [92.0, 44.0, 16.0, 8.0]),
        // anchor 4 (best 0.2) is under the threshold
    ];
    for &backend in BACKENDS {
        let config = ModelConfig {
            model: Some(ModelRef {
                name: "tiny-yolo".into(),
                use_int8: false,
            }),
            backend,
            ..ModelConfig::default()
        };
        let model = config.resolve(project.root(), Task::Detection).unwrap();
        let thresholds = DetectionThresholds {
            confidence: 0.25,
            iou: 0.5,
        };
        let mut detector = Detector::load(model, thresholds, &project.options()).unwrap();
        let frame = uniform(128, 64, [10, 20, 30]);
        let found = detector
            .detect(Frame::new(&frame, 128, 64).unwrap())
            .unwrap();
        let got: Vec<_> = found
            .iter()
            .map(|d| (d.label.as_str(), d.class_index, d.confidence, d.bbox))
            .collect();
        let want: Vec<_> = expected
            .iter()
            .map(|(l, c, s, [x, y, width, height])| {
                (
                    *l,
                    *c,
                    *s as f32,
                    BoundingBox {
                        x: *x,
                        y: *y,
                        width: *width,
                        height: *height,
                    },
                )
            })
            .collect();
        assert_eq!(got, want, "{backend:?}");
    }
}

#[test]
fn use_int8_loads_the_quantized_file() {
    let project = TestProject::new();
    project.copy(
        &small_models().join("classifier.onnx"),
        "models/q/model-int8.onnx",
    );
    project.write("models/q/labels.txt", "a\nb\nc\nd\n");
    project.write(
        "models/q/config.json",
        r#"{ "task": "classification", "input_size": [8, 8], "output": "logits" }"#,
    );
    let config = ModelConfig {
        model: Some(ModelRef {
            name: "q".into(),
            use_int8: true,
        }),
        backend: BackendKind::Tract,
        ..ModelConfig::default()
    };
    let model = config
        .resolve(project.root(), Task::Classification)
        .unwrap();
    assert!(model.model_path.ends_with("models/q/model-int8.onnx"));
    Classifier::load(model, &project.options()).unwrap();
}
