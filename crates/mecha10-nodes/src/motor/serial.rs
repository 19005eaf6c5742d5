//! The serial driver and its line protocol.
//!
//! Text lines of ASCII, each ended by `\n` (a `\r` before it is ignored), fields separated by
//! one space, numbers in decimal with an optional leading `-`, no checksum (a USB serial link
//! checks its own packets):
//!
//! | direction | line | meaning |
//! |---|---|---|
//! | host → board | `V <left> <right>\n` | wheel rim speeds, integer mm/s, e.g. `V 250 -120\n` |
//! | board → host | `E <left> <right>\n` | encoder counts since the board started, integers, e.g. `E 10234 -877\n` |
//!
//! The host sends `V` every control period (so the board may stop by itself when `V` lines stop
//! coming), and `V 0 0\n` to stop. The board sends `E` as often as it likes; the host uses the
//! newest. Other lines from the board (debug prints) are ignored, and so is any line longer
//! than [`MAX_LINE`] bytes.

use std::io::{Read, Write};
use std::time::Duration;

use anyhow::Context as _;
use mecha10_core::Result;

use super::driver::{MotorDriver, WheelSpeeds, WheelTravel};
use super::SerialConfig;

/// The longest line the host reads; longer ones are noise and skipped.
pub const MAX_LINE: usize = 64;

/// The `V` line for `speeds`: mm/s, rounded to the nearest integer.
pub fn velocity_line(speeds: WheelSpeeds) -> String {
    let mm = |v: f64| (v * 1000.0).round() as i64;
    format!("V {} {}\n", mm(speeds.left), mm(speeds.right))
}

/// Reads `E` lines out of the bytes a board sends, in whatever pieces they arrive.
#[derive(Debug, Default)]
pub struct EncoderLines {
    line: Vec<u8>,
    overlong: bool,
}

impl EncoderLines {
    /// Takes `bytes`, and returns the counts of the last complete `E` line among them.
    pub fn push(&mut self, bytes: &[u8]) -> Option<(i64, i64)> {
        let mut newest = None;
        for &byte in bytes {
            if byte == b'\n' {
                if !self.overlong {
                    if let Some(counts) = parse_encoder_line(&self.line) {
                        newest = Some(counts);
                    }
                }
                self.line.clear();
                self.overlong = false;
            } else if self.line.len() < MAX_LINE {
                self.line.push(byte);
            } else {
                self.overlong = true;
            }
        }
        newest
    }
}

fn parse_encoder_line(line: &[u8]) -> Option<(i64, i64)> {
    let text = std::str::from_utf8(line).ok()?;
    let text = text.strip_suffix('\r').unwrap_or(text);
    let mut fields = text.split(' ');
    if fields.next()? != "E" {
        return None;
    }
    let left = fields.next()?.parse().ok()?;
    let right = fields.next()?.parse().ok()?;
    fields.next().is_none().then_some((left, right))
}

/// A board on a serial port that speaks the line protocol above.
pub struct SerialDriver {
    port: Box<dyn serialport::SerialPort>,
    name: String,
    ticks_per_metre: f64,
    lines: EncoderLines,
    counts: Option<(i64, i64)>,
}

impl std::fmt::Debug for SerialDriver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialDriver")
            .field("port", &self.name)
            .field("ticks_per_metre", &self.ticks_per_metre)
            .finish_non_exhaustive()
    }
}

impl SerialDriver {
    /// Opens `config.port` at `config.baud`, 8N1, no flow control.
    pub fn open(config: &SerialConfig) -> std::result::Result<SerialDriver, serialport::Error> {
        let port = serialport::new(&config.port, config.baud)
            .timeout(Duration::from_millis(20))
            .open()?;
        Ok(SerialDriver {
            port,
            name: config.port.clone(),
            ticks_per_metre: config.ticks_per_metre,
            lines: EncoderLines::default(),
            counts: None,
        })
    }

    fn send(&mut self, line: &str) -> Result<()> {
        self.port
            .write_all(line.as_bytes())
            .and_then(|()| self.port.flush())
            .with_context(|| format!("writing to {}", self.name))
    }
}

impl Drop for SerialDriver {
    /// A node stopped by its supervisor is dropped at an await point, never reaching its own
    /// stop: the board is told to stop here, best effort (it may be gone already).
    fn drop(&mut self) {
        let _ = self.send(&velocity_line(WheelSpeeds::default()));
    }
}

impl MotorDriver for SerialDriver {
    fn describe(&self) -> String {
        format!("serial {}", self.name)
    }

    fn set_wheel_speeds(&mut self, _now: Duration, speeds: WheelSpeeds) -> Result<()> {
        self.send(&velocity_line(speeds))
    }

    fn read_travel(&mut self, _now: Duration) -> Result<Option<WheelTravel>> {
        let mut buffer = [0u8; 256];
        loop {
            let waiting = self
                .port
                .bytes_to_read()
                .with_context(|| format!("reading {}", self.name))?;
            if waiting == 0 {
                break;
            }
            let want = buffer.len().min(waiting as usize);
            let n = self
                .port
                .read(&mut buffer[..want])
                .with_context(|| format!("reading {}", self.name))?;
            if n == 0 {
                break;
            }
            if let Some(counts) = self.lines.push(&buffer[..n]) {
                self.counts = Some(counts);
            }
        }
        Ok(self.counts.map(|(left, right)| WheelTravel {
            left: left as f64 / self.ticks_per_metre,
            right: right as f64 / self.ticks_per_metre,
        }))
    }

    fn stop(&mut self, now: Duration) -> Result<()> {
        self.set_wheel_speeds(now, WheelSpeeds::default())
    }
}
