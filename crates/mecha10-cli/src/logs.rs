//! `mecha10 logs <node> [-f] [-n N]`.

use std::io::{Read, Seek, SeekFrom, Write};
use std::time::Duration;

use mecha10_runtime::log_name;

use crate::args::LogsArgs;
use crate::dev::load_project;

pub(crate) fn run(args: LogsArgs) -> anyhow::Result<()> {
    let project = load_project(args.project)?;
    let name = log_name(&args.node);
    let path = project.log_file(name);
    if !path.is_file() {
        let mut known: Vec<String> = std::fs::read_dir(project.logs_dir())
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                e.file_name()
                    .to_str()?
                    .strip_suffix(".log")
                    .map(String::from)
            })
            .collect();
        known.sort();
        let hint = if known.is_empty() {
            "no node has run yet; start them with `mecha10 dev`".to_string()
        } else {
            format!("logs exist for: {}", known.join(", "))
        };
        anyhow::bail!("no log for node `{name}` ({}); {hint}", path.display());
    }
    let text = std::fs::read(&path)?;
    let text = String::from_utf8_lossy(&text);
    let lines: Vec<&str> = text.lines().collect();
    let start = args
        .lines
        .map(|n| lines.len().saturating_sub(n))
        .unwrap_or(0);
    let mut out = std::io::stdout().lock();
    for line in &lines[start..] {
        writeln!(out, "{line}")?;
    }
    out.flush()?;
    drop(out);
    if args.follow {
        follow(&path, text.len() as u64)?;
    }
    Ok(())
}

/// Prints what is appended to `path`; starts over if the file is truncated (a new `dev` run).
fn follow(path: &std::path::Path, mut offset: u64) -> anyhow::Result<()> {
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let Ok(mut file) = std::fs::File::open(path) else {
            continue;
        };
        let len = file.metadata()?.len();
        if len < offset {
            offset = 0;
        }
        if len == offset {
            continue;
        }
        file.seek(SeekFrom::Start(offset))?;
        let mut chunk = Vec::new();
        file.read_to_end(&mut chunk)?;
        offset += chunk.len() as u64;
        let mut out = std::io::stdout().lock();
        out.write_all(&chunk)?;
        out.flush()?;
    }
}
