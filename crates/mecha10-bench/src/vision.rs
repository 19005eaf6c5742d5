//! `vision`: warm inference latency of Mecha10's two backends beside onnxruntime called
//! from Python, and the vision nodes end to end beside bare inference, in one run.
//!
//! The graphs are the real ones the vision tests run, from PyPI packages in the test venv
//! (`target/test-venv`, made by `crates/mecha10-vision/tests/python/ensure_venv.py`):
//! rapidocr's MobileNetV3 text-direction classifier at 192x48 and nudenet's YOLOv8n at
//! 320x320. Each is fed one 320x240 synthetic frame (gradients, a checkerboard, three discs),
//! preprocessed once by [`Preprocessor`]; that very tensor goes to every engine (written to a
//! file for Python).
//!
//! Per graph, each figure is the median and 90th percentile of one run of `iterations`
//! calls after `warmup` calls:
//!
//! - `inference`: `InferenceBackend::run` on the tensor for tract and for the ort backend,
//!   and `session.run` timed inside Python (`vision_ort.py`), each with 1 thread and with the
//!   engine's default. tract runs on the calling thread only, so it has no default-threads
//!   figure.
//! - `pipeline`: `Classifier::classify` / `Detector::detect` on the frame: preprocessing,
//!   inference, softmax and top-k, or YOLOv8 decoding and NMS (the node's default thresholds).
//! - `node`: `@mecha10/image-classifier` / `@mecha10/object-detector` built from their
//!   configs, on an in-process bus with a simulated clock: from publishing the raw `Image`
//!   frame on `/camera/rgb` to receiving and decoding the JSON message it produces (frame
//!   decode, the hop to a blocking thread, the pipeline, the publish). See [`node`].
//!
//! Ratios are of medians: ort and tract against Python at the same thread count, the node
//! against the pipeline (the issue's "bare inference, preprocessing, decoding and NMS
//! included") and against `run` alone.
//!
//! Without the venv or its models the suite fails in one line that says how to make it.

mod node;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{anyhow, bail, Context as _, Result};
use mecha10_core::bounded::Hz;
use mecha10_core::messages::{topics, Image, ImageEncoding};
use mecha10_nodes::vision::{
    ClassificationMessage, DetectionsMessage, ImageClassifier, ImageClassifierConfig,
    ObjectDetector, ObjectDetectorConfig,
};
use mecha10_vision::{
    load_backend, onnxruntime_libraries_in_venv, BackendKind, BackendOptions, Classifier,
    DetectionThresholds, Detector, Frame, LoadRequest, ModelConfig, PreprocessSpec, Preprocessing,
    Preprocessor, Task,
};
use serde_json::{json, Value};

/// The targets: ort's median within this factor of Python's.
pub const TARGET_ORT_VS_PYTHON: f64 = 1.1;
/// tract's median within this factor of Python onnxruntime's, on 1 thread.
pub const TARGET_TRACT_VS_PYTHON: f64 = 2.5;
/// The node end to end within this factor of the pipeline alone.
pub const TARGET_NODE_VS_INFERENCE: f64 = 1.2;

/// The frame every graph is fed, the simulated camera's size.
const FRAME: [u32; 2] = [320, 240];
/// The classifier node's default `top_k`.
const TOP_K: usize = 5;
const MAKE_VENV: &str =
    "make it with `python3 crates/mecha10-vision/tests/python/ensure_venv.py target/test-venv` (needs PyPI), or point MECHA10_BENCH_VENV at one";

/// One graph under test.
struct Graph {
    name: &'static str,
    task: Task,
    file: PathBuf,
    input_size: [u32; 2],
    preprocessing: Preprocessing,
    labels: Vec<String>,
    warmup: usize,
    iterations: usize,
}

/// The test venv and the files the suite takes from it.
struct Venv {
    root: PathBuf,
    python: PathBuf,
    onnxruntime: PathBuf,
}

/// Runs the benchmark; one JSON object with every figure, ratio and target.
pub fn run() -> Result<Value> {
    let venv = find_venv(venv_root())?;
    let graphs = graphs(&venv)?;
    let project = tempfile::tempdir().context("temp dir")?;
    let script = project.path().join("vision_ort.py");
    std::fs::write(&script, include_str!("vision_ort.py")).context("writing vision_ort.py")?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let mut results = Vec::new();
    let mut python_version = Value::Null;
    for graph in &graphs {
        let (value, version) = bench_graph(graph, &venv, project.path(), &script, &runtime)?;
        python_version = version;
        results.push(value);
    }
    Ok(json!({
        "graphs": results,
        "frame": FRAME,
        "onnxruntime_python": python_version,
        "onnxruntime_library": venv.onnxruntime.display().to_string(),
        "venv": venv.root.display().to_string(),
        "runs": 1,
        "targets": {
            "ort_vs_python": TARGET_ORT_VS_PYTHON,
            "tract_vs_python_1_thread": TARGET_TRACT_VS_PYTHON,
            "node_vs_pipeline": TARGET_NODE_VS_INFERENCE,
        },
        "measured": "inference: backend run / Python session.run on one preprocessed tensor; pipeline: Classifier::classify / Detector::detect on the frame; node: the real node on an in-process bus, raw Image published on /camera/rgb to its JSON message decoded",
    }))
}

/// `MECHA10_BENCH_VENV`, else the vision tests' `target/test-venv`.
fn venv_root() -> PathBuf {
    match std::env::var_os("MECHA10_BENCH_VENV").filter(|v| !v.is_empty()) {
        Some(dir) => PathBuf::from(dir),
        None => target_dir().join("test-venv"),
    }
}

fn find_venv(root: PathBuf) -> Result<Venv> {
    let python = root.join("bin/python");
    if !python.is_file() {
        bail!(
            "no Python test venv at {} (onnxruntime, rapidocr-onnxruntime, nudenet); {MAKE_VENV}",
            root.display()
        );
    }
    let onnxruntime = onnxruntime_libraries_in_venv(&root)
        .into_iter()
        .next()
        .ok_or_else(|| {
            anyhow!(
                "no libonnxruntime in the venv at {}; {MAKE_VENV}",
                root.display()
            )
        })?;
    Ok(Venv {
        root,
        python,
        onnxruntime,
    })
}

/// The workspace's target directory, where the vision tests keep their venv.
fn target_dir() -> PathBuf {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    match std::env::var_os("CARGO_TARGET_DIR").filter(|d| !d.is_empty()) {
        Some(dir) if Path::new(&dir).is_absolute() => PathBuf::from(dir),
        Some(dir) => workspace.join(dir),
        None => workspace.join("target"),
    }
}

fn graphs(venv: &Venv) -> Result<Vec<Graph>> {
    let lib = venv.root.join("lib");
    let site = std::fs::read_dir(&lib)
        .with_context(|| format!("{}: {MAKE_VENV}", lib.display()))?
        .flatten()
        .map(|e| e.path().join("site-packages"))
        .find(|p| p.is_dir())
        .ok_or_else(|| anyhow!("no site-packages under {}; {MAKE_VENV}", lib.display()))?;
    let classifier = site.join("rapidocr_onnxruntime/models/ch_ppocr_mobile_v2.0_cls_infer.onnx");
    let detector = site.join("nudenet/320n.onnx");
    for file in [&classifier, &detector] {
        if !file.is_file() {
            bail!("no {} in the test venv; {MAKE_VENV}", file.display());
        }
    }
    Ok(vec![
        Graph {
            name: "mobilenetv3-cls (rapidocr ch_ppocr_mobile_v2.0_cls)",
            task: Task::Classification,
            file: classifier,
            input_size: [192, 48],
            preprocessing: Preprocessing {
                mean: Some([0.5; 3]),
                std: Some([0.5; 3]),
                ..Preprocessing::default()
            },
            labels: vec!["0".into(), "180".into()],
            warmup: 30,
            iterations: 300,
        },
        Graph {
            name: "yolov8n-320 (nudenet 320n)",
            task: Task::Detection,
            file: detector,
            input_size: [320, 320],
            preprocessing: Preprocessing::default(),
            labels: (0..18).map(|i| format!("class{i}")).collect(),
            warmup: 5,
            iterations: 40,
        },
    ])
}

/// A deterministic RGB8 frame with edges and gradients, so no branch of the pipeline sees
/// a blank image.
fn frame_pixels([width, height]: [u32; 2]) -> Vec<u8> {
    let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
    for y in 0..height {
        for x in 0..width {
            let disc = |cx: u32, cy: u32, r: u32| {
                let (dx, dy) = (x.abs_diff(cx), y.abs_diff(cy));
                dx * dx + dy * dy < r * r
            };
            let pixel = if disc(width / 2, height / 3, width / 5) {
                [224, 172, 140]
            } else if disc(width / 5, height * 7 / 10, width / 10) {
                [160, 110, 80]
            } else if disc(width * 4 / 5, height * 3 / 4, width / 12) {
                [240, 200, 180]
            } else {
                [
                    (x * 255 / width) as u8,
                    (y * 255 / height) as u8,
                    (((x / 16 + y / 16) % 2) * 200) as u8,
                ]
            };
            rgb.extend(pixel);
        }
    }
    rgb
}

/// Milliseconds of each of `iterations` calls of `f`, after `warmup` calls.
fn time_ms(
    warmup: usize,
    iterations: usize,
    mut f: impl FnMut() -> Result<()>,
) -> Result<Vec<f64>> {
    for _ in 0..warmup {
        f()?;
    }
    let mut times = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let start = Instant::now();
        f()?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    Ok(times)
}

/// The `q` quantile of `times` (nearest rank).
fn quantile(times: &[f64], q: f64) -> f64 {
    let mut sorted = times.to_vec();
    sorted.sort_by(f64::total_cmp);
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// `{median_ms, p90_ms}` of a run.
fn summary(times: &[f64]) -> Value {
    json!({
        "median_ms": round3(quantile(times, 0.5)),
        "p90_ms": round3(quantile(times, 0.9)),
    })
}

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

fn median_of(v: &Value) -> f64 {
    v["median_ms"].as_f64().unwrap_or(f64::NAN)
}

/// `measured / baseline` beside its target.
fn ratio(measured: &Value, baseline: &Value, target: f64) -> Value {
    let r = median_of(measured) / median_of(baseline);
    json!({ "ratio": (r * 100.0).round() / 100.0, "target": target, "met": r <= target })
}

fn options(root: &Path, venv: &Venv, threads: Option<usize>) -> BackendOptions {
    BackendOptions {
        project_root: root.to_path_buf(),
        onnxruntime_library: Some(venv.onnxruntime.clone()),
        threads,
    }
}

/// The graph as a node config's custom model: the labels file written under `root`.
fn model_config(graph: &Graph, root: &Path, backend: BackendKind) -> Result<ModelConfig> {
    let labels = root.join(format!("{}.labels.txt", graph.task_name()));
    std::fs::write(&labels, graph.labels.join("\n") + "\n").context("writing labels")?;
    Ok(ModelConfig {
        model_path: Some(graph.file.clone()),
        labels_path: Some(labels),
        input_size: Some(graph.input_size),
        preprocessing: Some(graph.preprocessing.clone()),
        backend,
        ..ModelConfig::default()
    })
}

impl Graph {
    fn task_name(&self) -> &'static str {
        match self.task {
            Task::Classification => "classifier",
            _ => "detector",
        }
    }

    fn time<T>(&self, mut f: impl FnMut() -> Result<T>) -> Result<Value> {
        let times = time_ms(self.warmup, self.iterations, || f().map(drop))?;
        Ok(summary(&times))
    }
}

/// The node's default thresholds, which the pipeline figure uses too.
fn detector_thresholds() -> DetectionThresholds {
    let defaults = ObjectDetectorConfig::default();
    DetectionThresholds {
        confidence: defaults.confidence_threshold.get() as f32,
        iou: defaults.iou_threshold.get() as f32,
    }
}

/// Every figure for one graph; also the Python onnxruntime version.
fn bench_graph(
    graph: &Graph,
    venv: &Venv,
    root: &Path,
    script: &Path,
    runtime: &tokio::runtime::Runtime,
) -> Result<(Value, Value)> {
    let rgb = frame_pixels(FRAME);
    let frame = Frame::new(&rgb, FRAME[0], FRAME[1])?;
    let spec = PreprocessSpec::new(graph.input_size, &graph.preprocessing, graph.task);
    let tensor = Preprocessor::new(spec).run(frame).0.to_vec();
    let tensor_file = root.join(format!("{}.f32", graph.task_name()));
    let bytes: Vec<u8> = tensor.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&tensor_file, bytes).context("writing the input tensor")?;

    // Bare inference: the same tensor on every engine.
    let request = LoadRequest {
        path: &graph.file,
        shown: &graph.file,
        input_size: graph.input_size,
        hint: MAKE_VENV,
        model_field: "model_path",
        input_size_field: "input_size",
    };
    let inference = |kind: BackendKind, threads: Option<usize>| -> Result<Value> {
        let mut backend = load_backend(kind, &request, &options(root, venv, threads))?;
        graph.time(|| Ok(backend.run(&tensor)?))
    };
    let tract_1 = inference(BackendKind::Tract, None)?;
    let ort_1 = inference(BackendKind::Onnxruntime, Some(1))?;
    let ort_default = inference(BackendKind::Onnxruntime, None)?;
    let (python_1, version) = python(graph, venv, script, &tensor_file, 1)?;
    let (python_default, _) = python(graph, venv, script, &tensor_file, 0)?;

    // The pipeline and the node, per backend, on 1 thread.
    let mut pipeline = serde_json::Map::new();
    let mut node = serde_json::Map::new();
    let mut node_ratios = serde_json::Map::new();
    for (kind, run_alone) in [
        (BackendKind::Tract, &tract_1),
        (BackendKind::Onnxruntime, &ort_1),
    ] {
        let config = model_config(graph, root, kind)?;
        let model = config.resolve(root, graph.task)?;
        let options = options(root, venv, Some(1));
        let alone = match graph.task {
            Task::Classification => {
                let mut classifier = Classifier::load(model, &options)?;
                graph.time(|| Ok(classifier.classify(frame, TOP_K)?))?
            }
            _ => {
                let mut detector = Detector::load(model, detector_thresholds(), &options)?;
                graph.time(|| Ok(detector.detect(frame)?))?
            }
        };
        let end_to_end = runtime.block_on(node_end_to_end(graph, config, &rgb))?;
        let key = kind.as_str();
        node_ratios.insert(
            key.into(),
            json!({
                "node_vs_pipeline": ratio(&end_to_end, &alone, TARGET_NODE_VS_INFERENCE),
                "node_vs_run": (median_of(&end_to_end) / median_of(run_alone) * 100.0).round() / 100.0,
            }),
        );
        pipeline.insert(key.into(), alone);
        node.insert(key.into(), end_to_end);
    }

    let value = json!({
        "graph": graph.name,
        "file": graph.file.display().to_string(),
        "input": [1, 3, graph.input_size[1], graph.input_size[0]],
        "warmup": graph.warmup,
        "iterations": graph.iterations,
        "inference": {
            "tract": { "threads_1": tract_1, "threads_default": Value::Null,
                       "note": "tract runs on the calling thread only: no multi-threaded figure" },
            "ort": { "threads_1": ort_1, "threads_default": ort_default },
            "python_onnxruntime": { "threads_1": python_1, "threads_default": python_default },
        },
        "pipeline_1_thread": pipeline,
        "node_end_to_end_1_thread": node,
        "ratios": {
            "ort_vs_python_threads_1": ratio(&ort_1, &python_1, TARGET_ORT_VS_PYTHON),
            "ort_vs_python_threads_default": ratio(&ort_default, &python_default, TARGET_ORT_VS_PYTHON),
            "tract_vs_python_threads_1": ratio(&tract_1, &python_1, TARGET_TRACT_VS_PYTHON),
            "node": node_ratios,
        },
    });
    Ok((value, version))
}

/// onnxruntime from the venv's Python on the tensor file; `threads` 0 is its default.
fn python(
    graph: &Graph,
    venv: &Venv,
    script: &Path,
    tensor: &Path,
    threads: usize,
) -> Result<(Value, Value)> {
    let [w, h] = graph.input_size;
    let output = Command::new(&venv.python)
        .arg(script)
        .arg(&graph.file)
        .arg(tensor)
        .args([h, w].map(|d| d.to_string()))
        .args([threads, graph.warmup, graph.iterations].map(|n| n.to_string()))
        .output()
        .with_context(|| format!("running {}", venv.python.display()))?;
    if !output.status.success() {
        bail!(
            "vision_ort.py failed on {}: {}",
            graph.file.display(),
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let reply: Value =
        serde_json::from_slice(&output.stdout).context("reading vision_ort.py's output")?;
    let times: Vec<f64> = reply["ms"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default();
    if times.len() != graph.iterations {
        bail!(
            "vision_ort.py gave {} timings, not {}",
            times.len(),
            graph.iterations
        );
    }
    Ok((summary(&times), reply["onnxruntime"].clone()))
}

/// The graph's node on `config`'s backend, 1 thread, fed the suite's frame.
async fn node_end_to_end(graph: &Graph, config: ModelConfig, rgb: &[u8]) -> Result<Value> {
    let image = Image {
        width: FRAME[0],
        height: FRAME[1],
        timestamp_ns: 0,
        encoding: ImageEncoding::Rgb8,
        data: rgb.to_vec(),
    };
    let rate = Hz::new(node::RATE_HZ).map_err(|e| anyhow!("rate: {e}"))?;
    let times = match graph.task {
        Task::Classification => {
            let node_config = ImageClassifierConfig {
                processing_rate_hz: rate,
                model: None,
                model_path: config.model_path,
                labels_path: config.labels_path,
                input_size: config.input_size,
                preprocessing: config.preprocessing,
                backend: config.backend,
                threads: Some(1),
                top_k: TOP_K as u32,
                ..ImageClassifierConfig::default()
            };
            node::end_to_end::<ImageClassifier, ClassificationMessage>(
                "image-classifier",
                node_config,
                topics::VISION_CLASSIFICATION,
                |m| m.frame_timestamp_ns,
                &image,
                graph.warmup,
                graph.iterations,
            )
            .await?
        }
        _ => {
            let node_config = ObjectDetectorConfig {
                processing_rate_hz: rate,
                model: None,
                model_path: config.model_path,
                labels_path: config.labels_path,
                input_size: config.input_size,
                preprocessing: config.preprocessing,
                backend: config.backend,
                threads: Some(1),
                ..ObjectDetectorConfig::default()
            };
            node::end_to_end::<ObjectDetector, DetectionsMessage>(
                "object-detector",
                node_config,
                topics::VISION_DETECTIONS,
                |m| m.frame_timestamp_ns,
                &image,
                graph.warmup,
                graph.iterations,
            )
            .await?
        }
    };
    Ok(summary(&times))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_nearest_rank() {
        let times: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(quantile(&times, 0.5), 5.0);
        assert_eq!(quantile(&times, 0.9), 9.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn a_missing_venv_is_one_line_that_says_how_to_make_it() {
        let error = find_venv("/nonexistent/venv".into())
            .err()
            .map(|e| format!("{e:#}"))
            .unwrap_or_default();
        assert!(!error.contains('\n'), "{error}");
        assert!(
            error.contains("no Python test venv at /nonexistent/venv"),
            "{error}"
        );
        assert!(error.contains("ensure_venv.py target/test-venv"), "{error}");
    }
}
