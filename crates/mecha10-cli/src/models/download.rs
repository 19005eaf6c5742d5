//! Downloading a model file: to a temporary file beside its target, hashed as it arrives, with
//! a progress line on a terminal.

use std::io::{IsTerminal as _, Read as _, Write as _};
use std::path::Path;
use std::time::{Duration, Instant};

use sha2::{Digest, Sha256};

use super::onnx_file::hex;

/// What arrived.
#[derive(Debug)]
pub(crate) struct Downloaded {
    pub(crate) sha256: String,
    pub(crate) size: u64,
}

/// Why a download failed.
#[derive(Debug)]
pub(crate) enum DownloadError {
    /// The network or the server refused: the user can fetch the file another way.
    Network(String),
    /// Writing the file here failed.
    Local(anyhow::Error),
}

/// Downloads `url` into `to` (which is created or truncated).
pub(crate) fn download(url: &str, to: &Path) -> Result<Downloaded, DownloadError> {
    let agent = mecha10_nodes::http::agent(
        mecha10_nodes::http::Timeouts {
            connect: Duration::from_secs(30),
            // A stalled server is given up on; a slow but moving download is not.
            response: Duration::from_secs(60),
            total: None,
        },
        true,
    );
    let mut response = agent
        .get(url)
        .call()
        .map_err(|e| DownloadError::Network(mecha10_nodes::http::describe(&e)))?;
    let expected_len = response.body().content_length();
    let mut reader = response.body_mut().as_reader();
    let mut file = std::fs::File::create(to).map_err(|e| {
        DownloadError::Local(anyhow::anyhow!("cannot create {}: {e}", to.display()))
    })?;
    let mut hasher = Sha256::new();
    let mut progress = Progress::new(expected_len);
    let mut buf = vec![0u8; 1 << 16];
    let mut size = 0u64;
    loop {
        let n = match reader.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                progress.finish();
                return Err(DownloadError::Network(format!(
                    "the download broke off after {} ({})",
                    bytes(size),
                    mecha10_nodes::http::io_reason(&e)
                )));
            }
        };
        file.write_all(&buf[..n]).map_err(|e| {
            DownloadError::Local(anyhow::anyhow!("cannot write {}: {e}", to.display()))
        })?;
        hasher.update(&buf[..n]);
        size += n as u64;
        progress.update(size);
    }
    progress.finish();
    file.sync_all()
        .map_err(|e| DownloadError::Local(anyhow::anyhow!("cannot write {}: {e}", to.display())))?;
    if let Some(expected) = expected_len {
        if size != expected {
            return Err(DownloadError::Network(format!(
                "the server announced {expected} bytes but sent {size}"
            )));
        }
    }
    Ok(Downloaded {
        sha256: hex(&hasher.finalize()),
        size,
    })
}

/// Bytes as people read them.
pub(crate) fn bytes(n: u64) -> String {
    const MB: f64 = 1024.0 * 1024.0;
    if n >= 1024 * 1024 {
        format!("{:.1} MiB", n as f64 / MB)
    } else if n >= 1024 {
        format!("{:.1} KiB", n as f64 / 1024.0)
    } else {
        format!("{n} bytes")
    }
}

/// A progress line on stderr when it is a terminal, redrawn at most ten times a second;
/// elsewhere (logs, CI, tests) a line at each quarter of a download of known size.
struct Progress {
    total: Option<u64>,
    terminal: bool,
    started: Instant,
    last_draw: Option<Instant>,
    quarters_shown: u64,
}

impl Progress {
    fn new(total: Option<u64>) -> Progress {
        Progress {
            total,
            terminal: std::io::stderr().is_terminal(),
            started: Instant::now(),
            last_draw: None,
            quarters_shown: 0,
        }
    }

    fn update(&mut self, done: u64) {
        if self.terminal {
            let now = Instant::now();
            if self
                .last_draw
                .is_some_and(|t| now - t < Duration::from_millis(100))
            {
                return;
            }
            self.last_draw = Some(now);
            eprint!("\r\x1b[2K  {}", self.line(done));
            let _ = std::io::stderr().flush();
        } else if let Some(total) = self.total.filter(|&t| t > 0) {
            let quarters = done.saturating_mul(4) / total;
            if quarters > self.quarters_shown && quarters < 4 {
                self.quarters_shown = quarters;
                eprintln!("  {}", self.line(done));
            }
        }
    }

    fn line(&self, done: u64) -> String {
        let secs = self.started.elapsed().as_secs_f64().max(0.001);
        let rate = format!("{}/s", bytes((done as f64 / secs) as u64));
        match self.total.filter(|&t| t > 0) {
            Some(total) => {
                let fraction = (done as f64 / total as f64).min(1.0);
                let filled = (fraction * 30.0) as usize;
                format!(
                    "[{}{}] {:>3}% {} of {} {rate}",
                    "#".repeat(filled),
                    "-".repeat(30 - filled),
                    (fraction * 100.0) as u32,
                    bytes(done),
                    bytes(total)
                )
            }
            None => format!("{} {rate}", bytes(done)),
        }
    }

    fn finish(&mut self) {
        if self.terminal && self.last_draw.is_some() {
            eprintln!();
        }
    }
}
