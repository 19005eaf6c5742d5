//! The `tract-onnx` backend: pure Rust, in a build with the cargo feature `tract`.

use std::panic::{catch_unwind, AssertUnwindSafe};

use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::Factoid;

use super::{check_input_shape, panic_message, InferenceBackend, LoadRequest, OutputTensor};
use crate::error::{Error, Result};

/// A model optimised by tract for one input shape.
#[derive(Debug)]
pub(crate) struct TractBackend {
    state: TypedSimpleState,
    shape: [usize; 4],
    path: std::path::PathBuf,
}

impl TractBackend {
    pub(crate) fn load(request: &LoadRequest<'_>) -> Result<TractBackend> {
        let [w, h] = request.input_size;
        let shape = [1, 3, h as usize, w as usize];
        // tract asserts on some malformed graphs instead of returning an error; a bad file
        // must come back as an error, not end the node.
        let plan = catch_unwind(AssertUnwindSafe(|| plan(request, shape)))
            .unwrap_or_else(|panic| Err(Stage::Parse(panic_message(&*panic))))
            .map_err(|stage| match stage {
                Stage::Parse(reason) => Error::CorruptModel {
                    field: request.model_field,
                    path: request.shown.to_path_buf(),
                    reason,
                    hint: request.hint.to_string(),
                },
                Stage::Shape(error) => error,
                Stage::Optimise(reason) => Error::InputSize {
                    field: request.input_size_field,
                    path: request.shown.to_path_buf(),
                    size: request.input_size,
                    reason: format!("tract cannot run it at [1, 3, {h}, {w}]: {reason}"),
                },
            })?;
        let state = plan.spawn().map_err(|e| Error::CorruptModel {
            field: request.model_field,
            path: request.shown.to_path_buf(),
            reason: format!("{e:#}"),
            hint: request.hint.to_string(),
        })?;
        Ok(TractBackend {
            state,
            shape,
            path: request.shown.to_path_buf(),
        })
    }
}

/// Where loading failed, which decides the error.
enum Stage {
    Parse(String),
    Shape(Error),
    Optimise(String),
}

fn plan(
    request: &LoadRequest<'_>,
    shape: [usize; 4],
) -> std::result::Result<Arc<TypedSimplePlan>, Stage> {
    // Intermediate `value_info` shapes keep the export's symbols (`batch`, `height`) that
    // fixing the input does not reach, and then fail to unify with it; tract infers them.
    let model = tract_onnx::onnx()
        .with_ignore_value_info(true)
        .model_for_path(request.path)
        .map_err(|e| Stage::Parse(format!("{e:#}")))?;
    if model.inputs.is_empty() {
        // An empty or truncated file decodes as a graph of nothing.
        return Err(Stage::Parse("the graph has no inputs".to_string()));
    }
    if model.inputs.len() != 1 {
        return Err(Stage::Shape(Error::InputSize {
            field: request.input_size_field,
            path: request.shown.to_path_buf(),
            size: request.input_size,
            reason: format!(
                "it has {} inputs; an image model has one",
                model.inputs.len()
            ),
        }));
    }
    let fact = model
        .input_fact(0)
        .map_err(|e| Stage::Parse(format!("{e:#}")))?;
    let dims: Vec<Option<i64>> = fact
        .shape
        .dims()
        .map(|d| d.concretize().and_then(|d| d.to_i64().ok()))
        .collect();
    if !(fact.shape.is_open() && dims.is_empty()) {
        check_input_shape(&dims, request).map_err(Stage::Shape)?;
    }
    let fixed = InferenceFact::dt_shape(f32::datum_type(), shape);
    model
        .with_input_fact(0, fixed)
        .and_then(|model| model.into_optimized())
        .and_then(|model| model.into_runnable())
        .map_err(|e| Stage::Optimise(format!("{e:#}")))
}

impl InferenceBackend for TractBackend {
    fn run(&mut self, input: &[f32]) -> Result<Vec<OutputTensor>> {
        let failed = |reason: String| Error::Inference {
            path: self.path.clone(),
            reason,
        };
        let tensor =
            Tensor::from_shape(&self.shape, input).map_err(|e| failed(format!("{e:#}")))?;
        let outputs = self
            .state
            .run(tvec![tensor.into_tvalue()])
            .map_err(|e| failed(format!("{e:#}")))?;
        outputs
            .iter()
            .map(|value| {
                let floats = value.cast_to::<f32>()?;
                let view = floats.to_plain_array_view::<f32>()?;
                Ok(OutputTensor {
                    shape: view.shape().to_vec(),
                    data: view.iter().copied().collect(),
                })
            })
            .collect::<TractResult<Vec<_>>>()
            .map_err(|e| failed(format!("{e:#}")))
    }

    fn name(&self) -> &'static str {
        "tract"
    }
}
