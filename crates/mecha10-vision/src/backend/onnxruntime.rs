//! The ONNX Runtime backend, through `ort` with `load-dynamic`: `libonnxruntime` is opened at
//! run time, never downloaded at build time.
//!
//! The library comes from, in order: [`BackendOptions::onnxruntime_library`], `ORT_DYLIB_PATH`,
//! or the project's `.venv` where `pip install onnxruntime` put it
//! (`.venv/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so*`). One process loads
//! one library: the first that loads is used for every later session.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use ort::session::Session;
use ort::value::{TensorRef, ValueType};

use super::{
    check_input_shape, onnxruntime_libraries_in_venv, panic_message, BackendOptions,
    InferenceBackend, LoadRequest, OutputTensor,
};
use crate::error::{Error, Result};

/// The environment variable naming the library, as `ort` itself reads it.
pub(crate) const ORT_DYLIB_PATH: &str = "ORT_DYLIB_PATH";

/// A model in an ONNX Runtime session.
#[derive(Debug)]
pub(crate) struct OrtBackend {
    session: Session,
    shape: [usize; 4],
    path: PathBuf,
}

/// The process's one ONNX Runtime environment, and the library it came from.
static ENVIRONMENT: OnceLock<(ort::environment::Environment, PathBuf)> = OnceLock::new();
/// Serialises first loads, so two nodes' threads do not both try to open a library.
static LOADING: Mutex<()> = Mutex::new(());

fn unavailable(reason: String, looked_for: Vec<PathBuf>) -> Error {
    Error::BackendUnavailable {
        backend: "onnxruntime",
        reason,
        looked_for,
    }
}

/// The library files to try, in order, and where each candidate came from.
fn candidates(options: &BackendOptions) -> Result<Vec<PathBuf>> {
    if let Some(path) = &options.onnxruntime_library {
        return Ok(vec![path.clone()]);
    }
    if let Some(path) = std::env::var_os(ORT_DYLIB_PATH).filter(|p| !p.is_empty()) {
        return Ok(vec![PathBuf::from(path)]);
    }
    let venv = options.project_root.join(".venv");
    let found = onnxruntime_libraries_in_venv(&venv);
    if found.is_empty() {
        let pattern = venv.join("lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so*");
        return Err(unavailable(
            format!(
                "no libonnxruntime found: looked for {} and {ORT_DYLIB_PATH} is not set; run `mecha10 setup` (or `pip install -r requirements.txt` in the project's .venv), or set {ORT_DYLIB_PATH}",
                pattern.display()
            ),
            vec![pattern],
        ));
    }
    Ok(found)
}

/// The library this process loaded for the onnxruntime backend, once one is.
pub fn loaded_onnxruntime_library() -> Option<&'static Path> {
    ENVIRONMENT.get().map(|(_, path)| path.as_path())
}

/// The process's environment, loading the library on first use.
fn environment(options: &BackendOptions) -> Result<&'static ort::environment::Environment> {
    if let Some((environment, _)) = ENVIRONMENT.get() {
        return Ok(environment);
    }
    let _guard = LOADING
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((environment, _)) = ENVIRONMENT.get() {
        return Ok(environment);
    }
    let candidates = candidates(options)?;
    let mut reasons = Vec::new();
    for path in &candidates {
        if !path.is_file() {
            reasons.push(format!("{}: not found", path.display()));
            continue;
        }
        // ort reports a library it cannot open as an error, but panics on some broken ones;
        // a node must get an error either way.
        let built = catch_unwind(AssertUnwindSafe(|| {
            ort::init_from(path)
                .map_err(|e| e.to_string())?
                .with_name("mecha10")
                .build()
                .map_err(|e| e.to_string())
        }))
        .unwrap_or_else(|panic| Err(panic_message(&*panic)));
        match built {
            Ok(environment) => {
                let (environment, _) = ENVIRONMENT.get_or_init(|| (environment, path.clone()));
                return Ok(environment);
            }
            Err(reason) => reasons.push(format!("{}: {reason}", path.display())),
        }
    }
    Err(unavailable(
        format!(
            "cannot load libonnxruntime: {}; run `mecha10 setup` to install onnxruntime into the project's .venv, or set {ORT_DYLIB_PATH} to a libonnxruntime.so of version 1.17 or newer",
            reasons.join("; ")
        ),
        candidates,
    ))
}

impl OrtBackend {
    pub(crate) fn load(request: &LoadRequest<'_>, options: &BackendOptions) -> Result<OrtBackend> {
        let environment = environment(options)?;
        let [w, h] = request.input_size;
        let corrupt = |reason: String| Error::CorruptModel {
            field: request.model_field,
            path: request.shown.to_path_buf(),
            reason,
            hint: request.hint.to_string(),
        };
        let session = catch_unwind(AssertUnwindSafe(|| {
            let mut builder = Session::builder(environment).map_err(|e| e.to_string())?;
            if let Some(threads) = options.threads {
                builder = builder
                    .with_intra_threads(threads)
                    .map_err(|e| e.to_string())?;
            }
            builder
                .commit_from_file(request.path)
                .map_err(|e| e.to_string())
        }))
        .unwrap_or_else(|panic| Err(panic_message(&*panic)))
        .map_err(corrupt)?;
        if session.inputs().is_empty() {
            return Err(corrupt("the graph has no inputs".to_string()));
        }
        if session.inputs().len() != 1 {
            return Err(Error::InputSize {
                field: request.input_size_field,
                path: request.shown.to_path_buf(),
                size: request.input_size,
                reason: format!(
                    "it has {} inputs; an image model has one",
                    session.inputs().len()
                ),
            });
        }
        if let ValueType::Tensor { shape, .. } = session.inputs()[0].dtype() {
            let dims: Vec<Option<i64>> = shape.iter().map(|d| (*d >= 0).then_some(*d)).collect();
            check_input_shape(&dims, request)?;
        }
        Ok(OrtBackend {
            session,
            shape: [1, 3, h as usize, w as usize],
            path: request.shown.to_path_buf(),
        })
    }
}

impl InferenceBackend for OrtBackend {
    fn run(&mut self, input: &[f32]) -> Result<Vec<OutputTensor>> {
        let failed = |reason: String, path: &Path| Error::Inference {
            path: path.to_path_buf(),
            reason,
        };
        let tensor = TensorRef::from_array_view((self.shape, input))
            .map_err(|e| failed(e.to_string(), &self.path))?;
        let outputs = self
            .session
            .run(ort::inputs![tensor])
            .map_err(|e| failed(e.to_string(), &self.path))?;
        let mut tensors = Vec::with_capacity(outputs.len());
        for (name, value) in outputs.iter() {
            let (shape, data) = value
                .try_extract_tensor::<f32>()
                .map_err(|e| failed(format!("output `{name}` is not f32: {e}"), &self.path))?;
            tensors.push(OutputTensor {
                shape: shape.iter().map(|d| (*d).max(0) as usize).collect(),
                data: data.to_vec(),
            });
        }
        Ok(tensors)
    }

    fn name(&self) -> &'static str {
        "onnxruntime"
    }
}
