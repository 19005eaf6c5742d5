//! Inference engines behind one trait.

use std::path::{Path, PathBuf};

use crate::config::BackendKind;
use crate::error::{Error, Result};

#[cfg(feature = "onnxruntime")]
pub(crate) mod onnxruntime;
#[cfg(feature = "onnxruntime")]
pub use onnxruntime::loaded_onnxruntime_library;
#[cfg(feature = "tract")]
pub(crate) mod tract;

/// One output of a model run: its shape and its values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputTensor {
    /// The dimensions, outermost first.
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values.
    pub data: Vec<f32>,
}

/// An ONNX model loaded for one fixed input shape, `[1, 3, height, width]`.
pub trait InferenceBackend: Send {
    /// Runs the model on one NCHW `f32` tensor of the shape it was loaded for.
    fn run(&mut self, input: &[f32]) -> Result<Vec<OutputTensor>>;

    /// `tract` or `onnxruntime`.
    fn name(&self) -> &'static str;
}

/// How to load a backend.
#[derive(Debug, Clone, Default)]
pub struct BackendOptions {
    /// The project root; the onnxruntime backend looks for the library in its `.venv`.
    pub project_root: PathBuf,
    /// The onnxruntime library to load, ahead of `ORT_DYLIB_PATH` and the `.venv`.
    pub onnxruntime_library: Option<PathBuf>,
    /// Threads for one inference (onnxruntime's intra-op threads); `None` for the engine's
    /// default. tract runs on the calling thread.
    pub threads: Option<usize>,
}

/// The model file and the input it is loaded for, plus how to talk about it in errors.
#[derive(Debug, Clone)]
pub struct LoadRequest<'a> {
    /// The `.onnx` file to open.
    pub path: &'a Path,
    /// The file as errors name it.
    pub shown: &'a Path,
    /// `[width, height]` of the input.
    pub input_size: [u32; 2],
    /// How to get a good copy of the model, for errors.
    pub hint: &'a str,
    /// The config field a bad model file belongs to.
    pub model_field: &'static str,
    /// The config field a bad input size belongs to.
    pub input_size_field: &'static str,
}

/// Loads `request.path` on the engine `kind` stands for ([`BackendKind::engine`]), input
/// fixed to `[1, 3, h, w]`. An engine this build lacks is [`Error::BackendUnavailable`],
/// saying how to get it.
pub fn load_backend(
    kind: BackendKind,
    request: &LoadRequest<'_>,
    options: &BackendOptions,
) -> Result<Box<dyn InferenceBackend>> {
    let loaded: Result<Box<dyn InferenceBackend>> = match built_engine(kind)? {
        #[cfg(feature = "tract")]
        BackendKind::Tract => tract::TractBackend::load(request).map(|b| Box::new(b) as _),
        #[cfg(feature = "onnxruntime")]
        BackendKind::Onnxruntime => {
            onnxruntime::OrtBackend::load(request, options).map(|b| Box::new(b) as _)
        }
        // `built_engine` gives only an engine this build has; this arm is the others.
        other => {
            let _ = (request, options);
            Err(not_built(other))
        }
    };
    loaded.map_err(|error| match error {
        // The config said `auto`, not `onnxruntime`: say why that is onnxruntime here, and
        // the other way to run the model.
        Error::BackendUnavailable {
            backend: "onnxruntime",
            reason,
            looked_for,
        } if kind == BackendKind::Auto => Error::BackendUnavailable {
            backend: "onnxruntime",
            reason: format!("{reason}; `\"auto\"` is onnxruntime in this build of mecha10, which has no tract backend: reinstalling mecha10 with `{TRACT_INSTALL}` gives it the pure-Rust one, which needs no .venv"),
            looked_for,
        },
        other => other,
    })
}

/// The install that has the tract backend.
const TRACT_INSTALL: &str = "cargo install --path crates/mecha10-cli --locked --features tract";

/// The engine `kind` stands for, if this build has it; else the error that says how to get it.
pub(crate) fn built_engine(kind: BackendKind) -> Result<BackendKind> {
    if kind.is_built() {
        Ok(kind.engine())
    } else {
        Err(not_built(kind.engine()))
    }
}

/// The error for a config that asks for `engine` in a build without it.
fn not_built(engine: BackendKind) -> Error {
    let reason = match engine {
        BackendKind::Tract => {
            let instead = if BackendKind::Onnxruntime.is_built() {
                ", or use `\"backend\": \"onnxruntime\"` (or `\"auto\"`) after `mecha10 setup`"
            } else {
                ""
            };
            format!(
                "this build of mecha10 has no tract backend (its cargo feature `tract`); reinstall \
                 mecha10 with `{TRACT_INSTALL}`{instead}"
            )
        }
        _ => {
            let instead = if BackendKind::Tract.is_built() {
                "; use `\"backend\": \"tract\"` (or `\"auto\"`)"
            } else {
                ""
            };
            format!(
                "this build of mecha10 has no onnxruntime backend (cargo feature `onnxruntime` \
                 of mecha10-vision){instead}"
            )
        }
    };
    Error::BackendUnavailable {
        backend: engine.as_str(),
        reason,
        looked_for: Vec::new(),
    }
}

/// A panic caught from an engine, as the reason of an error.
#[cfg_attr(not(any(feature = "tract", feature = "onnxruntime")), allow(dead_code))]
pub(crate) fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    let text = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string());
    format!("the engine panicked: {text}")
}

/// The `libonnxruntime.so*` (or `.dylib`) files `pip install onnxruntime` put in the venv at
/// `venv`, newest Python first; the onnxruntime backend loads the first.
pub fn onnxruntime_libraries_in_venv(venv: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(pythons) = std::fs::read_dir(venv.join("lib")) else {
        return found;
    };
    let mut pythons: Vec<PathBuf> = pythons
        .flatten()
        .map(|entry| entry.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("python3"))
        })
        .collect();
    pythons.sort();
    pythons.reverse();
    for python in pythons {
        let capi = python.join("site-packages/onnxruntime/capi");
        let Ok(entries) = std::fs::read_dir(&capi) else {
            continue;
        };
        let mut libraries: Vec<PathBuf> = entries
            .flatten()
            .map(|entry| entry.path())
            .filter(|p| {
                p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                    n.starts_with("libonnxruntime.so")
                        || n.starts_with("libonnxruntime.") && n.ends_with(".dylib")
                })
            })
            .collect();
        libraries.sort();
        found.extend(libraries);
    }
    found
}

/// Checks a model's declared input shape (`None` for a symbolic dimension) against
/// `[1, 3, h, w]`; the error says what the model takes.
#[cfg_attr(not(any(feature = "tract", feature = "onnxruntime")), allow(dead_code))]
pub(crate) fn check_input_shape(dims: &[Option<i64>], request: &LoadRequest<'_>) -> Result<()> {
    let [w, h] = request.input_size;
    let shown = dims
        .iter()
        .map(|d| d.map_or("?".to_string(), |d| d.to_string()))
        .collect::<Vec<_>>()
        .join(", ");
    let refuse = |reason: String| Error::InputSize {
        field: request.input_size_field,
        path: request.shown.to_path_buf(),
        size: request.input_size,
        reason,
    };
    if dims.len() != 4 {
        return Err(refuse(format!(
            "its input is [{shown}]; an image model takes [batch, 3, height, width]"
        )));
    }
    let wanted = [1, 3, i64::from(h), i64::from(w)];
    let names = ["batch", "channels", "height", "width"];
    for ((dim, want), name) in dims.iter().zip(wanted).zip(names) {
        if let Some(dim) = dim {
            if *dim != want && !(name == "batch" && *dim <= 0) {
                return Err(refuse(format!(
                    "its input is [{shown}] (batch, channels, height, width): {name} is fixed at {dim}, not {want}"
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(size: [u32; 2]) -> LoadRequest<'static> {
        LoadRequest {
            path: Path::new("m.onnx"),
            shown: Path::new("m.onnx"),
            input_size: size,
            hint: "",
            model_field: "model",
            input_size_field: "input_size",
        }
    }

    /// What a build without tract says to a config that asks for it: where (`backend`) and how
    /// to get it. Rendered here in every build; the refusal itself needs a build without it.
    #[test]
    fn a_backend_the_build_lacks_is_a_located_config_error_that_says_how_to_get_it() {
        let text = "{\n  \"dev\": {\n    \"backend\": \"tract\"\n  }\n}";
        let document = mecha10_jsonc::Document::parse("config.json", text).unwrap();
        let node = mecha10_jsonc::JsonPath::root().key("dev");
        let error = not_built(BackendKind::Tract);
        assert_eq!(error.field(), Some("backend"));
        let located = error.locate(&document, &node).to_string();
        let expected = "config.json:3:16: dev.backend: tract backend unavailable: this build of \
                        mecha10 has no tract backend (its cargo feature `tract`); reinstall \
                        mecha10 with `cargo install --path crates/mecha10-cli --locked --features \
                        tract`";
        assert!(located.starts_with(expected), "{located}");
        if BackendKind::Onnxruntime.is_built() {
            assert!(
                located.contains(
                    ", or use `\"backend\": \"onnxruntime\"` (or `\"auto\"`) after `mecha10 setup`"
                ),
                "{located}"
            );
        }
        let error = not_built(BackendKind::Onnxruntime).to_string();
        assert!(
            error.starts_with(
                "onnxruntime backend unavailable: this build of mecha10 has no onnxruntime backend"
            ),
            "{error}"
        );
        // In this build, the engines it has load and the others are refused the same way.
        for kind in [
            BackendKind::Auto,
            BackendKind::Tract,
            BackendKind::Onnxruntime,
        ] {
            match built_engine(kind) {
                Ok(engine) => assert!(kind.is_built() && engine == kind.engine()),
                Err(e) => assert!(!kind.is_built() && e.field() == Some("backend"), "{e}"),
            }
        }
    }

    #[test]
    fn symbolic_and_matching_dims_are_taken() {
        let dims = [None, Some(3), None, Some(192)];
        assert!(check_input_shape(&dims, &request([192, 48])).is_ok());
    }

    #[test]
    fn a_fixed_dim_that_differs_is_refused_with_what_the_model_takes() {
        let dims = [Some(1), Some(3), Some(64), Some(64)];
        let error = check_input_shape(&dims, &request([32, 64])).unwrap_err();
        assert_eq!(
            error.to_string(),
            "m.onnx: cannot take input_size 32x64: its input is [1, 3, 64, 64] (batch, channels, height, width): width is fixed at 64, not 32"
        );
        assert_eq!(error.field(), Some("input_size"));
        let error = check_input_shape(&[Some(1), Some(10)], &request([32, 64])).unwrap_err();
        assert!(error
            .to_string()
            .contains("takes [batch, 3, height, width]"));
    }
}
