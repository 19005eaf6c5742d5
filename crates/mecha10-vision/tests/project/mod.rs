//! A throwaway project directory with models in it, and the small models the tests build.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use mecha10_vision::{BackendKind, BackendOptions};

use crate::python;

/// The small models of `make_models.py`, built once per test binary.
pub fn small_models() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("vision-small-models-{}", std::process::id()));
        python::venv().make_models(&dir);
        dir
    })
}

/// `W`, `B` and the detector's anchors, as `make_models.py` wrote them.
#[derive(Debug, serde::Deserialize)]
pub struct SmallModelValues {
    pub w: [[f32; 4]; 3],
    pub b: [f32; 4],
    pub detections: Vec<[f32; 6]>,
}

pub fn small_model_values() -> SmallModelValues {
    let text = std::fs::read_to_string(small_models().join("models.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A project root in a temp dir.
pub struct TestProject {
    dir: tempfile::TempDir,
}

impl TestProject {
    pub fn new() -> TestProject {
        TestProject {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    pub fn root(&self) -> &Path {
        self.dir.path()
    }

    /// Writes `contents` at `relative`, creating directories.
    pub fn write(&self, relative: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.root().join(relative);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, contents).unwrap();
        path
    }

    /// Copies `model` to `relative`.
    pub fn copy(&self, model: &Path, relative: &str) -> PathBuf {
        let bytes = std::fs::read(model).unwrap();
        self.write(relative, bytes)
    }

    /// `models/<name>/` with the given model file, labels and manifest.
    pub fn named_model(&self, name: &str, model: &Path, labels: &[&str], manifest: &str) {
        self.copy(model, &format!("models/{name}/model.onnx"));
        self.write(
            &format!("models/{name}/labels.txt"),
            labels.join("\n") + "\n",
        );
        self.write(&format!("models/{name}/config.json"), manifest);
    }

    /// Backend options for this project, loading the test venv's onnxruntime.
    pub fn options(&self) -> BackendOptions {
        BackendOptions {
            project_root: self.root().to_path_buf(),
            onnxruntime_library: Some(python::venv().onnxruntime_library()),
            threads: Some(1),
        }
    }
}

/// The backends this build has.
#[cfg(feature = "onnxruntime")]
pub const BACKENDS: &[BackendKind] = &[BackendKind::Tract, BackendKind::Onnxruntime];
/// The backends this build has.
#[cfg(not(feature = "onnxruntime"))]
pub const BACKENDS: &[BackendKind] = &[BackendKind::Tract];

/// A deterministic RGB8 image with edges and gradients.
pub fn test_image(width: u32, height: u32) -> Vec<u8> {
    let mut rgb = Vec::with_capacity(width as usize * height as usize * 3);
    for y in 0..height {
        for x in 0..width {
            let inside = |cx: f32, cy: f32, r: f32| {
                let (dx, dy) = (x as f32 - cx * width as f32, y as f32 - cy * height as f32);
                (dx * dx + dy * dy).sqrt() < r * width as f32
            };
            let (r, g, b) = if inside(0.5, 0.33, 0.2) {
                (224, 172, 140)
            } else if inside(0.2, 0.7, 0.1) {
                (160, 110, 80)
            } else if inside(0.8, 0.75, 0.08) {
                (240, 200, 180)
            } else {
                (
                    (x * 255 / width) as u8,
                    (y * 255 / height) as u8,
                    (((x / 16 + y / 16) % 2) * 200) as u8,
                )
            };
            rgb.extend([r, g, b]);
        }
    }
    rgb
}
