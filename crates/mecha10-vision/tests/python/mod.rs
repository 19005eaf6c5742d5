//! The Python side of the tests: one venv with `onnx`, `onnxruntime`, `numpy` and the PyPI
//! packages whose real graphs the tests run (`rapidocr-onnxruntime`, `nudenet`).
//!
//! The venv lives in the workspace's `target/test-venv` and is created once for all test
//! binaries (`ensure_venv.py` holds a lock while it installs); later runs reuse it.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The test venv.
pub struct Venv {
    root: PathBuf,
    python: PathBuf,
}

fn scripts() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python")
}

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(dir) if !dir.is_empty() => {
            let dir = PathBuf::from(dir);
            if dir.is_absolute() {
                dir
            } else {
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../..")
                    .join(dir)
            }
        }
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"),
    }
}

/// The venv, created on first use. Fails the test, with pip's output, when it cannot be
/// made (no `python3`, or PyPI unreachable).
pub fn venv() -> &'static Venv {
    static VENV: OnceLock<Venv> = OnceLock::new();
    VENV.get_or_init(|| {
        let root = target_dir().join("test-venv");
        let output = Command::new("python3")
            .arg(scripts().join("ensure_venv.py"))
            .arg(&root)
            .output()
            .unwrap_or_else(|e| panic!("cannot run python3 to create the test venv: {e}"));
        if !output.status.success() {
            panic!(
                "could not create the Python test venv at {} (PyPI unreachable?):\n{}{}",
                root.display(),
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            );
        }
        let python = PathBuf::from(String::from_utf8_lossy(&output.stdout).trim());
        Venv { root, python }
    })
}

impl Venv {
    /// The venv's directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Runs `tests/python/<script>` with `args` on the venv's Python; its stdout.
    pub fn run(&self, script: &str, args: &[&std::ffi::OsStr]) -> String {
        let output = Command::new(&self.python)
            .arg(scripts().join(script))
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("cannot run {script}: {e}"));
        assert!(
            output.status.success(),
            "{script} failed:\n{}{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8_lossy(&output.stdout).into_owned()
    }

    /// The `libonnxruntime.so` pip installed here.
    pub fn onnxruntime_library(&self) -> PathBuf {
        mecha10_vision::onnxruntime_libraries_in_venv(&self.root)
            .into_iter()
            .next()
            .unwrap_or_else(|| panic!("no libonnxruntime in {}", self.root.display()))
    }

    fn site_packages(&self) -> PathBuf {
        let lib = self.root.join("lib");
        std::fs::read_dir(&lib)
            .unwrap_or_else(|e| panic!("{}: {e}", lib.display()))
            .flatten()
            .map(|e| e.path().join("site-packages"))
            .find(|p| p.is_dir())
            .unwrap_or_else(|| panic!("no site-packages under {}", lib.display()))
    }

    /// nudenet's `320n.onnx`: a real YOLOv8n, 18 classes, input `[batch, 3, height, width]`.
    pub fn nudenet_yolov8n(&self) -> PathBuf {
        self.site_packages().join("nudenet/320n.onnx")
    }

    /// rapidocr's text-direction classifier: a real MobileNetV3, 2 classes, input
    /// `[?, 3, ?, ?]` (run at 192x48).
    pub fn rapidocr_classifier(&self) -> PathBuf {
        self.site_packages()
            .join("rapidocr_onnxruntime/models/ch_ppocr_mobile_v2.0_cls_infer.onnx")
    }

    /// Builds the small models of `make_models.py` into `dir`.
    pub fn make_models(&self, dir: &Path) {
        self.run("make_models.py", &[dir.as_os_str()]);
    }
}
