//! Change detection for hot reload: the modification time and length of every file a tree
//! was loaded from, compared on each poll. Polling a handful of files twice a second costs
//! nothing and needs no file-watching dependency.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

type Stamp = Option<(SystemTime, u64)>;

/// The files of the running tree as last seen.
#[derive(Debug, Default)]
pub(super) struct FileStamps {
    files: Vec<(PathBuf, Stamp)>,
}

fn stamp(path: &Path) -> Stamp {
    let meta = std::fs::metadata(path).ok()?;
    Some((meta.modified().ok()?, meta.len()))
}

impl FileStamps {
    /// The current stamps of `files`.
    pub(super) fn of(files: &[PathBuf]) -> Self {
        Self {
            files: files.iter().map(|f| (f.clone(), stamp(f))).collect(),
        }
    }

    /// Whether any file changed (or appeared, or vanished) since the last look; the new
    /// stamps are kept, so one edit is reported once.
    pub(super) fn changed(&mut self) -> bool {
        let mut changed = false;
        for (path, last) in &mut self.files {
            let now = stamp(path);
            if now != *last {
                *last = now;
                changed = true;
            }
        }
        changed
    }
}
