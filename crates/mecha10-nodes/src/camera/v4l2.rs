//! The camera's V4L2 device source (cargo feature `v4l2`), through the pure-Rust `linuxvideo`.
//!
//! [`probe`] opens the device and asks what it offers without streaming: the node's check
//! runs it, and so does [`Capture::open`] when the node starts, which then sets the format and
//! the frame interval and starts the stream. A thread reads frames as fast as the device sends
//! them and keeps only the newest; the node's loop takes that one at most `fps` times a second
//! and turns it into an [`Image`] of the configured `resolution`.

use std::fmt;
use std::io;
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use linuxvideo::format::{FrameIntervals, FrameSizes, PixFormat, PixelFormat};
use linuxvideo::stream::ReadStream;
use linuxvideo::{BufType, CapabilityFlags, Device, Fract};
use mecha10_core::invalid_field;
use mecha10_core::messages::{Image, ImageEncoding};
use mecha10_core::messaging::Publisher;
use mecha10_core::prelude::*;
use mecha10_core::Clock;
use tokio::sync::watch;

use super::{CameraConfig, CameraFormat};

/// The config field every device error points at.
const FIELD: &str = "source.device";

/// What a device should be, for the end of an error message.
const EXPECTED: &str = "expected a V4L2 capture device such as /dev/video0";

/// The pixel formats the camera reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pixels {
    /// JPEG files (`MJPG` or `JPEG`).
    Jpeg,
    /// Packed 4:2:2 Y'CbCr, `Y0 U Y1 V` per two pixels.
    Yuyv,
    /// R, G, B bytes.
    Rgb3,
}

impl Pixels {
    fn of(format: PixelFormat) -> Option<Pixels> {
        match format {
            PixelFormat::MJPG | PixelFormat::JPEG => Some(Pixels::Jpeg),
            PixelFormat::YUYV => Some(Pixels::Yuyv),
            PixelFormat::RGB3 => Some(Pixels::Rgb3),
            _ => None,
        }
    }

    /// Best first, for frames sent as `format`.
    fn preference(format: CameraFormat) -> [Pixels; 3] {
        match format {
            // The device's own JPEG goes out as it is, with no encoding here.
            CameraFormat::Jpeg => [Pixels::Jpeg, Pixels::Rgb3, Pixels::Yuyv],
            // The cheapest to turn into RGB8 first: MJPEG costs a JPEG decode per frame.
            CameraFormat::Raw => [Pixels::Rgb3, Pixels::Yuyv, Pixels::Jpeg],
        }
    }
}

/// A pixel format a device offers and the camera reads, and how well it fits the config.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Offer {
    fourcc: PixelFormat,
    pixels: Pixels,
    /// The device lists the configured `resolution` for it (else frames are scaled).
    exact_size: bool,
    /// The device can send `fps` at that size, or does not say.
    fast_enough: bool,
}

/// The offer to stream: the configured size before the rate, the rate before the cost of
/// turning frames into what `format` asks for. `None` when no offer is one the camera reads.
fn choose(offers: &[Offer], format: CameraFormat) -> Option<Offer> {
    let rank = |o: &Offer| {
        Pixels::preference(format)
            .iter()
            .position(|p| *p == o.pixels)
    };
    offers
        .iter()
        .filter_map(|o| Some((!o.exact_size, !o.fast_enough, rank(o)?, *o)))
        .min_by_key(|(size, rate, rank, _)| (*size, *rate, *rank))
        .map(|(.., o)| o)
}

/// A device opened and asked what it offers, without streaming.
pub(super) struct Probe {
    device: Device,
    offers: Vec<Offer>,
}

fn error(device: &Path, message: impl fmt::Display) -> anyhow::Error {
    invalid_field(FIELD, format!("{}: {message}", device.display())).into()
}

fn busy(device: &Path) -> anyhow::Error {
    error(
        device,
        "is busy: another program is capturing from it; stop that program or name another device",
    )
}

fn is_busy(e: &io::Error) -> bool {
    e.raw_os_error() == Some(libc::EBUSY)
}

/// Opens `device` and lists the offers that fit `config`: the checks that need no stream.
pub(super) fn probe(device: &Path, config: &CameraConfig) -> Result<Probe> {
    let meta = std::fs::metadata(device).map_err(|e| match e.kind() {
        io::ErrorKind::NotFound => error(
            device,
            format!("no such device; {EXPECTED} (is the camera plugged in? `ls /dev/video*` lists them)"),
        ),
        _ => error(device, format!("cannot be read: {e}")),
    })?;
    let kind = meta.file_type();
    if !kind.is_char_device() {
        let what = if kind.is_file() {
            "a regular file"
        } else if kind.is_dir() {
            "a directory"
        } else {
            "a special file but not a character device"
        };
        return Err(error(
            device,
            format!("is {what}, not a device; {EXPECTED}"),
        ));
    }
    let opened = Device::open(device).map_err(|e| match e.kind() {
        io::ErrorKind::PermissionDenied => error(
            device,
            "permission denied; add the user to the `video` group (`sudo usermod -aG video $USER`, then log in again)",
        ),
        _ if is_busy(&e) => busy(device),
        // The file opened, so it is the VIDIOC_QUERYCAP ioctl that failed.
        _ => error(
            device,
            format!("is not a V4L2 device (it does not answer VIDIOC_QUERYCAP: {e}); {EXPECTED}"),
        ),
    })?;
    let caps = opened
        .capabilities()
        .map_err(|e| error(device, format!("VIDIOC_QUERYCAP: {e}")))?
        .device_capabilities();
    if !caps.contains(CapabilityFlags::VIDEO_CAPTURE) {
        let why = if caps.contains(CapabilityFlags::META_CAPTURE) {
            "is a V4L2 metadata node, not a video capture device (a USB camera's video is \
             usually on the node before it, e.g. /dev/video0 rather than /dev/video1)"
        } else if caps.contains(CapabilityFlags::VIDEO_CAPTURE_MPLANE) {
            "captures only through the multi-planar V4L2 API, which the camera does not read"
        } else {
            "is a V4L2 device that does not capture video"
        };
        return Err(error(device, format!("{why}; {EXPECTED}")));
    }
    if !caps.contains(CapabilityFlags::STREAMING) {
        return Err(error(
            device,
            format!("does not offer streaming I/O (mmap buffers); {EXPECTED}"),
        ));
    }
    let formats = opened
        .formats(BufType::VIDEO_CAPTURE)
        .map(|f| f.map(|f| f.pixel_format()))
        .collect::<io::Result<Vec<_>>>()
        .map_err(|e| error(device, format!("cannot list its pixel formats: {e}")))?;
    let [w, h] = config.resolution;
    let offers: Vec<Offer> = formats
        .iter()
        .filter_map(|&fourcc| {
            Some(Offer {
                fourcc,
                pixels: Pixels::of(fourcc)?,
                exact_size: opened
                    .frame_sizes(fourcc)
                    .is_ok_and(|sizes| has_size(&sizes, w, h)),
                fast_enough: opened
                    .frame_intervals(fourcc, w, h)
                    .map_or(true, |i| max_fps(&i) + 1e-6 >= config.fps.get()),
            })
        })
        .collect();
    if offers.is_empty() {
        let offered: Vec<String> = formats.iter().map(PixelFormat::to_string).collect();
        return Err(error(
            device,
            format!(
                "offers the pixel formats [{}], none of which the camera reads; expected MJPG, JPEG, YUYV or RGB3",
                offered.join(", ")
            ),
        ));
    }
    Ok(Probe {
        device: opened,
        offers,
    })
}

fn has_size(sizes: &FrameSizes, w: u32, h: u32) -> bool {
    let fits = |v: u32, min: u32, max: u32, step: u32| {
        (min..=max).contains(&v) && (v - min) % step.max(1) == 0
    };
    match sizes {
        FrameSizes::Discrete(list) => list.iter().any(|s| (s.width(), s.height()) == (w, h)),
        FrameSizes::Stepwise(s) | FrameSizes::Continuous(s) => {
            fits(w, s.min_width(), s.max_width(), s.step_width())
                && fits(h, s.min_height(), s.max_height(), s.step_height())
        }
    }
}

/// The highest rate the intervals allow.
fn max_fps(intervals: &FrameIntervals) -> f64 {
    let fps = |f: &Fract| f.denominator() as f64 / f.numerator().max(1) as f64;
    match intervals {
        FrameIntervals::Discrete(list) => list.iter().map(|i| fps(i.fract())).fold(0.0, f64::max),
        FrameIntervals::Stepwise(s) | FrameIntervals::Continuous(s) => fps(s.min()),
    }
}

/// A device streaming in the format chosen for the config.
pub(super) struct Capture {
    device: PathBuf,
    stream: ReadStream,
    pixels: Pixels,
    /// The frame size the driver chose; frames are scaled when it is not `resolution`.
    size: [u32; 2],
    /// Bytes per row of a raw frame.
    stride: usize,
    /// The time between frames the driver settled on, when it says.
    interval: Option<Duration>,
}

impl fmt::Debug for Capture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Capture")
            .field("device", &self.device)
            .field("pixels", &self.pixels)
            .field("size", &self.size)
            .field("interval", &self.interval)
            .finish_non_exhaustive()
    }
}

impl Capture {
    /// Opens `device`, sets the best format for `config` and its frame interval, and starts
    /// the stream.
    pub(super) fn open(device: &Path, config: &CameraConfig) -> Result<Capture> {
        let probe = probe(device, config)?;
        let Some(offer) = choose(&probe.offers, config.format) else {
            return Err(error(device, "offers no pixel format the camera reads"));
        };
        let [w, h] = config.resolution;
        let capture = probe
            .device
            .video_capture(PixFormat::new(w, h, offer.fourcc))
            .map_err(|e| {
                if is_busy(&e) {
                    busy(device)
                } else {
                    error(
                        device,
                        format!("cannot set {} at {w}x{h}: {e}", offer.fourcc),
                    )
                }
            })?;
        let format = capture.format();
        let got = format.pixel_format();
        let Some(pixels) = Pixels::of(got) else {
            return Err(error(
                device,
                format!(
                    "asked for {}, the driver chose {got}, which the camera does not read",
                    offer.fourcc
                ),
            ));
        };
        let size = [format.width(), format.height()];
        let stride = match format.bytes_per_line() as usize {
            0 => format.width() as usize * if pixels == Pixels::Rgb3 { 3 } else { 2 },
            n => n,
        };
        if size != config.resolution {
            tracing::warn!(
                "{}: {got} frames are {}x{}, not {w}x{h}; they are scaled",
                device.display(),
                size[0],
                size[1]
            );
        }
        // Ask for the configured rate; a driver that cannot set it keeps its own, and the
        // node still publishes at most `fps`.
        let fps = config.fps.get();
        let interval = match capture.set_frame_interval(frame_interval(fps)) {
            Ok(f) if f.denominator() != 0 => Some(Duration::from_secs_f64(
                f.numerator() as f64 / f.denominator() as f64,
            )),
            Ok(_) => None,
            Err(e) => {
                tracing::debug!(
                    "{}: the frame interval stays the driver's: {e}",
                    device.display()
                );
                None
            }
        };
        let stream = capture.into_stream().map_err(|e| {
            if is_busy(&e) {
                busy(device)
            } else {
                error(device, format!("cannot start streaming: {e}"))
            }
        })?;
        tracing::info!(
            "{}: streaming {got} at {}x{}{}",
            device.display(),
            size[0],
            size[1],
            interval
                .map(|i| format!(", {:.3} fps", 1.0 / i.as_secs_f64().max(1e-9)))
                .unwrap_or_default()
        );
        Ok(Capture {
            device: device.to_path_buf(),
            stream,
            pixels,
            size,
            stride,
            interval,
        })
    }

    /// Sends the newest frame on `publisher` at most `fps` times a second, until shutdown
    /// or until the device fails.
    pub(super) async fn publish(
        self,
        ctx: &Context,
        publisher: &Publisher,
        config: &CameraConfig,
    ) -> Result<()> {
        let clock = ctx.clock().clone();
        let period = config.fps.period();
        // A live camera sends within a few of its intervals; silence well past that means
        // it stalled or was unplugged, and a restart of the node reopens it.
        let stall = (3 * self.interval.unwrap_or(period)).max(Duration::from_secs(5));
        let (frames, mut newest) = watch::channel(RawFrame::default());
        let Capture {
            device,
            stream,
            pixels,
            size,
            stride,
            ..
        } = self;
        let reading = device.clone();
        let reader = tokio::task::spawn_blocking({
            let clock = clock.clone();
            move || read_frames(stream, &reading, &clock, stall, &frames)
        });
        let frame = FrameLayout {
            pixels,
            size,
            stride,
            resolution: config.resolution,
            format: config.format,
        };
        let mut raw = RawFrame::default();
        let mut image = Image::default();
        let mut bad = 0u32;
        let mut due = clock.now();
        loop {
            tokio::select! {
                _ = clock.sleep_until(due) => {}
                _ = ctx.shutdown_requested() => break,
            }
            tokio::select! {
                changed = newest.changed() => if changed.is_err() { break },
                _ = ctx.shutdown_requested() => break,
            }
            raw.clone_from(&newest.borrow_and_update());
            match frame.write_image(&raw.bytes, &mut image) {
                Ok(()) => bad = 0,
                // A USB camera sends the odd broken frame; one that sends nothing else is
                // broken itself.
                Err(e) if bad < 30 => {
                    bad += 1;
                    tracing::warn!("{}: frame skipped: {e}", device.display());
                    continue;
                }
                Err(e) => anyhow::bail!("{}: 30 broken frames in a row: {e}", device.display()),
            }
            image.timestamp_ns = raw.timestamp_ns;
            super::send(publisher, &image, config).await?;
            due += period;
            if clock.now() > due + period {
                due = clock.now();
            }
        }
        drop(newest);
        reader
            .await
            .map_err(|e| anyhow::anyhow!("{}: the capture thread: {e}", device.display()))?
    }
}

/// `fps` as the time per frame V4L2 takes, in thousandths of a second per frame.
fn frame_interval(fps: f64) -> Fract {
    let per_thousand_s = (fps * 1000.0).round().clamp(1.0, u32::MAX as f64) as u32;
    Fract::new(1000, per_thousand_s)
}

/// The bytes of one frame as the device sent them, stamped when they were dequeued.
#[derive(Debug, Clone, Default)]
struct RawFrame {
    bytes: Vec<u8>,
    timestamp_ns: u64,
}

/// Dequeues frames into `frames` (which keeps only the newest) until every receiver is gone.
fn read_frames(
    mut stream: ReadStream,
    device: &Path,
    clock: &Clock,
    stall: Duration,
    frames: &watch::Sender<RawFrame>,
) -> Result<()> {
    // The wait for the device is real time even under a simulated clock: the camera is real.
    const WAIT: Duration = Duration::from_millis(200);
    let mut silent = Duration::ZERO;
    while !frames.is_closed() {
        let ready = readable(stream.as_raw_fd(), WAIT)
            .map_err(|e| anyhow::anyhow!("{}: waiting for a frame: {e}", device.display()))?;
        if !ready {
            silent += WAIT;
            if silent >= stall {
                anyhow::bail!(
                    "{}: no frame for {:.1} s; the camera stalled or was unplugged",
                    device.display(),
                    silent.as_secs_f64()
                );
            }
            continue;
        }
        silent = Duration::ZERO;
        let timestamp_ns = clock.now().as_nanos() as u64;
        stream
            .dequeue(|buffer| {
                if !buffer.is_error() {
                    frames.send_modify(|frame| {
                        frame.bytes.clear();
                        frame.bytes.extend_from_slice(&buffer);
                        frame.timestamp_ns = timestamp_ns;
                    });
                }
                Ok(())
            })
            .map_err(|e| anyhow::anyhow!("{}: reading a frame: {e}", device.display()))?;
    }
    Ok(())
}

/// Whether `fd` has a frame to dequeue within `timeout`.
fn readable(fd: RawFd, timeout: Duration) -> io::Result<bool> {
    let mut poll = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: `poll` is one initialised `pollfd` that lives across the call, and the count
    // passed is 1; poll(2) reads `fd` and `events` and writes only `revents`. `fd` belongs to
    // the stream the caller holds, so it stays open during the call.
    let n = unsafe { libc::poll(&mut poll, 1, timeout.as_millis() as libc::c_int) };
    if n < 0 {
        let e = io::Error::last_os_error();
        return match e.kind() {
            io::ErrorKind::Interrupted => Ok(false),
            _ => Err(e),
        };
    }
    if poll.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0 {
        return Err(io::Error::other(
            "the device reported an error (unplugged?)",
        ));
    }
    Ok(n > 0 && poll.revents & libc::POLLIN != 0)
}

/// How the device's frames are laid out, and what the bus takes.
#[derive(Debug, Clone, Copy)]
struct FrameLayout {
    pixels: Pixels,
    size: [u32; 2],
    stride: usize,
    resolution: [u32; 2],
    format: CameraFormat,
}

impl FrameLayout {
    /// `bytes` as the bus takes them, in `out`: the device's JPEG as it is when JPEG is
    /// asked for at the device's size, else RGB8 at `resolution` (encoded by the sender).
    fn write_image(&self, bytes: &[u8], out: &mut Image) -> Result<()> {
        let [w, h] = self.size;
        match self.pixels {
            Pixels::Jpeg if self.format == CameraFormat::Jpeg && self.size == self.resolution => {
                out.width = w;
                out.height = h;
                out.encoding = ImageEncoding::Jpeg;
                out.data.clear();
                out.data.extend_from_slice(bytes);
                return Ok(());
            }
            Pixels::Jpeg => {
                let decoded = Image::from_file(bytes)?;
                if (decoded.width, decoded.height) != (w, h) {
                    anyhow::bail!(
                        "a {}x{} JPEG in a {w}x{h} stream",
                        decoded.width,
                        decoded.height
                    );
                }
                *out = decoded;
            }
            Pixels::Yuyv => {
                out.width = w;
                out.height = h;
                out.encoding = ImageEncoding::Rgb8;
                yuyv_to_rgb8(bytes, w, h, self.stride, &mut out.data)?;
            }
            Pixels::Rgb3 => {
                out.width = w;
                out.height = h;
                out.encoding = ImageEncoding::Rgb8;
                rgb3_rows(bytes, w, h, self.stride, &mut out.data)?;
            }
        }
        if self.size != self.resolution {
            let [rw, rh] = self.resolution;
            *out = out
                .resized(rw, rh)
                .ok_or_else(|| anyhow::anyhow!("cannot scale {w}x{h} to {rw}x{rh}"))?;
        }
        Ok(())
    }
}

/// The bytes a frame of `h` rows of `row` bytes, `stride` apart, takes; `None` when the
/// rows do not fit their stride or `found` is short of it.
fn frame_fits(h: usize, row: usize, stride: usize, found: usize) -> Option<usize> {
    let needed = stride * h.saturating_sub(1) + row;
    (stride >= row && found >= needed).then_some(needed)
}

fn short(what: &str, w: u32, h: u32, stride: usize, found: usize) -> anyhow::Error {
    anyhow::anyhow!("a {what} frame of {w}x{h}, {stride} bytes a row, cannot be {found} bytes")
}

/// The rows of an RGB3 frame without their padding, into `out`.
fn rgb3_rows(src: &[u8], w: u32, h: u32, stride: usize, out: &mut Vec<u8>) -> Result<()> {
    let row = w as usize * 3;
    if frame_fits(h as usize, row, stride, src.len()).is_none() {
        return Err(short("RGB3", w, h, stride, src.len()));
    }
    out.clear();
    for y in 0..h as usize {
        out.extend_from_slice(&src[y * stride..y * stride + row]);
    }
    Ok(())
}

/// A YUYV frame (`Y0 U Y1 V` for each two pixels, rows `stride` bytes apart) as RGB8 in
/// `out`, with the BT.601 limited-range conversion webcams use: Y' 16 is black, 235 white.
pub(super) fn yuyv_to_rgb8(
    src: &[u8],
    w: u32,
    h: u32,
    stride: usize,
    out: &mut Vec<u8>,
) -> Result<()> {
    let (w, h) = (w as usize, h as usize);
    // Pixels come in pairs; an odd last pixel still has its pair's four bytes.
    let row = w.div_ceil(2) * 4;
    if frame_fits(h, row, stride, src.len()).is_none() {
        return Err(short("YUYV", w as u32, h as u32, stride, src.len()));
    }
    out.clear();
    out.reserve(w * h * 3);
    for y in 0..h {
        let line = &src[y * stride..y * stride + row];
        for (pair, quad) in line.chunks_exact(4).enumerate() {
            let [y0, u, y1, v] = [quad[0], quad[1], quad[2], quad[3]];
            out.extend_from_slice(&ycbcr_to_rgb(y0, u, v));
            if pair * 2 + 1 < w {
                out.extend_from_slice(&ycbcr_to_rgb(y1, u, v));
            }
        }
    }
    Ok(())
}

/// One BT.601 limited-range Y'CbCr pixel as RGB, in the fixed point of the standard's
/// integer form (coefficients times 256).
fn ycbcr_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = 298 * (y as i32 - 16);
    let d = u as i32 - 128;
    let e = v as i32 - 128;
    let clamp = |x: i32| ((x + 128) >> 8).clamp(0, 255) as u8;
    [
        clamp(c + 409 * e),
        clamp(c - 100 * d - 208 * e),
        clamp(c + 516 * d),
    ]
}

#[cfg(test)]
mod tests;
