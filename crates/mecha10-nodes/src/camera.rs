//! `@mecha10/camera`: frames on `/camera/rgb` at a set rate and size.
//!
//! Sources: a generated test pattern (colour bars that move one bar a second, so a viewer
//! sees frames change), or a directory of PNG and JPEG images, played in name order and
//! looped. Frames go out in the one `M10I` layout the simulation bridge writes, raw RGB or
//! JPEG (`format`), stamped with the node's clock, so the vision nodes take either source.
//!
//! With the crate's `v4l2` feature, a V4L2 device (`{ "device": "/dev/video0" }`): the node
//! picks a pixel format the device offers (MJPEG, YUYV or RGB3; MJPEG passes through as the
//! frame's JPEG when `format` is `jpeg`), asks for `resolution` and `fps`, and publishes the
//! newest frame at most `fps` times a second, scaled to `resolution` if the driver chose
//! another size. A missing path, a file that is not a V4L2 capture device, a busy device and
//! one without a pixel format the node reads are config errors on `source.device`. Without
//! the feature, that source is a config error that says so.

use std::path::{Path, PathBuf};

use mecha10_core::bounded::Hz;
use mecha10_core::config::Environment;
use mecha10_core::invalid_field;
use mecha10_core::messages::{topics, Image, ImageEncoding};
use mecha10_core::messaging::Publisher;
use mecha10_core::prelude::*;

/// Where frames come from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum CameraSource {
    /// Moving colour bars.
    TestPattern,
    /// The PNG and JPEG files of a directory (relative to the project), in name order,
    /// looped; each is scaled to `resolution`.
    Directory(PathBuf),
    /// A V4L2 capture device such as `/dev/video0`; needs the crate's `v4l2` feature.
    Device(PathBuf),
}

/// How frames are encoded on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraFormat {
    /// RGB8 pixels.
    #[default]
    Raw,
    /// JPEG files, at `jpeg_quality`.
    Jpeg,
}

/// Config of the camera (`configs/nodes/@mecha10/camera/config.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// `"test_pattern"` (default), `{ "directory": "<dir>" }` or `{ "device": "/dev/videoN" }`.
    pub source: CameraSource,
    /// Frames per second, 0.001 to 1000; default 10.
    pub fps: Hz,
    /// `[width, height]` in pixels, each 1 to 8192; default `[320, 240]`.
    pub resolution: [u32; 2],
    /// `raw` (default) or `jpeg`.
    pub format: CameraFormat,
    /// JPEG quality, 1 to 100; default 85.
    pub jpeg_quality: u8,
    /// `publishes: [{ "output": "/camera/rgb" }]`.
    pub topics: TopicsConfig,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            source: CameraSource::TestPattern,
            fps: Hz::literal(10.0),
            resolution: [320, 240],
            format: CameraFormat::Raw,
            jpeg_quality: 85,
            topics: TopicsConfig::new(&[("output", topics::CAMERA_RGB)], &[]),
        }
    }
}

impl CameraConfig {
    fn check(&self) -> Result<()> {
        let [w, h] = self.resolution;
        if !(1..=8192).contains(&w) || !(1..=8192).contains(&h) {
            return Err(invalid_field(
                "resolution",
                format!("{w}x{h}: each side must be 1 to 8192 pixels"),
            )
            .into());
        }
        if !(1..=100).contains(&self.jpeg_quality) {
            return Err(invalid_field(
                "jpeg_quality",
                format!("{}: use 1 to 100", self.jpeg_quality),
            )
            .into());
        }
        Ok(())
    }
}

/// The image files of `dir` (under `root`), in name order; an error naming the directory
/// when there are none.
fn image_files(root: &Path, dir: &Path) -> Result<Vec<PathBuf>> {
    let full = root.join(dir);
    let entries = std::fs::read_dir(&full)
        .map_err(|e| invalid_field("source", format!("{}: cannot be read: {e}", dir.display())))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or_default();
            p.is_file() && ["png", "jpg", "jpeg"].contains(&ext.to_ascii_lowercase().as_str())
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(invalid_field(
            "source",
            format!("{}: no .png, .jpg or .jpeg files to play", dir.display()),
        )
        .into());
    }
    Ok(files)
}

/// What the node sends, frame after frame.
#[derive(Debug)]
enum Frames {
    Pattern,
    Images(Vec<Image>),
    /// Read by the device's own loop, [`v4l2::Capture::publish`].
    #[cfg(feature = "v4l2")]
    Device(v4l2::Capture),
}

/// Publishes camera frames; see the [module](self) documentation.
#[derive(Debug, Node)]
#[node(name = "camera")]
pub struct Camera {
    config: CameraConfig,
    frames: Frames,
}

impl crate::framework::FrameworkNodeImpl for Camera {
    const DESCRIPTION: &'static str =
        "publishes /camera/rgb frames (a test pattern, a directory of images or a V4L2 device; raw or JPEG) at a set fps and size";

    fn config_file() -> serde_json::Value {
        crate::framework::both_environments(CameraConfig::default())
    }

    fn preflight(root: &Path, environment: Environment, config: &Self::Config) -> Result<()> {
        config.check()?;
        match &config.source {
            CameraSource::TestPattern => Ok(()),
            CameraSource::Directory(dir) => image_files(root, dir).map(drop),
            CameraSource::Device(device) => check_device(device, environment, config),
        }
    }
}

/// The device checks that need no stream. Every environment's config is checked, on
/// whichever machine checks it, and a laptop building for a robot has no robot camera: only
/// the config of the environment this process runs in (`MECHA10_ENVIRONMENT`) has its device
/// opened here; the others' devices are checked when their node starts.
#[cfg(feature = "v4l2")]
fn check_device(device: &Path, environment: Environment, config: &CameraConfig) -> Result<()> {
    if device.as_os_str().is_empty() {
        return Err(invalid_field(
            "source.device",
            "is empty; expected a V4L2 capture device such as /dev/video0",
        )
        .into());
    }
    if Environment::from_env().ok() != Some(environment) {
        return Ok(());
    }
    v4l2::probe(device, config).map(drop)
}

#[cfg(not(feature = "v4l2"))]
fn check_device(device: &Path, _environment: Environment, _config: &CameraConfig) -> Result<()> {
    Err(no_device(device))
}

#[cfg(not(feature = "v4l2"))]
fn no_device(device: &Path) -> anyhow::Error {
    invalid_field(
        "source.device",
        format!(
            "{}: this build has no V4L2 support; build with mecha10-nodes' `v4l2` feature \
             (`--features v4l2` on mecha10-nodes, `--features mecha10-nodes/v4l2` on a crate \
             that depends on it), or use \"test_pattern\" or {{ \"directory\": ... }}",
            device.display()
        ),
    )
    .into()
}

impl Camera {
    /// A camera for the project in `root`: the directory source's files are read and
    /// scaled here, once.
    pub fn load(config: CameraConfig, root: &Path) -> Result<Camera> {
        config.check()?;
        let [w, h] = config.resolution;
        let frames = match &config.source {
            CameraSource::TestPattern => Frames::Pattern,
            #[cfg(feature = "v4l2")]
            CameraSource::Device(device) => Frames::Device(v4l2::Capture::open(device, &config)?),
            #[cfg(not(feature = "v4l2"))]
            CameraSource::Device(device) => return Err(no_device(device)),
            CameraSource::Directory(dir) => {
                let mut images = Vec::new();
                for file in image_files(root, dir)? {
                    let shown = file
                        .strip_prefix(root)
                        .unwrap_or(&file)
                        .display()
                        .to_string();
                    let bytes = std::fs::read(&file).map_err(|e| {
                        invalid_field("source", format!("{shown}: cannot be read: {e}"))
                    })?;
                    let image = Image::from_file(&bytes)
                        .map_err(|e| invalid_field("source", format!("{shown}: {e}")))?;
                    let scaled = image.resized(w, h).ok_or_else(|| {
                        invalid_field("source", format!("{shown}: cannot be scaled"))
                    })?;
                    images.push(scaled);
                }
                Frames::Images(images)
            }
        };
        Ok(Camera { config, frames })
    }

    /// Frame `n`, stamped `timestamp_ns`, raw, written into `out` (its buffer is reused
    /// from frame to frame).
    fn frame_into(&self, n: u64, timestamp_ns: u64, out: &mut Image) {
        match &self.frames {
            Frames::Images(images) => out.clone_from(&images[(n % images.len() as u64) as usize]),
            Frames::Pattern => test_pattern(self.config.resolution, n, self.config.fps.get(), out),
            // Not generated: `run` hands the device to its own loop before asking for frames.
            #[cfg(feature = "v4l2")]
            Frames::Device(_) => {}
        }
        out.timestamp_ns = timestamp_ns;
    }
}

/// The test pattern's eight colour bars (RGB), left to right at frame 0.
pub const TEST_PATTERN_BARS: [[u8; 3]; 8] = [
    [255, 255, 255],
    [255, 255, 0],
    [0, 255, 255],
    [0, 255, 0],
    [255, 0, 255],
    [255, 0, 0],
    [0, 0, 255],
    [0, 0, 0],
];

/// Eight colour bars ([`TEST_PATTERN_BARS`]), shifted one bar to the left every second of
/// frames.
fn test_pattern([width, height]: [u32; 2], n: u64, fps: f64, image: &mut Image) {
    let shift = (n as f64 / fps.max(1e-3)) as u64;
    image.width = width;
    image.height = height;
    image.encoding = ImageEncoding::Rgb8;
    image.data.resize(width as usize * height as usize * 3, 0);
    let row: Vec<u8> = (0..width)
        .flat_map(|x| {
            let bar = (x as u64 * 8 / width as u64 + shift) % 8;
            TEST_PATTERN_BARS[bar as usize]
        })
        .collect();
    for line in image.data.chunks_mut(row.len()) {
        line.copy_from_slice(&row);
    }
}

#[async_trait]
impl NodeImpl for Camera {
    type Config = CameraConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        Camera::load(config, &crate::project_root())
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let path = ctx.published_topic("output")?;
        let publisher = ctx.publisher(path).await?;
        let period = self.config.fps.period();
        let [w, h] = self.config.resolution;
        tracing::info!(
            "publishing {w}x{h} {} frames on {path} at {} fps",
            match self.config.format {
                CameraFormat::Raw => "raw",
                CameraFormat::Jpeg => "jpeg",
            },
            self.config.fps.get()
        );
        #[cfg(feature = "v4l2")]
        if let Frames::Device(capture) = self.frames {
            return capture.publish(&ctx, &publisher, &self.config).await;
        }
        let clock = ctx.clock().clone();
        let mut due = clock.now();
        let mut raw = Image::default();
        for n in 0u64.. {
            tokio::select! {
                _ = clock.sleep_until(due) => {}
                _ = ctx.shutdown_requested() => break,
            }
            self.frame_into(n, due.as_nanos() as u64, &mut raw);
            send(&publisher, &raw, &self.config).await?;
            due += period;
            // Behind by more than a frame (a slow encoder, a stalled machine): skip what was
            // missed rather than send a burst.
            if clock.now() > due + period {
                due = clock.now();
            }
        }
        Ok(())
    }

    fn default_topics() -> TopicsConfig {
        CameraConfig::default().topics
    }
}

/// Publishes `frame`, JPEG-encoded first when it is raw and the config asks for JPEG.
async fn send(publisher: &Publisher, frame: &Image, config: &CameraConfig) -> Result<()> {
    let jpeg;
    let frame = match (config.format, frame.encoding) {
        (CameraFormat::Jpeg, ImageEncoding::Rgb8) => {
            jpeg = frame.encode(ImageEncoding::Jpeg, config.jpeg_quality)?;
            &jpeg
        }
        _ => frame,
    };
    let mut buffer = publisher.buffer(frame.frame_len());
    frame.write_frame(&mut buffer);
    publisher.publish_buffer(buffer).await?;
    Ok(())
}

#[cfg(test)]
mod tests;
#[cfg(feature = "v4l2")]
mod v4l2;
