//! `mecha10 models demo` end to end: the colour classifier it builds with nothing from outside,
//! run by `@mecha10/image-classifier` on `@mecha10/camera`'s frames in `mecha10 dev`, as the
//! command's own output tells a user to; and the file checked by ONNX's own tools.

mod support;

use serde_json::{json, Value};
use support::{assert_success, text, TestProject};

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The labels the listener logged from `/vision/classification`, in order.
fn labels_heard(project: &TestProject) -> Vec<String> {
    project
        .log("listener")
        .lines()
        .filter_map(|l| l.split_once("heard: "))
        .filter_map(|(_, json)| serde_json::from_str::<Value>(json.trim()).ok())
        .filter_map(|c| c["label"].as_str().map(str::to_string))
        .collect()
}

fn both(section: Value) -> String {
    json!({ "dev": section.clone(), "production": section }).to_string()
}

#[test]
fn models_demo_builds_a_colour_classifier_offline_that_labels_the_cameras_frames() {
    let project = TestProject::init("robot");
    let out = project.run(&["models", "demo"]);
    assert_success(&out, "mecha10 models demo");
    let said = stdout(&out);
    for needle in [
        "Built colour-demo",
        "nothing was downloaded",
        "names the colour nearest the frame's average colour",
        "it recognises no objects",
        "mecha10 add camera --mode dev",
        "mecha10 add image-classifier --mode dev",
        "\"model\": { \"name\": \"colour-demo\" }",
    ] {
        assert!(said.contains(needle), "lacks {needle:?}:\n{}", text(&out));
    }
    for file in [
        "model.onnx",
        "labels.txt",
        "config.json",
        "pictures/1-red.png",
    ] {
        assert!(
            project.path("models/colour-demo").join(file).is_file(),
            "{file}"
        );
    }
    let again = project.run(&["models", "demo"]);
    assert_success(&again, "mecha10 models demo, again");
    assert!(stdout(&again).contains("nothing to do"), "{}", text(&again));
    let list = project.run(&["models", "list"]);
    assert!(
        stdout(&list)
            .contains("the colour demo (`mecha10 models demo`): names colours, not objects"),
        "{}",
        text(&list)
    );

    // What the output says to do.
    for node in ["camera", "image-classifier"] {
        let out = project.run(&["add", node, "--mode", "dev"]);
        assert_success(&out, &format!("mecha10 add {node} --mode dev"));
    }
    project.write(
        "configs/nodes/@mecha10/image-classifier/config.json",
        &both(json!({ "model": { "name": "colour-demo" } })),
    );
    // The dev mode's listener, to hear the labels.
    project.write(
        "configs/nodes/@mecha10/listener/config.json",
        &both(json!({ "topics": { "subscribes": [{ "input": "/vision/classification" }] } })),
    );
    assert_success(&project.run(&["build"]), "mecha10 build");

    // The camera's test pattern: eight colour bars, which average to gray.
    let out = project.run(&["dev", "--for", "5"]);
    assert_success(&out, "mecha10 dev with the test pattern");
    let heard = labels_heard(&project);
    assert!(
        heard.len() >= 3,
        "too few classifications:\n{}\n{}",
        project.log("listener"),
        project.log("image-classifier")
    );
    assert!(heard.iter().all(|l| l == "gray"), "{heard:?}");

    // The demo's pictures, through the camera's directory source: each is its colour.
    project.write(
        "configs/nodes/@mecha10/camera/config.json",
        &both(json!({ "source": { "directory": "models/colour-demo/pictures" }, "fps": 4 })),
    );
    let out = project.run(&["dev", "--for", "6"]);
    assert_success(&out, "mecha10 dev with the demo's pictures");
    let heard = labels_heard(&project);
    for colour in ["red", "yellow", "green", "cyan", "blue", "magenta"] {
        assert!(
            heard.iter().any(|l| l == colour),
            "no {colour} in {heard:?}\n{}",
            project.log("camera")
        );
    }
    // In the pictures' order, each label following the one before it (a frame may be dropped
    // between two runs of the model, or heard twice).
    let order = ["red", "yellow", "green", "cyan", "blue", "magenta"];
    let place = |l: &str| {
        order
            .iter()
            .position(|o| *o == l)
            .expect("a picture's colour")
    };
    for pair in heard.windows(2) {
        let (a, b) = (place(&pair[0]), place(&pair[1]));
        assert!(b == a || b == (a + 1) % 6 || b == (a + 2) % 6, "{heard:?}");
    }
}

#[test]
fn models_demo_is_a_valid_onnx_model_that_onnxruntime_runs_to_the_same_colours() {
    let project = TestProject::init("robot");
    assert_success(&project.run(&["models", "demo"]), "mecha10 models demo");
    let venv = support::shared_test_venv();
    let script = r#"
import sys
import numpy as np
import onnx
import onnxruntime as ort

path = sys.argv[1]
model = onnx.load(path)
onnx.checker.check_model(model, full_check=True)
print("doc:", model.doc_string)
labels = open(sys.argv[2]).read().split()
session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
for name, rgb in [("red", (1, 0, 0)), ("cyan", (0, 1, 1)), ("gray", (0.5, 0.5, 0.5))]:
    image = np.ones((1, 3, 32, 32), np.float32) * np.array(rgb, np.float32).reshape(1, 3, 1, 1)
    logits = session.run(None, {"image": image})[0]
    print(name, "->", labels[int(np.argmax(logits))])
"#;
    let dir = project.path("models/colour-demo");
    let out = std::process::Command::new(venv.join("bin/python"))
        .arg("-c")
        .arg(script)
        .arg(dir.join("model.onnx"))
        .arg(dir.join("labels.txt"))
        .output()
        .expect("run python");
    assert_success(&out, "onnx.checker and onnxruntime on the demo");
    let said = stdout(&out);
    assert!(said.contains("recognises no objects"), "{said}");
    for line in ["red -> red", "cyan -> cyan", "gray -> gray"] {
        assert!(said.contains(line), "lacks {line:?}:\n{said}");
    }
}
