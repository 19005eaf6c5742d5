//! The project's Python environment, `.venv`: where its interpreter is, and how a Python
//! tool's failure is shown. `mecha10 setup` makes it; `models quantize` runs in it.

use std::path::{Path, PathBuf};

/// The venv's directory under the project root.
pub(crate) const VENV_DIR: &str = ".venv";

/// The interpreter of the project's venv.
pub(crate) fn python(root: &Path) -> PathBuf {
    if cfg!(windows) {
        root.join(VENV_DIR).join("Scripts").join("python.exe")
    } else {
        root.join(VENV_DIR).join("bin").join("python")
    }
}

/// The last `n` lines of `text`, indented, for an error message.
pub(crate) fn output_tail(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let start = lines.len().saturating_sub(n);
    lines[start..]
        .iter()
        .map(|l| format!("    {l}"))
        .collect::<Vec<_>>()
        .join("\n")
}
