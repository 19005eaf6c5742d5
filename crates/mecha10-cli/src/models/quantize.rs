//! `models quantize`: onnxruntime's dynamic int8 quantization, run by the project's `.venv`.

use std::path::Path;
use std::process::Command;

use anyhow::Context as _;

use super::{model_dir, shown, INT8_FILE, MODEL_FILE};

/// Weights to int8 (`QInt8`); activations are quantized at run time, so no calibration data
/// is needed.
const QUANTIZE: &str = r#"
import sys
from onnxruntime.quantization import QuantType, quantize_dynamic
quantize_dynamic(sys.argv[1], sys.argv[2], weight_type=QuantType.QInt8)
"#;

pub(crate) fn quantize(root: &Path, name: &str) -> anyhow::Result<()> {
    let dir = model_dir(root, name)?;
    let model = dir.join(MODEL_FILE);
    if !model.is_file() {
        anyhow::bail!(
            "cannot quantize `{name}`: {} does not exist\n  = hint: `mecha10 models pull {name}` or `mecha10 models import {name} FILE` puts it there",
            shown(root, &model)
        );
    }
    let python = crate::venv::python(root);
    if !python.exists() {
        anyhow::bail!(
            "cannot quantize `{name}`: the project has no Python environment ({} is missing)\n  = hint: run `mecha10 setup` to create .venv with onnxruntime",
            shown(root, &python)
        );
    }
    let part = dir.join(".model-int8.onnx.part");
    eprintln!(
        "Quantizing {} to int8 with {}",
        shown(root, &model),
        shown(root, &python)
    );
    let out = Command::new(&python)
        .arg("-c")
        .arg(QUANTIZE)
        .arg(&model)
        .arg(&part)
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    if !out.status.success() {
        let _ = std::fs::remove_file(&part);
        let output = String::from_utf8_lossy(&out.stderr).into_owned()
            + &String::from_utf8_lossy(&out.stdout);
        let missing = output.contains("No module named 'onnxruntime'")
            || output.contains("No module named 'onnx'");
        let hint = if missing {
            "onnxruntime is not installed in .venv: run `mecha10 setup`"
        } else {
            "the Python output above says why; a model onnxruntime cannot load cannot be quantized"
        };
        anyhow::bail!(
            "cannot quantize `{name}`: onnxruntime's quantize_dynamic failed ({}):\n{}\n  = hint: {hint}",
            out.status,
            crate::venv::output_tail(&output, 20)
        );
    }
    let int8 = dir.join(INT8_FILE);
    std::fs::rename(&part, &int8)
        .with_context(|| format!("cannot move {} to {}", part.display(), int8.display()))?;
    let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    println!(
        "Wrote {} ({}; the float model is {}). Nodes use it with \"model\": {{\"name\": \"{name}\", \"use_int8\": true}}.",
        shown(root, &int8),
        super::download::bytes(size(&int8)),
        super::download::bytes(size(&model)),
    );
    Ok(())
}
