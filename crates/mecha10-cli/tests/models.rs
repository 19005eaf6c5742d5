//! `mecha10 models`: pull from a local HTTP server, import, list, info and quantize, on a
//! tiny real ONNX model (`tests/fixtures/models/tiny-classifier.onnx`, made by the script
//! beside it).

mod support;

use std::io::{BufRead as _, BufReader, Write as _};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Output;

use sha2::{Digest, Sha256};
use support::{assert_fails_with, assert_success, text, TestProject};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/models/tiny-classifier.onnx")
}

fn fixture_bytes() -> Vec<u8> {
    std::fs::read(fixture()).expect("fixture model")
}

fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// What the test server answers.
enum Reply {
    Ok(Vec<u8>),
    Status(u16),
    /// Announces `announced` bytes, sends `body`, and closes.
    Truncated {
        body: Vec<u8>,
        announced: usize,
    },
}

/// Serves `replies` to successive connections on 127.0.0.1, then stops. Returns the base URL.
fn serve(replies: Vec<Reply>) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let port = listener.local_addr().expect("addr").port();
    std::thread::spawn(move || {
        for reply in replies {
            let Ok((mut stream, _)) = listener.accept() else {
                return;
            };
            let mut reader = BufReader::new(stream.try_clone().expect("clone"));
            let mut line = String::new();
            while reader.read_line(&mut line).is_ok_and(|n| n > 0) && line != "\r\n" {
                line.clear();
            }
            let (head, body) = match reply {
                Reply::Ok(body) => (
                    format!("HTTP/1.1 200 OK\r\nContent-Length: {}\r\n", body.len()),
                    body,
                ),
                Reply::Status(code) => (
                    format!("HTTP/1.1 {code} Nope\r\nContent-Length: 0\r\n"),
                    Vec::new(),
                ),
                Reply::Truncated { body, announced } => (
                    format!("HTTP/1.1 200 OK\r\nContent-Length: {announced}\r\n"),
                    body,
                ),
            };
            let _ = stream.write_all(format!("{head}Connection: close\r\n\r\n").as_bytes());
            let _ = stream.write_all(&body);
        }
    });
    format!("http://127.0.0.1:{port}")
}

/// The manifest as JSON, after checking that the vision nodes' parser reads it as written.
fn manifest(p: &TestProject, name: &str) -> serde_json::Value {
    let text = p.read(&format!("models/{name}/config.json"));
    let json: serde_json::Value = serde_json::from_str(&text).expect("manifest json");
    let read = mecha10_vision::ModelManifest::parse("config.json", &text).unwrap_or_else(|e| {
        panic!("the vision crate cannot read models/{name}/config.json: {e}\n{text}")
    });
    let source = read.source.as_ref().expect("a source");
    assert_eq!(source.sha256.as_deref(), json["source"]["sha256"].as_str());
    assert_eq!(source.url.as_deref(), json["source"]["url"].as_str());
    // The vision crate holds mean and std as f32: compare those as numbers, the rest exactly.
    let mut again = serde_json::to_value(&read).expect("encode");
    let mut written = json.clone();
    for key in ["mean", "std"] {
        let theirs = again["preprocessing"][key].take();
        let ours = written["preprocessing"][key].take();
        let close = (0..3).all(|i| {
            (theirs[i].as_f64().unwrap_or(f64::NAN) - ours[i].as_f64().unwrap_or(f64::NAN)).abs()
                < 1e-6
        });
        assert!(close, "{key}: the vision crate reads {theirs} for {ours}");
    }
    assert_eq!(
        again, written,
        "the vision crate reads models/{name}/config.json differently"
    );
    json
}

/// Exactly one `mecha10:` line, the first of stderr.
fn assert_one_error_line(out: &Output, starts: &str) {
    let err = stderr(out);
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("mecha10:")).collect();
    assert_eq!(errors.len(), 1, "{}", text(out));
    assert!(
        errors[0].starts_with(starts),
        "{:?} does not start with {starts:?}\n{}",
        errors[0],
        text(out)
    );
}

fn assert_no_model(p: &TestProject, name: &str) {
    let dir = p.path(&format!("models/{name}"));
    assert!(
        !dir.join("model.onnx").exists(),
        "{name}: model.onnx was kept"
    );
    assert!(
        !dir.join(".model.onnx.part").exists(),
        "{name}: the partial download was kept"
    );
    assert!(
        !dir.exists(),
        "{name}: an empty models/{name}/ was left behind"
    );
}

#[test]
fn pull_from_a_mirror_writes_model_labels_and_manifest() {
    let p = TestProject::init("robot");
    let bytes = fixture_bytes();
    let url = format!(
        "{}/yolov8n.onnx",
        serve(vec![Reply::Ok(bytes.clone()), Reply::Ok(bytes.clone())])
    );
    let out = p.run(&["models", "pull", "yolov8n", "--url", &url]);
    assert_success(&out, "models pull");
    assert!(stdout(&out).contains("Pulled yolov8n"), "{}", text(&out));
    assert!(
        stdout(&out).contains("not verified: the catalog has no published hash"),
        "{}",
        text(&out)
    );

    assert_eq!(
        std::fs::read(p.path("models/yolov8n/model.onnx")).unwrap(),
        bytes
    );
    let labels = p.read("models/yolov8n/labels.txt");
    assert_eq!(labels.lines().count(), 80);
    assert_eq!(labels.lines().next(), Some("person"));
    assert_eq!(
        manifest(&p, "yolov8n"),
        serde_json::json!({
            "task": "detection",
            "input_size": [640, 640],
            "preprocessing": {
                "mean": [0.0, 0.0, 0.0],
                "std": [1.0, 1.0, 1.0],
                "channel_order": "RGB",
                "resize": "letterbox"
            },
            "output": "yolov8",
            "source": { "url": url, "sha256": sha256(&bytes) }
        })
    );

    let again = p.run(&["models", "pull", "yolov8n", "--url", &url]);
    assert_success(&again, "second models pull");
    assert!(stdout(&again).contains("already there"), "{}", text(&again));

    // A model directory missing a file is filled again.
    std::fs::remove_file(p.path("models/yolov8n/labels.txt")).unwrap();
    let refill = p.run(&["models", "pull", "yolov8n", "--url", &url]);
    assert_success(&refill, "models pull after labels.txt was removed");
    assert!(
        stdout(&refill).contains("Pulled yolov8n"),
        "{}",
        text(&refill)
    );
    assert_eq!(p.read("models/yolov8n/labels.txt").lines().count(), 80);
}

#[test]
fn pull_checks_the_sha256_given_on_the_command_line() {
    let p = TestProject::init("robot");
    let bytes = fixture_bytes();
    let base = serve(vec![Reply::Ok(bytes.clone()), Reply::Ok(bytes.clone())]);
    let url = format!("{base}/m.onnx");
    let wrong = "0".repeat(64);
    let out = p.run(&[
        "models", "pull", "yolov8n", "--url", &url, "--sha256", &wrong,
    ]);
    assert_fails_with(
        &out,
        1,
        &[&format!(
            "its sha256 is {}, but --sha256 says {wrong}",
            sha256(&bytes)
        )],
    );
    assert_one_error_line(&out, "mecha10: the file downloaded for `yolov8n` from");
    assert_no_model(&p, "yolov8n");

    let right = sha256(&bytes).to_uppercase();
    let out = p.run(&[
        "models", "pull", "yolov8n", "--url", &url, "--sha256", &right,
    ]);
    assert_success(&out, "models pull --sha256");
    assert!(
        stdout(&out).contains("(verified against --sha256)"),
        "{}",
        text(&out)
    );
}

#[test]
fn pull_of_a_model_with_a_published_size_and_hash_refuses_other_bytes() {
    let p = TestProject::init("robot");
    let bytes = fixture_bytes();
    let url = format!(
        "{}/mobilenetv2-7.onnx",
        serve(vec![Reply::Ok(bytes.clone())])
    );
    let out = p.run(&["models", "pull", "mobilenet-v2", "--url", &url]);
    assert_fails_with(
        &out,
        1,
        &[&format!(
            "it is {} bytes, but the catalog says 14246826",
            bytes.len()
        )],
    );
    assert_no_model(&p, "mobilenet-v2");
}

#[test]
fn pull_reports_an_http_error_in_one_line_with_the_import_hint() {
    let p = TestProject::init("robot");
    let url = format!("{}/missing.onnx", serve(vec![Reply::Status(404)]));
    let out = p.run(&["models", "pull", "yolov8n", "--url", &url]);
    assert_fails_with(
        &out,
        1,
        &[
            &format!("mecha10: cannot download `yolov8n` from {url}: the server answered HTTP 404 (not found)"),
            "= hint: fetch the file another way (a browser, another machine) and run `mecha10 models import yolov8n FILE`",
        ],
    );
    assert_one_error_line(&out, "mecha10: cannot download");
    assert_no_model(&p, "yolov8n");
}

#[test]
fn pull_reports_a_refused_connection_with_the_import_hint() {
    let p = TestProject::init("robot");
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("http://127.0.0.1:{port}/m.onnx");
    let out = p.run(&["models", "pull", "yolov8n", "--url", &url]);
    assert_fails_with(
        &out,
        1,
        &[
            &format!("cannot download `yolov8n` from {url}: the connection was refused"),
            "mecha10 models import yolov8n FILE",
        ],
    );
    assert_one_error_line(&out, "mecha10: cannot download");
    assert_no_model(&p, "yolov8n");
}

#[test]
fn pull_of_a_truncated_response_keeps_nothing() {
    let p = TestProject::init("robot");
    let bytes = fixture_bytes();
    let half = bytes[..bytes.len() / 2].to_vec();
    let url = format!(
        "{}/m.onnx",
        serve(vec![Reply::Truncated {
            body: half,
            announced: bytes.len()
        }])
    );
    let out = p.run(&["models", "pull", "yolov8n", "--url", &url]);
    assert_fails_with(
        &out,
        1,
        &[
            "cannot download `yolov8n`",
            "mecha10 models import yolov8n FILE",
        ],
    );
    assert_one_error_line(&out, "mecha10: cannot download");
    assert_no_model(&p, "yolov8n");
}

#[test]
fn pull_of_a_page_that_is_not_onnx_keeps_nothing() {
    let p = TestProject::init("robot");
    let url = format!(
        "{}/m.onnx",
        serve(vec![Reply::Ok(b"<html>sign in first</html>".to_vec())])
    );
    let out = p.run(&["models", "pull", "yolov8n", "--url", &url]);
    assert_fails_with(&out, 1, &["is not an ONNX model: it is text"]);
    assert_no_model(&p, "yolov8n");
}

#[test]
fn pull_of_a_name_not_in_the_catalog_is_a_usage_error() {
    let p = TestProject::init("robot");
    let out = p.run(&["models", "pull", "resnet-9000"]);
    assert_fails_with(
        &out,
        2,
        &[
            "`resnet-9000` is not in the catalog (`mobilenet-v2`, `yolov8n`)",
            "mecha10 models import resnet-9000 FILE",
        ],
    );
    let out = p.run(&["models", "pull", "../escape"]);
    assert_fails_with(&out, 2, &["`../escape` cannot name a model"]);
}

#[test]
fn import_of_a_catalog_model_uses_the_catalog_manifest() {
    let p = TestProject::init("robot");
    let out = p.run(&["models", "import", "yolov8n", fixture().to_str().unwrap()]);
    assert_success(&out, "models import yolov8n");
    let m = manifest(&p, "yolov8n");
    assert_eq!(m["task"], "detection");
    assert_eq!(
        m["source"]["url"],
        "https://huggingface.co/Kalray/yolov8/resolve/main/yolov8n.onnx"
    );
    assert_eq!(m["source"]["sha256"], sha256(&fixture_bytes()));
    assert_eq!(p.read("models/yolov8n/labels.txt").lines().count(), 80);

    let again = p.run(&["models", "import", "yolov8n", fixture().to_str().unwrap()]);
    assert_fails_with(
        &again,
        1,
        &["models/yolov8n/model.onnx is already there", "--force"],
    );
    let forced = p.run(&[
        "models",
        "import",
        "yolov8n",
        fixture().to_str().unwrap(),
        "--force",
    ]);
    assert_success(&forced, "models import --force");

    let custom = p.run(&[
        "models",
        "import",
        "yolov8n",
        fixture().to_str().unwrap(),
        "--force",
        "--task",
        "detection",
    ]);
    assert_fails_with(&custom, 2, &["`yolov8n` is a catalog model"]);
}

#[test]
fn import_of_a_catalog_model_with_a_published_hash_checks_it() {
    let p = TestProject::init("robot");
    let out = p.run(&[
        "models",
        "import",
        "mobilenet-v2",
        fixture().to_str().unwrap(),
    ]);
    assert_fails_with(
        &out,
        1,
        &[
            "but the catalog says 14246826",
            "import it under another name",
        ],
    );
    assert_no_model(&p, "mobilenet-v2");
}

#[test]
fn import_of_a_custom_model_writes_its_manifest() {
    let p = TestProject::init("robot");
    p.write("my-labels.txt", "red\r\ngreen  \nblue\n\n");
    let out = p.run(&[
        "models",
        "import",
        "colours",
        fixture().to_str().unwrap(),
        "--labels",
        "my-labels.txt",
        "--task",
        "classification",
        "--input-size",
        "4,4",
        "--output",
        "probabilities",
        "--channel-order",
        "BGR",
    ]);
    assert_success(&out, "models import colours");
    assert_eq!(p.read("models/colours/labels.txt"), "red\ngreen\nblue\n");
    let m = manifest(&p, "colours");
    assert_eq!(
        m,
        serde_json::json!({
            "task": "classification",
            "input_size": [4, 4],
            "preprocessing": {
                "mean": [0.485, 0.456, 0.406],
                "std": [0.229, 0.224, 0.225],
                "channel_order": "BGR",
                "resize": "stretch"
            },
            "output": "probabilities",
            "source": { "url": format!("file://{}", fixture().display()), "sha256": sha256(&fixture_bytes()) }
        })
    );
}

#[test]
fn import_needs_what_a_custom_model_cannot_do_without() {
    let p = TestProject::init("robot");
    let file = fixture();
    let out = p.run(&["models", "import", "mine", file.to_str().unwrap()]);
    assert_fails_with(
        &out,
        2,
        &["--labels FILE, --task classification|detection and --input-size W,H"],
    );
    p.write("labels.txt", "a\n");
    let out = p.run(&[
        "models",
        "import",
        "mine",
        file.to_str().unwrap(),
        "--labels",
        "labels.txt",
        "--task",
        "detection",
        "--input-size",
        "4,4",
        "--output",
        "logits",
    ]);
    assert_fails_with(
        &out,
        2,
        &["--output logits does not go with --task detection"],
    );
    p.write(
        "not-a-model.onnx",
        "version https://git-lfs.github.com/spec/v1\noid sha256:abc\n",
    );
    let out = p.run(&[
        "models",
        "import",
        "mine",
        "not-a-model.onnx",
        "--labels",
        "labels.txt",
        "--task",
        "classification",
        "--input-size",
        "4,4",
    ]);
    assert_fails_with(
        &out,
        1,
        &["not-a-model.onnx is not an ONNX model: it is a Git LFS pointer"],
    );
    assert_no_model(&p, "mine");
}

#[test]
fn list_and_info_show_the_catalog_and_the_local_models() {
    let p = TestProject::init("robot");
    p.write("labels.txt", "a\nb\nc\n");
    let file = fixture();
    let out = p.run(&[
        "models",
        "import",
        "mine",
        file.to_str().unwrap(),
        "--labels",
        "labels.txt",
        "--task",
        "classification",
        "--input-size",
        "4,4",
    ]);
    assert_success(&out, "models import mine");

    let list = p.run(&["models", "list"]);
    assert_success(&list, "models list");
    let lines: Vec<String> = stdout(&list)
        .lines()
        .map(|l| l.split_whitespace().take(4).collect::<Vec<_>>().join(" "))
        .collect();
    assert_eq!(lines[0], "NAME TASK INPUT IN");
    assert_eq!(lines[1], "mobilenet-v2 classification 224x224 -");
    assert_eq!(lines[2], "yolov8n detection 640x640 -");
    assert_eq!(lines[3], "mine classification 4x4 yes");

    let info = p.run(&["models", "info", "mobilenet-v2"]);
    assert_success(&info, "models info mobilenet-v2");
    let text = stdout(&info);
    for needle in [
        "sha256:         c1c513582d56afceff8516c73804e484c81c6a830712ab6d682253f4a3cd042f (published)",
        "size:           14246826 bytes",
        "input size:     224x224",
        "preprocessing:  mean [0.485, 0.456, 0.406], std [0.229, 0.224, 0.225], RGB, resize stretch",
        "labels:         ImageNet-1k (1000 classes)",
        "none: `mecha10 models pull mobilenet-v2` downloads it",
    ] {
        assert!(text.contains(needle), "lacks {needle:?}:\n{text}");
    }
    let info = p.run(&["models", "info", "yolov8n"]);
    assert!(
        stdout(&info).contains("sha256:         unknown"),
        "{}",
        stdout(&info)
    );

    let info = p.run(&["models", "info", "mine"]);
    assert_success(&info, "models info mine");
    let text = stdout(&info);
    let sha = sha256(&fixture_bytes());
    for needle in [
        "not in the catalog (a local model)".to_string(),
        format!("model.onnx        319 bytes  sha256 {sha}  (as recorded)"),
        "model-int8.onnx  missing".to_string(),
        "(3 labels)".to_string(),
        "task:           classification".to_string(),
        format!("recorded sha256 {sha}"),
    ] {
        assert!(text.contains(&needle), "lacks {needle:?}:\n{text}");
    }

    let missing = p.run(&["models", "info", "nothing-here"]);
    assert_fails_with(
        &missing,
        1,
        &["no model `nothing-here`", "mecha10 models list"],
    );
}

#[test]
fn quantize_without_a_venv_says_to_run_setup() {
    let p = TestProject::init("robot");
    let out = p.run(&["models", "quantize", "mine"]);
    assert_fails_with(
        &out,
        1,
        &["cannot quantize `mine`: models/mine/model.onnx does not exist"],
    );
    p.write("labels.txt", "a\nb\nc\n");
    let import = p.run(&[
        "models",
        "import",
        "mine",
        fixture().to_str().unwrap(),
        "--labels",
        "labels.txt",
        "--task",
        "classification",
        "--input-size",
        "4,4",
    ]);
    assert_success(&import, "models import mine");
    let out = p.run(&["models", "quantize", "mine"]);
    assert_fails_with(
        &out,
        1,
        &["cannot quantize `mine`: the project has no Python environment (.venv/bin/python is missing)", "run `mecha10 setup`"],
    );
}

#[test]
fn every_models_command_has_help() {
    let p = TestProject::init("robot");
    for (args, needles) in [
        (
            vec!["models", "--help"],
            vec!["list", "info", "pull", "import", "demo", "quantize"],
        ),
        (
            vec!["models", "demo", "--help"],
            vec!["--force", "--project"],
        ),
        (vec!["models", "list", "--help"], vec!["--project"]),
        (vec!["models", "info", "--help"], vec!["<NAME>"]),
        (
            vec!["models", "pull", "--help"],
            vec!["--url", "--sha256", "--force"],
        ),
        (
            vec!["models", "import", "--help"],
            vec!["--labels", "--task", "--input-size", "--mean", "--resize"],
        ),
        (vec!["models", "quantize", "--help"], vec!["<NAME>"]),
    ] {
        let out = p.run(&args);
        assert_success(&out, &args.join(" "));
        for n in needles {
            assert!(
                stdout(&out).contains(n),
                "`{}` lacks {n}:\n{}",
                args.join(" "),
                text(&out)
            );
        }
    }
    let out = p.run(&["models", "pull"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
}

#[cfg(unix)]
#[test]
fn quantize_writes_an_int8_model_that_onnxruntime_runs() {
    let venv = support::shared_test_venv();
    let p = TestProject::init("robot");
    std::os::unix::fs::symlink(&venv, p.path(".venv")).expect("link .venv");
    p.write("labels.txt", "a\nb\nc\n");
    let import = p.run(&[
        "models",
        "import",
        "mine",
        fixture().to_str().unwrap(),
        "--labels",
        "labels.txt",
        "--task",
        "classification",
        "--input-size",
        "4,4",
    ]);
    assert_success(&import, "models import mine");
    let out = p.run(&["models", "quantize", "mine"]);
    assert_success(&out, "models quantize mine");
    assert!(
        stdout(&out).contains("Wrote models/mine/model-int8.onnx"),
        "{}",
        text(&out)
    );
    assert!(!p.path("models/mine/.model-int8.onnx.part").exists());

    // The int8 graph multiplies in integers and still gives the float model's answer,
    // 2 * mean(channel i) + i / 10, to within int8 rounding.
    let check = r#"
import sys, numpy as np, onnx, onnxruntime as ort
model = onnx.load(sys.argv[1])
ops = [n.op_type for n in model.graph.node]
assert "MatMulInteger" in ops, ops
x = np.stack([np.full((4, 4), v, np.float32) for v in (0.25, 0.5, 1.0)])[None]
y = ort.InferenceSession(sys.argv[1]).run(None, {"input": x})[0]
assert np.allclose(y, [[0.5, 1.1, 2.2]], atol=0.05), y
print("ok")
"#;
    let ran = std::process::Command::new(venv.join("bin/python"))
        .args(["-c", check])
        .arg(p.path("models/mine/model-int8.onnx"))
        .output()
        .expect("run the venv's python");
    assert_success(&ran, "checking model-int8.onnx with onnxruntime");

    // A model that onnxruntime cannot read shows Python's own error.
    p.write("models/broken/labels.txt", "a\n");
    std::fs::write(p.path("models/broken/model.onnx"), b"\x08\x08\x3a\x00").unwrap();
    let out = p.run(&["models", "quantize", "broken"]);
    assert_fails_with(
        &out,
        1,
        &[
            "cannot quantize `broken`: onnxruntime's quantize_dynamic failed",
            "Error",
        ],
    );
    assert!(!p.path("models/broken/model-int8.onnx").exists());
}
