//! The spec's vision configs ("ML Models" in the generated README), exactly as written, run
//! by the real binary: they name `output` and `input` only, and the nodes keep their default
//! `status` topics. In a new project the one thing they lack is the models, which `mecha10
//! build` names with the command that gets each.

mod support;

use std::path::Path;

use serde_json::Value;
use support::{assert_fails_with, assert_success, text, TestProject};

/// The spec's `configs/nodes/@mecha10/image-classifier/config.json`, verbatim.
const SPEC_CLASSIFIER: &str = r#"{
"dev": {
"processing_rate_hz": 5,
"model": { "name": "mobilenet-v2" },
"topics": {
"publishes": [{ "output": "/vision/classification" }],
"subscribes": [{ "input": "/camera/rgb" }]
}
},
"production": {
"processing_rate_hz": 15,
"model": { "name": "mobilenet-v2" },
"topics": {
"publishes": [{ "output": "/vision/classification" }],
"subscribes": [{ "input": "/camera/rgb" }]
}
}
}"#;

/// The spec's `configs/nodes/@mecha10/object-detector/config.json`, verbatim.
const SPEC_DETECTOR: &str = r#"{
"dev": {
"model": { "name": "yolov8n" },
"confidence_threshold": 0.5,
"topics": {
"publishes": [{ "output": "/vision/object/detections" }],
"subscribes": [{ "input": "/camera/rgb" }]
}
},
"production": {
"model": { "name": "yolov8n" },
"confidence_threshold": 0.6,
"topics": {
"publishes": [{ "output": "/vision/object/detections" }],
"subscribes": [{ "input": "/camera/rgb" }]
}
}
}"#;

const CLASSIFIER_FILE: &str = "configs/nodes/@mecha10/image-classifier/config.json";
const DETECTOR_FILE: &str = "configs/nodes/@mecha10/object-detector/config.json";

/// A new project after the spec's steps: `mecha10 add` each node, then its config as the
/// spec writes it.
fn spec_project() -> TestProject {
    let project = TestProject::init("robot");
    for node in ["image-classifier", "object-detector"] {
        let out = project.run(&["add", node, "--mode", "simulation"]);
        assert_success(&out, &format!("mecha10 add {node}"));
    }
    project.write(CLASSIFIER_FILE, SPEC_CLASSIFIER);
    project.write(DETECTOR_FILE, SPEC_DETECTOR);
    project
}

/// The models `tests/fixtures/vision/make_models.py` builds, under the spec's names: a
/// classifier as `mobilenet-v2`, a YOLOv8-layout detector as `yolov8n`.
fn put_models(project: &TestProject) {
    let venv = support::shared_test_venv();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/vision/make_models.py");
    let built = project.path("built");
    let out = std::process::Command::new(venv.join("bin/python"))
        .arg(&script)
        .arg(&built)
        .arg(project.path("captures"))
        .output()
        .expect("run make_models.py");
    assert_success(&out, "make_models.py");
    support::copy_dir(&built.join("colours"), &project.path("models/mobilenet-v2"));
    support::copy_dir(&built.join("spots"), &project.path("models/yolov8n"));
}

#[test]
fn the_specs_vision_configs_are_accepted_and_want_only_their_models() {
    let project = spec_project();
    // Without models: the first thing `build` reports is the classifier's model, in `dev`,
    // with the command that gets it; nothing about the files' `topics`.
    let out = project.run(&["build"]);
    assert_fails_with(
        &out,
        1,
        &[
            CLASSIFIER_FILE,
            "dev.model",
            "models/mobilenet-v2/model.onnx: not found",
            "mecha10 models pull mobilenet-v2",
        ],
    );
    assert!(!text(&out).contains("topic"), "{}", text(&out));

    // With models, both environments of both files pass every check.
    put_models(&project);
    let out = project.run(&["build"]);
    assert_success(&out, "mecha10 build with the spec's vision configs");
    let out = project.run_env(&["build"], &[("MECHA10_ENVIRONMENT", "production")]);
    assert_success(&out, "mecha10 build in production");
}

/// "Using Custom ML Models", step 2: the section the spec writes, verbatim.
const SPEC_CUSTOM_MODEL: &str = r#"{
"model_path": "models/my-custom-model/model.onnx",
"labels_path": "models/my-custom-model/labels.txt",
"input_size": [224, 224],
"preprocessing": {
"mean": [0.485, 0.456, 0.406],
"std": [0.229, 0.224, 0.225],
"channel_order": "RGB"
}
}"#;

#[test]
fn the_specs_custom_model_section_is_accepted_without_a_model_name() {
    let project = TestProject::init("robot");
    let out = project.run(&["add", "image-classifier", "--mode", "simulation"]);
    assert_success(&out, "mecha10 add image-classifier");
    project.write(
        CLASSIFIER_FILE,
        &format!("{{ \"dev\": {SPEC_CUSTOM_MODEL}, \"production\": {SPEC_CUSTOM_MODEL} }}"),
    );
    // Step 1 downloads the files; any bytes do for the checks `build` makes.
    let out = project.run(&["build"]);
    assert_fails_with(&out, 1, &["models/my-custom-model/model.onnx"]);
    project.write("models/my-custom-model/model.onnx", "graph");
    project.write("models/my-custom-model/labels.txt", "cat\ndog\n");
    let out = project.run(&["build"]);
    assert_success(&out, "mecha10 build with the spec's custom model");
}

#[test]
fn the_specs_vision_configs_run_and_keep_the_default_status_topics() {
    let project = spec_project();
    put_models(&project);
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["simulation"]["nodes"] = serde_json::json!([
            "@mecha10/simulation-bridge",
            "@mecha10/image-classifier",
            "@mecha10/object-detector",
            "@mecha10/listener"
        ]);
    });
    let listener = r#"{ "topics": { "subscribes": [
        { "input": "/vision/classification" },
        { "detections": "/vision/object/detections" },
        { "classifier_status": "/vision/classifier/status" },
        { "detector_status": "/vision/detector/status" }
    ] } }"#;
    project.write(
        "configs/nodes/@mecha10/listener/config.json",
        &format!("{{ \"dev\": {listener}, \"production\": {listener} }}"),
    );
    let out = project.run(&["dev", "--mode", "simulation", "--for", "8"]);
    assert_success(&out, "mecha10 dev --mode simulation");
    let log = project.log("listener");
    let heard = |prefix: &str| -> Vec<Value> {
        log.lines()
            .filter_map(|l| l.split_once(prefix))
            .filter_map(|(_, json)| serde_json::from_str(json.trim()).ok())
            .collect()
    };
    let classified = heard("heard: ");
    assert!(!classified.is_empty(), "no classification:\n{log}");
    assert!(
        classified
            .iter()
            .all(|c| c["model"] == "models/mobilenet-v2/model.onnx"),
        "{classified:?}"
    );
    assert!(
        !heard("heard on /vision/object/detections: ").is_empty(),
        "no detections:\n{log}"
    );
    for (topic, model) in [
        (
            "/vision/classifier/status",
            "models/mobilenet-v2/model.onnx",
        ),
        ("/vision/detector/status", "models/yolov8n/model.onnx"),
    ] {
        let status = heard(&format!("heard on {topic}: "));
        let first = status
            .first()
            .unwrap_or_else(|| panic!("no status on {topic}:\n{log}"));
        assert_eq!(first["model"], model, "{first}");
        assert_eq!(first["backend"], "tract", "{first}");
    }
}

/// The first ```json block after the line `heading` in `readme`.
fn json_block_after(readme: &str, heading: &str) -> String {
    let (_, rest) = readme
        .split_once(&format!("\n{heading}\n"))
        .unwrap_or_else(|| panic!("no {heading:?} in the README"));
    let (_, block) = rest.split_once("```json\n").expect("a json block");
    let (block, _) = block.split_once("\n```").expect("the block's end");
    block.to_string()
}

#[test]
fn the_generated_readme_quotes_the_specs_vision_configs() {
    let project = TestProject::init("robot");
    let readme = project.read("README.md");
    for (file, spec) in [
        (CLASSIFIER_FILE, SPEC_CLASSIFIER),
        (DETECTOR_FILE, SPEC_DETECTOR),
    ] {
        let quoted = json_block_after(&readme, &format!("**Configure (`{file}`):**"));
        let quoted: Value = serde_json::from_str(&quoted).expect("the README's block");
        let spec: Value = serde_json::from_str(spec).expect("the spec's block");
        assert_eq!(quoted, spec, "{file}");
    }
}

#[test]
fn a_misspelt_topic_name_is_refused_as_the_configuration_guide_quotes_it() {
    let project = spec_project();
    put_models(&project);
    let readme = project.read("README.md");
    let block = json_block_after(&readme, &format!("**Configure (`{CLASSIFIER_FILE}`):**"));
    project.write(
        CLASSIFIER_FILE,
        &block.replacen("\"output\"", "\"ouput\"", 1),
    );
    let out = project.run(&["build"]);
    assert_fails_with(&out, 1, &["did you mean `output`?"]);
    let guide = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/architecture/CONFIGURATION.md"),
    )
    .expect("CONFIGURATION.md");
    let first = String::from_utf8_lossy(&out.stderr)
        .lines()
        .next()
        .unwrap_or_default()
        .to_string();
    assert!(
        guide.contains(&format!("  {first}\n")),
        "CONFIGURATION.md should quote:\n{first}"
    );
}
