//! `mecha10 models demo`: a colour classifier built on this machine, so the vision nodes can
//! be tried with nothing from outside (no model host, no PyPI).
//!
//! It is a demo, and says so: it names the colour nearest the frame's average colour, and
//! recognises no objects. The graph is `ReduceMean` over the image's height and width (the
//! mean R, G and B, pixels scaled to 0..1), then one linear layer, `MatMul` and `Add`, whose
//! weights make class `k`'s score `SHARPNESS * (2 c_k·x - |c_k|²)` for the palette colour
//! `c_k` and the mean colour `x`. That is `SHARPNESS * (|x|² - |x - c_k|²)`, so the highest
//! score is the nearest colour, and the classifier's softmax is a confidence that falls as
//! the mean colour lies between two palette colours.
//!
//! The file is written by [`super::onnx_graph`], in Rust, rather than by Python's `onnx` in
//! the project's `.venv` as our test fixtures are: the graph is four operators, and writing it
//! here means `models demo` works without Python or a package index. Its bytes are the same
//! on every machine, so `models list` and `info` know the demo by its SHA-256.
//!
//! Beside the model it writes `pictures/`, solid colours for `@mecha10/camera`'s directory
//! source; the camera's default test pattern, eight colour bars, averages to `gray`.

use std::path::Path;

use anyhow::Context as _;
use mecha10_core::messages::{Image, ImageEncoding};

use super::install::{self, CreatedDirs};
use super::manifest::{self, ChannelOrder, Manifest, OutputLayout, Resize, Task};
use super::onnx_file::{check_onnx, sha256_file};
use super::onnx_graph::{Model, Node, Tensor};
use super::{model_dir, shown, LABELS_FILE, MODEL_FILE};

/// The demo's directory under `models/`, and the name a node's config gives it.
pub(crate) const NAME: &str = "colour-demo";

/// The classes, in output order: each label and its colour (R, G, B in 0..1).
const PALETTE: [(&str, [f32; 3]); 9] = [
    ("red", [1.0, 0.0, 0.0]),
    ("green", [0.0, 1.0, 0.0]),
    ("blue", [0.0, 0.0, 1.0]),
    ("yellow", [1.0, 1.0, 0.0]),
    ("cyan", [0.0, 1.0, 1.0]),
    ("magenta", [1.0, 0.0, 1.0]),
    ("white", [1.0, 1.0, 1.0]),
    ("gray", [0.5, 0.5, 0.5]),
    ("black", [0.0, 0.0, 0.0]),
];

/// Scales the scores: a pure colour's nearest palette colour wins by 0.75 or more before
/// scaling, which 10 makes a confidence above 0.99.
const SHARPNESS: f32 = 10.0;

/// The input, `[width, height]`: frames are stretched to it, and only their mean matters.
const INPUT_SIZE: [u32; 2] = [32, 32];

/// The pictures for the camera's directory source, played in name order.
const PICTURES: [(&str, [u8; 3]); 6] = [
    ("1-red.png", [230, 20, 20]),
    ("2-yellow.png", [240, 220, 30]),
    ("3-green.png", [20, 200, 40]),
    ("4-cyan.png", [30, 210, 220]),
    ("5-blue.png", [20, 40, 230]),
    ("6-magenta.png", [220, 30, 210]),
];

/// The pictures' directory inside `models/colour-demo/`.
const PICTURES_DIR: &str = "pictures";

/// What the demo is, in the words its output, its ONNX `doc_string` and `models info` use.
pub(crate) const ABOUT: &str = "a demo that names the colour nearest the frame's average colour (red, green, blue, yellow, cyan, magenta, white, gray, black); it recognises no objects";

/// The demo's graph.
fn model() -> Model {
    let [width, height] = INPUT_SIZE.map(i64::from);
    let classes = PALETTE.len() as i64;
    // weights[channel][class] = 2 c, bias[class] = -|c|², both times SHARPNESS.
    let weights = (0..3)
        .flat_map(|channel| {
            PALETTE
                .iter()
                .map(move |(_, c)| SHARPNESS * 2.0 * c[channel])
        })
        .collect();
    let bias = PALETTE
        .iter()
        .map(|(_, c)| -SHARPNESS * c.iter().map(|v| v * v).sum::<f32>())
        .collect();
    Model {
        graph_name: "colour_demo",
        doc: format!("mecha10 models demo: {ABOUT}."),
        metadata: vec![
            ("mecha10.demo", "colour".to_string()),
            (
                "labels",
                PALETTE
                    .iter()
                    .map(|(l, _)| *l)
                    .collect::<Vec<_>>()
                    .join(","),
            ),
        ],
        opset: 13,
        nodes: vec![
            Node {
                op_type: "ReduceMean",
                inputs: vec!["image"],
                outputs: vec!["mean_rgb"],
                int_lists: vec![("axes", vec![2, 3])],
                ints: vec![("keepdims", 0)],
            },
            Node {
                op_type: "MatMul",
                inputs: vec!["mean_rgb", "palette_weights"],
                outputs: vec!["palette_scores"],
                int_lists: vec![],
                ints: vec![],
            },
            Node {
                op_type: "Add",
                inputs: vec!["palette_scores", "palette_bias"],
                outputs: vec!["logits"],
                int_lists: vec![],
                ints: vec![],
            },
        ],
        initializers: vec![
            Tensor {
                name: "palette_weights",
                dims: vec![3, classes],
                values: weights,
            },
            Tensor {
                name: "palette_bias",
                dims: vec![classes],
                values: bias,
            },
        ],
        input: ("image", vec![1, 3, height, width]),
        output: ("logits", vec![1, classes]),
    }
}

/// The demo model's file, as `models demo` writes it.
pub(crate) fn model_bytes() -> Vec<u8> {
    model().encode()
}

fn labels() -> String {
    PALETTE.iter().map(|(l, _)| format!("{l}\n")).collect()
}

/// Pixels in 0..1 as they are (mean 0, std 1), RGB, stretched.
fn manifest(sha256: &str) -> Manifest {
    Manifest {
        task: Task::Classification,
        input_size: INPUT_SIZE,
        preprocessing: manifest::preprocessing(
            [0.0; 3],
            [1.0; 3],
            ChannelOrder::Rgb,
            Resize::Stretch,
        ),
        output: OutputLayout::Logits,
        // There is no address to give: the file was built here.
        source: Some(manifest::ModelSource {
            url: None,
            sha256: Some(sha256.to_owned()),
        }),
    }
}

/// Whether `models/<name>/model.onnx` is the demo's file, by its SHA-256.
pub(crate) fn is_demo(model: &Path) -> bool {
    use sha2::Digest as _;
    let want = super::onnx_file::hex(&sha2::Sha256::digest(model_bytes()));
    matches!(sha256_file(model), Ok((sha, _)) if sha == want)
}

pub(crate) fn run(root: &Path, force: bool) -> anyhow::Result<()> {
    let dir = model_dir(root, NAME)?;
    let model = dir.join(MODEL_FILE);
    let complete = [MODEL_FILE, LABELS_FILE, manifest::MANIFEST_FILE]
        .iter()
        .all(|f| dir.join(f).is_file());
    if model.is_file() && !force {
        if !is_demo(&model) {
            anyhow::bail!(
                "cannot build the demo: {} is already there and is another model\n  = hint: pass --force to replace it with the demo",
                shown(root, &model)
            );
        }
        if complete {
            let written = write_pictures(&dir)?;
            println!(
                "{} is already there; nothing to do{}.",
                shown(root, &model),
                if written > 0 {
                    format!(" but the {written} missing picture(s), written again")
                } else {
                    String::new()
                }
            );
            return Ok(());
        }
    }
    let created = CreatedDirs::create(&dir)?;
    let part = dir.join(".model.onnx.part");
    std::fs::write(&part, model_bytes())
        .with_context(|| format!("cannot write {}", part.display()))?;
    if let Err(e) = check_onnx(&part) {
        let _ = std::fs::remove_file(&part);
        return Err(e.context("the demo model came out malformed"));
    }
    let (sha, size) = sha256_file(&part)?;
    install::install(&dir, &part, created, &labels(), &manifest(&sha))?;
    write_pictures(&dir)?;
    println!(
        "Built {NAME} ({size} bytes) into {}: {MODEL_FILE}, {LABELS_FILE}, config.json; nothing was downloaded",
        shown(root, &dir)
    );
    println!("  sha256 {sha} (recorded in config.json)");
    println!("  It is {ABOUT}.");
    println!(
        "  The camera's test pattern (colour bars) averages to gray; {}/ has {} solid colours for its directory source.",
        shown(root, &dir.join(PICTURES_DIR)),
        PICTURES.len()
    );
    println!("Try it on the camera:");
    println!("  mecha10 add camera --mode dev");
    println!("  mecha10 add image-classifier --mode dev");
    println!(
        "  then in configs/nodes/@mecha10/image-classifier/config.json, in dev and production: \"model\": {{ \"name\": \"{NAME}\" }}"
    );
    if !mecha10_vision::BackendKind::Tract.is_built() {
        // This binary runs `auto` on onnxruntime: say so before `dev` fails on a missing .venv.
        println!("  mecha10 setup      # this mecha10 has no tract backend (`--features tract`), so the classifier runs on onnxruntime from .venv");
    }
    println!("  mecha10 dev        # and in another terminal: mecha10 topics echo /vision/classification");
    Ok(())
}

/// Writes the pictures that are missing; how many it wrote.
fn write_pictures(dir: &Path) -> anyhow::Result<usize> {
    let pictures = dir.join(PICTURES_DIR);
    std::fs::create_dir_all(&pictures)
        .with_context(|| format!("cannot create {}", pictures.display()))?;
    let mut written = 0;
    for (name, rgb) in PICTURES {
        let path = pictures.join(name);
        if path.is_file() {
            continue;
        }
        let (width, height) = (64, 48);
        let raw = Image {
            width,
            height,
            timestamp_ns: 0,
            encoding: ImageEncoding::Rgb8,
            data: rgb.repeat((width * height) as usize),
        };
        let png = raw
            .encode(ImageEncoding::Png, 100)
            .with_context(|| format!("cannot encode {name}"))?;
        std::fs::write(&path, png.data)
            .with_context(|| format!("cannot write {}", path.display()))?;
        written += 1;
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_vision::{BackendOptions, Classifier, Frame, ModelConfig, ModelRef};

    /// The demo as `models demo` writes it, in a temporary project, loaded as the classifier
    /// node loads it (`auto`: tract, which the tests' build has).
    fn demo_classifier() -> (tempfile::TempDir, Classifier) {
        let root = tempfile::tempdir().unwrap();
        run(root.path(), false).unwrap();
        let config = ModelConfig {
            model: Some(ModelRef {
                name: NAME.into(),
                use_int8: false,
            }),
            ..ModelConfig::default()
        };
        let resolved = config.resolve(root.path(), Task::Classification).unwrap();
        let classifier = Classifier::load(resolved, &BackendOptions::default()).unwrap();
        (root, classifier)
    }

    fn label_of(classifier: &mut Classifier, width: u32, pixels: &[[u8; 3]]) -> (String, f32) {
        let rgb: Vec<u8> = pixels.iter().flatten().copied().collect();
        let height = (pixels.len() as u32) / width;
        let c = classifier
            .classify(Frame::new(&rgb, width, height).unwrap(), 3)
            .unwrap();
        (c.label, c.confidence)
    }

    #[test]
    fn the_demo_names_solid_colours_and_the_test_patterns_average() {
        let (_root, mut classifier) = demo_classifier();
        for (label, rgb) in PALETTE {
            let pixel = rgb.map(|v| (v * 255.0).round() as u8);
            let (got, confidence) = label_of(&mut classifier, 8, &[pixel; 48]);
            assert_eq!(got, label);
            assert!(confidence > 0.99, "{label}: {confidence}");
        }
        for (name, rgb) in PICTURES {
            let (got, _) = label_of(&mut classifier, 8, &[rgb; 48]);
            assert!(name.contains(&got), "{name} is {got}");
        }
        // The camera's eight colour bars, as it draws them in a row.
        let bars = mecha10_nodes::camera::TEST_PATTERN_BARS;
        let frame: Vec<[u8; 3]> = (0..8).flat_map(|_| bars).collect();
        assert_eq!(label_of(&mut classifier, 8, &frame).0, "gray");
    }

    #[test]
    fn the_demo_is_known_by_its_bytes_and_a_second_run_keeps_them() {
        let root = tempfile::tempdir().unwrap();
        run(root.path(), false).unwrap();
        let dir = root.path().join("models").join(NAME);
        assert!(is_demo(&dir.join(MODEL_FILE)));
        let manifest = manifest::read(&dir).unwrap();
        let (sha, _) = sha256_file(&dir.join(MODEL_FILE)).unwrap();
        assert_eq!(manifest::recorded_sha256(&manifest), Some(sha.as_str()));
        assert_eq!(
            std::fs::read_to_string(dir.join(LABELS_FILE)).unwrap(),
            "red\ngreen\nblue\nyellow\ncyan\nmagenta\nwhite\ngray\nblack\n"
        );
        assert_eq!(
            std::fs::read_dir(dir.join(PICTURES_DIR)).unwrap().count(),
            6
        );
        run(root.path(), false).unwrap();
        // Another model under the name is not replaced without --force.
        std::fs::write(dir.join(MODEL_FILE), b"not the demo").unwrap();
        let e = run(root.path(), false).unwrap_err().to_string();
        assert!(e.contains("is another model"), "{e}");
        run(root.path(), true).unwrap();
        assert!(is_demo(&dir.join(MODEL_FILE)));
    }
}
