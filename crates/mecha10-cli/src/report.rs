//! How errors reach the user: one line `mecha10: <what>: <why>`, then a snippet and a hint.

use std::process::ExitCode;

/// Prints `e` and returns the exit code it stands for.
pub(crate) fn print_error(e: &anyhow::Error) -> ExitCode {
    if let Some(runtime) = e.downcast_ref::<mecha10_runtime::Error>() {
        eprintln!("{}", mecha10_runtime::render(runtime));
    } else if let Some(file) = e.downcast_ref::<mecha10_jsonc::Error>() {
        eprintln!("mecha10: {}", file.render());
    } else if let Some(located) = mecha10_core::config_error(e) {
        // A config error under a command's own context: the file, line:col and field say
        // what the context would, and the snippet shows it.
        eprintln!("mecha10: {}", located.render());
    } else if let Some(usage) = e.downcast_ref::<UsageError>() {
        eprintln!("mecha10: {}", usage.0);
        return ExitCode::from(2);
    } else {
        eprintln!("mecha10: {e:#}");
    }
    ExitCode::from(1)
}

/// A mistake in how the command was called (exit code 2).
#[derive(Debug)]
pub(crate) struct UsageError(pub(crate) String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}
