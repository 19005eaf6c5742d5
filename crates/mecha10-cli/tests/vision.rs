//! The vision nodes end to end: `mecha10 dev --mode simulation` with the simulation bridge,
//! `@mecha10/image-classifier` and `@mecha10/object-detector` on models this test builds
//! (tests/fixtures/vision/make_models.py), whose answers for the scene are known by
//! construction; a listener logs what arrives on their topics.

mod support;

use std::path::Path;

use serde_json::Value;
use support::{assert_fails_with, assert_success, text, TestProject};

/// A red wall 4 m wide and 1.5 m tall, 1 m in front of the rover's start: the camera sees
/// little else.
const RED_WALL: &str = r##"{
  "spawn_points": [{"position": [0.0, 0.0, 0.0], "rotation": [0.0, 0.0, 0.0]}],
  "objects": [
    {"type": "box", "position": [1.0, 0.75, 0.0], "scale": [0.5, 1.5, 4.0], "properties": {"color": "#FF0000"}}
  ]
}"##;

fn make_models(project: &TestProject) {
    let venv = support::shared_test_venv();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/vision/make_models.py");
    let out = std::process::Command::new(venv.join("bin/python"))
        .arg(&script)
        .arg(project.path("models"))
        .arg(project.path("captures"))
        .output()
        .expect("run make_models.py");
    assert_success(&out, "make_models.py");
}

fn vision_project() -> TestProject {
    let project = TestProject::init("robot");
    make_models(&project);
    project.write(
        "simulation/environments/red_wall/environment.json",
        RED_WALL,
    );
    project.edit_project(|p| {
        p["simulation"]["environment_config"] =
            "simulation/environments/red_wall/environment.json".into();
        p["lifecycle"]["modes"]["simulation"]["nodes"] = serde_json::json!([
            "@mecha10/simulation-bridge",
            "@mecha10/image-classifier",
            "@mecha10/object-detector",
            "@mecha10/listener"
        ]);
    });
    let both = |section: &str| format!("{{ \"dev\": {section}, \"production\": {section} }}");
    project.write(
        "configs/nodes/@mecha10/image-classifier/config.json",
        &both(r#"{ "model": { "name": "colours" }, "processing_rate_hz": 4 }"#),
    );
    project.write(
        "configs/nodes/@mecha10/object-detector/config.json",
        &both(r#"{ "model": { "name": "spots" }, "confidence_threshold": 0.5, "processing_rate_hz": 4 }"#),
    );
    project.write(
        "configs/nodes/@mecha10/listener/config.json",
        &both(
            r#"{ "topics": { "subscribes": [
                { "input": "/vision/classification" },
                { "detections": "/vision/object/detections" }
            ] } }"#,
        ),
    );
    project
}

/// The JSON messages the listener logged with `prefix`.
fn heard(log: &str, prefix: &str) -> Vec<Value> {
    log.lines()
        .filter_map(|l| l.split_once(prefix))
        .filter_map(|(_, json)| serde_json::from_str(json.trim()).ok())
        .collect()
}

#[test]
fn classifications_and_detections_of_the_simulated_camera_arrive() {
    let project = vision_project();
    let out = project.run(&["dev", "--mode", "simulation", "--for", "8"]);
    assert_success(&out, "mecha10 dev --mode simulation");
    let log = project.log("listener");

    let classified = heard(&log, "heard: ");
    assert!(
        classified.len() >= 3,
        "too few classifications:\n{log}\n{}",
        text(&out)
    );
    // The first frame may be stamped 0: the start of the simulated clock, now that a fresh
    // session's first messages are no longer lost.
    let mut last_stamp: Option<u64> = None;
    for c in &classified {
        assert_eq!(c["label"], "red", "{c}");
        assert_eq!(c["class_index"], 0, "{c}");
        assert_eq!(c["model"], "models/colours/model.onnx", "{c}");
        let top = c["top_k"].as_array().expect("top_k");
        assert_eq!(top.len(), 3, "three classes: {c}");
        assert_eq!(top[0]["label"], "red");
        let confidence = c["confidence"].as_f64().expect("confidence");
        assert!(confidence > 0.5 && confidence <= 1.0, "{c}");
        // Stamped with the frames' own (simulated) time, one frame each.
        let stamp = c["frame_timestamp_ns"].as_u64().expect("stamp");
        assert!(last_stamp.is_none_or(|last| stamp > last), "{c}");
        last_stamp = Some(stamp);
    }

    let detected = heard(&log, "heard on /vision/object/detections: ");
    assert!(
        detected.len() >= 3,
        "too few detections:\n{log}\n{}",
        project.log("object-detector")
    );
    for d in &detected {
        assert_eq!(
            (d["frame_width"].as_u64(), d["frame_height"].as_u64()),
            (Some(320), Some(240))
        );
        let boxes = d["detections"].as_array().expect("detections");
        // 320x240 letterboxed into 64x64: scale 0.2, 8 rows of padding above and below. The
        // overlapping second `box` goes to NMS, the weak one to the threshold.
        let summary: Vec<(String, [f64; 4])> = boxes
            .iter()
            .map(|b| {
                let r = &b["bbox"];
                let at = |k: &str| (r[k].as_f64().expect("number") * 1000.0).round() / 1000.0;
                (
                    b["label"].as_str().unwrap_or_default().to_string(),
                    [at("x"), at("y"), at("width"), at("height")],
                )
            })
            .collect();
        assert_eq!(
            summary,
            [
                ("box".to_string(), [110.0, 95.0, 100.0, 50.0]),
                ("ball".to_string(), [30.0, 40.0, 40.0, 40.0]),
            ],
            "{d}"
        );
        assert_eq!(boxes[0]["class_index"], 0);
        assert!((boxes[0]["confidence"].as_f64().unwrap_or(0.0) - 0.9).abs() < 1e-6);
    }
    // The detector's status goes out too; the bridge kept running.
    assert!(
        project.log("simulation-bridge").contains("simulating"),
        "{}",
        project.log("simulation-bridge")
    );
}

#[test]
fn a_missing_model_stops_only_its_node_as_a_config_error_and_build_names_the_file() {
    let project = vision_project();
    std::fs::remove_file(project.path("models/spots/model.onnx")).expect("remove");
    let build = project.run(&["build"]);
    assert_fails_with(
        &build,
        1,
        &[
            "configs/nodes/@mecha10/object-detector/config.json",
            "dev.model",
            "models/spots/model.onnx: not found",
            "mecha10 models import spots",
        ],
    );
    // A model that is there but corrupt passes the file check and fails when the node
    // opens it: exit 78, not restarted, the others keep running.
    project.write("models/spots/model.onnx", "this is not an onnx file");
    let out = project.run(&["dev", "--mode", "simulation", "--for", "8"]);
    let all = text(&out);
    assert_eq!(out.status.code(), Some(1), "{all}");
    assert!(
        all.contains("object-detector failed on its config (exit code 78); not restarting it"),
        "{all}"
    );
    assert!(all.contains("models/spots/model.onnx"), "{all}");
    assert!(!all.contains("restarting object-detector"), "{all}");
    assert!(
        !heard(&project.log("listener"), "heard: ").is_empty(),
        "the classifier kept running:\n{}",
        project.log("listener")
    );
}

#[test]
fn camera_frames_in_jpeg_are_classified() {
    let project = vision_project();
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["camera"] = serde_json::json!({
            "nodes": ["@mecha10/camera", "@mecha10/image-classifier", "@mecha10/listener"]
        });
    });
    let section = r#"{ "source": { "directory": "captures" }, "format": "jpeg", "fps": 10, "resolution": [64, 48] }"#;
    project.write(
        "configs/nodes/@mecha10/camera/config.json",
        &format!("{{ \"dev\": {section}, \"production\": {section} }}"),
    );
    let out = project.run(&["dev", "--mode", "camera", "--for", "5"]);
    assert_success(&out, "mecha10 dev --mode camera");
    let classified = heard(&project.log("listener"), "heard: ");
    assert!(
        classified.len() >= 3,
        "too few classifications:\n{}\n{}",
        project.log("listener"),
        project.log("camera")
    );
    assert!(
        classified.iter().all(|c| c["label"] == "green"),
        "{classified:?}"
    );
}
