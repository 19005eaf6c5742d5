//! `@mecha10/image-classifier` and `@mecha10/object-detector`: ONNX models on camera frames.
//!
//! Both read `/camera/rgb` (the simulation bridge's raw frames, or `@mecha10/camera`'s raw,
//! JPEG or PNG ones: one [`Image`] layout) through a queue that keeps only the newest frame,
//! infer at `processing_rate_hz`, and publish one JSON message per frame they process, stamped
//! with the frame's own time. Frames that arrive while a model runs are dropped and counted;
//! a frame that cannot be read (wrong size, unknown encoding) is logged, counted and
//! skipped. Every few seconds each publishes its counts on its `status` topic.
//!
//! The model comes from [`mecha10_vision`]: `"model": { "name": ... }` for `models/<name>/`,
//! or a custom `model_path`, `labels_path`, `input_size` and `preprocessing`. A model that is
//! missing, unreadable, corrupt, of another task, with labels that do not match its outputs,
//! or that cannot take the input size is a config error (exit 78): the node is not
//! restarted, and the message names the file and the command that gets the model.
//!
//! `backend` defaults to `auto`: tract in a build with this crate's `tract` feature, else
//! onnxruntime. A config that names an engine the build lacks is a config error that says how
//! to get it, at `build` as at the node's start.

mod classifier;
mod config;
mod detector;

use std::path::Path;
use std::time::Duration;

use mecha10_core::bounded::Hz;
use mecha10_core::invalid_field;
use mecha10_core::messages::Image;
use mecha10_core::messaging::{Envelope, QueueOptions};
use mecha10_core::prelude::*;
use mecha10_core::Receiver;

use self::config::ModelFields;

pub use self::classifier::{ClassificationMessage, ImageClassifier, ImageClassifierConfig};
pub use self::detector::{DetectionsMessage, ObjectDetector, ObjectDetectorConfig};
/// The configs' `backend`; [`BackendKind::is_built`] says which engines this build has.
pub use mecha10_vision::BackendKind;

/// The classifier's config file as `mecha10 add` writes it: the README's values (5 Hz in
/// `dev`, 15 in `production`).
pub fn classifier_config_file() -> serde_json::Value {
    let dev = ImageClassifierConfig::default();
    let production = ImageClassifierConfig {
        processing_rate_hz: Hz::literal(15.0),
        ..dev.clone()
    };
    environments(dev, production)
}

/// The detector's config file as `mecha10 add` writes it: the README's values (confidence
/// 0.5 in `dev`, 0.6 in `production`).
pub fn detector_config_file() -> serde_json::Value {
    let dev = ObjectDetectorConfig::default();
    let production = ObjectDetectorConfig {
        confidence_threshold: mecha10_core::bounded::Fraction::literal(0.6),
        ..dev.clone()
    };
    environments(dev, production)
}

fn environments(dev: impl Serialize, production: impl Serialize) -> serde_json::Value {
    serde_json::json!({
        "dev": serde_json::to_value(dev).unwrap_or_default(),
        "production": serde_json::to_value(production).unwrap_or_default(),
    })
}

/// How often the status goes out, on the node's clock.
const STATUS_INTERVAL: Duration = Duration::from_secs(2);

/// A vision error as the node reports it: a config error at its field, when it has one.
fn config_error(e: mecha10_vision::Error) -> anyhow::Error {
    match e.field() {
        Some(field) => invalid_field(field, e.to_string()).into(),
        None => anyhow::Error::new(e),
    }
}

/// Checks that the model's files are there and readable, as `build` and `dev` do before
/// anything starts. Opening the graph is left to the node's start: it takes seconds.
fn check_model(root: &Path, fields: &ModelFields, task: mecha10_vision::Task) -> Result<()> {
    fields.backend_options(root)?;
    fields
        .model_config()
        .resolve(root, task)
        .map_err(config_error)?;
    Ok(())
}

/// The model file `fields` name when the project lacks it (a model not fetched yet, rather
/// than a broken one): what lets `mecha10 add` and `build` keep such a node out of every mode.
fn missing_model(
    root: &Path,
    fields: &ModelFields,
    task: mecha10_vision::Task,
) -> Option<crate::MissingModel> {
    match fields.model_config().resolve(root, task) {
        Err(mecha10_vision::Error::NotFound { path, hint, .. }) => {
            Some(crate::MissingModel { file: path, hint })
        }
        _ => None,
    }
}

/// What a vision node has seen, published on its `status` topic.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VisionStatus {
    /// The model file.
    pub model: String,
    /// `tract` or `onnxruntime`.
    pub backend: String,
    /// Frames taken from the queue.
    pub frames: u64,
    /// Frames the model ran on.
    pub processed: u64,
    /// Frames that arrived while the node was busy and were replaced by newer ones.
    pub dropped: u64,
    /// Frames that could not be read (size, encoding) or failed in the model.
    pub rejected: u64,
    /// Why the last rejected frame was rejected.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_error: Option<String>,
    /// The last inference, preprocessing and decoding included, in milliseconds.
    pub inference_ms: f64,
}

/// The camera subscription: newest frame only, with the counts for the status.
struct FrameIntake {
    frames: Receiver<serde_json::Value>,
    period: Duration,
    next_due: Duration,
    status: VisionStatus,
    status_due: Duration,
}

impl FrameIntake {
    async fn open(ctx: &Context, rate: Hz, status: VisionStatus) -> Result<FrameIntake> {
        let path = ctx
            .topics()
            .subscribe_path("input")
            .cloned()
            .ok_or_else(|| invalid_field("topics", "no `input` topic to read frames from"))?;
        tracing::info!(
            "reading frames on {path} at up to {} Hz with {} on {}",
            rate.get(),
            status.model,
            status.backend
        );
        Ok(FrameIntake {
            frames: ctx.subscribe_topic(&path, QueueOptions::latest()).await?,
            period: rate.period(),
            next_due: ctx.now(),
            status,
            status_due: ctx.now(),
        })
    }

    /// The next frame to process, decoded to RGB, once the rate allows; `None` when the node
    /// is stopping. Frames that cannot be read are counted and skipped.
    async fn next(&mut self, ctx: &Context) -> Option<Image> {
        loop {
            let now = ctx.now();
            if now < self.next_due {
                ctx.sleep(self.next_due - now).await;
            }
            let envelope = self.frames.recv_envelope().await?;
            self.status.frames += 1;
            self.status.dropped = self.frames.dropped();
            let started = ctx.now();
            self.next_due = started.max(self.next_due) + self.period;
            match decode(&envelope) {
                Ok(image) => return Some(image),
                Err(why) => self.reject(why),
            }
        }
    }

    fn reject(&mut self, why: String) {
        self.status.rejected += 1;
        // The first and then every hundredth: a camera sending bad frames at 30 fps must not
        // flood the log.
        if self.status.rejected % 100 == 1 {
            tracing::warn!("frame skipped ({} so far): {why}", self.status.rejected);
        }
        self.status.last_error = Some(why);
    }

    /// Publishes the status when it is due.
    async fn publish_status(&mut self, ctx: &Context) -> Result<()> {
        let now = ctx.now();
        if now >= self.status_due {
            self.status_due = now + STATUS_INTERVAL;
            ctx.publish("status", &self.status).await?;
        }
        Ok(())
    }
}

fn decode(envelope: &Envelope) -> std::result::Result<Image, String> {
    let bytes = envelope.payload.bytes();
    let image = Image::from_bytes(&bytes).map_err(|e| e.to_string())?;
    let raw = image.to_rgb8().map_err(|e| e.to_string())?;
    Ok(raw.into_owned())
}

/// Runs `work` on a blocking thread, so a model that takes tens of milliseconds does not
/// stall the node's other tasks, and gives `model` back with the result.
async fn off_the_runtime<M: Send + 'static, T: Send + 'static>(
    model: M,
    work: impl FnOnce(&mut M) -> T + Send + 'static,
) -> Result<(M, T)> {
    let mut model = model;
    let joined = tokio::task::spawn_blocking(move || {
        let out = work(&mut model);
        (model, out)
    })
    .await?;
    Ok(joined)
}
