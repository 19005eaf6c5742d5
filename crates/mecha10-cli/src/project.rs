//! Finding the user's project: what every command that works on one starts with.

use std::path::PathBuf;

use anyhow::Context as _;
use mecha10_runtime::Project;

/// The project in `dir`, or the nearest directory at or above the current one with a
/// `mecha10.json`, loaded and checked (errors point into the file).
pub(crate) fn load_project(dir: Option<PathBuf>) -> anyhow::Result<Project> {
    let start = match dir {
        Some(d) => d,
        None => std::env::current_dir().context("cannot read the current directory")?,
    };
    Ok(Project::discover(&start)?)
}
