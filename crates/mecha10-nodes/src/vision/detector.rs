//! `@mecha10/object-detector`: YOLOv8 boxes per frame, in the frame's pixels.

use std::path::Path;

use mecha10_core::bounded::Fraction;
use mecha10_core::bounded::Hz;
use mecha10_core::config::Environment;
use mecha10_core::messages::topics;
use mecha10_core::prelude::*;
use mecha10_vision::{Detection, DetectionThresholds, Detector, Frame, Task};

use super::config::{vision_config, ModelFields};
use super::{check_model, config_error, off_the_runtime, FrameIntake, VisionStatus};

vision_config! {
    /// Config of the object detector (`configs/nodes/@mecha10/object-detector/config.json`);
    /// its YOLOv8 model defaults to `models/yolov8n/`, letterboxed unless `preprocessing`
    /// says otherwise.
    pub struct ObjectDetectorConfig {
        /// Frames searched per second at most; default 5. Frames in between are dropped.
        pub processing_rate_hz: Hz = Hz::literal(5.0),
        ..ModelFields = ModelFields::named("yolov8n"),
        /// Boxes whose best class score is not above this are dropped; 0 to 1, default 0.5.
        pub confidence_threshold: Fraction = Fraction::literal(0.5),
        /// Of two boxes of one class that overlap by more than this (intersection over
        /// union), the less confident is dropped; 0 to 1, default 0.45.
        pub iou_threshold: Fraction = Fraction::literal(0.45),
        /// `subscribes: [{ "input": "/camera/rgb" }]`, `publishes: [{ "output":
        /// "/vision/object/detections" }, { "status": "/vision/detector/status" }]`.
        pub topics: TopicsConfig = TopicsConfig::new(
            &[
                ("output", topics::VISION_DETECTIONS),
                ("status", topics::VISION_DETECTOR_STATUS),
            ],
            &[("input", topics::CAMERA_RGB)],
        ),
    }
}

/// The objects found in one frame, on `/vision/object/detections`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectionsMessage {
    /// Most confident first; boxes in the frame's pixels (`x`, `y` the top-left corner).
    pub detections: Vec<Detection>,
    /// The frame's width, pixels.
    pub frame_width: u32,
    /// The frame's height, pixels.
    pub frame_height: u32,
    /// The frame's own capture time, nanoseconds on its publisher's clock.
    pub frame_timestamp_ns: u64,
    /// The model file that found them.
    pub model: String,
}

/// Finds objects in camera frames; see the [module](super) documentation.
#[derive(Debug, Node)]
#[node(name = "object-detector")]
pub struct ObjectDetector {
    config: ObjectDetectorConfig,
    detector: Detector,
}

impl crate::framework::FrameworkNodeImpl for ObjectDetector {
    const DESCRIPTION: &'static str =
        "finds objects in /camera/rgb frames with a YOLOv8 ONNX model (models/<name>/); /vision/object/detections out";

    fn config_file() -> serde_json::Value {
        super::detector_config_file()
    }

    fn preflight(root: &Path, _environment: Environment, config: &Self::Config) -> Result<()> {
        check_model(root, &config.model_fields(), Task::Detection)
    }

    fn missing_model(root: &Path, config: &Self::Config) -> Option<crate::MissingModel> {
        super::missing_model(root, &config.model_fields(), Task::Detection)
    }
}

#[async_trait]
impl NodeImpl for ObjectDetector {
    type Config = ObjectDetectorConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        let root = crate::project_root();
        let fields = config.model_fields();
        let options = fields.backend_options(&root)?;
        let model = fields
            .model_config()
            .resolve(&root, Task::Detection)
            .map_err(config_error)?;
        let thresholds = DetectionThresholds {
            confidence: config.confidence_threshold.get() as f32,
            iou: config.iou_threshold.get() as f32,
        };
        // Opening and optimising a graph takes a while; off the runtime's threads.
        let detector =
            tokio::task::spawn_blocking(move || Detector::load(model, thresholds, &options))
                .await?
                .map_err(config_error)?;
        Ok(ObjectDetector { config, detector })
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let model = self.detector.model().model_shown.display().to_string();
        let status = VisionStatus {
            model: model.clone(),
            backend: self.detector.backend_name().to_string(),
            ..VisionStatus::default()
        };
        let mut intake = FrameIntake::open(&ctx, self.config.processing_rate_hz, status).await?;
        let mut detector = self.detector;
        while let Some(image) = intake.next(&ctx).await {
            // Wall time on purpose: this measures work done, not time in the robot's world.
            let started = std::time::Instant::now();
            let (back, result) = off_the_runtime(detector, move |d| {
                let frame = Frame::new(&image.data, image.width, image.height)?;
                d.detect(frame).map(|found| DetectionsMessage {
                    detections: found,
                    frame_width: image.width,
                    frame_height: image.height,
                    frame_timestamp_ns: image.timestamp_ns,
                    model: String::new(),
                })
            })
            .await?;
            detector = back;
            intake.status.inference_ms = started.elapsed().as_secs_f64() * 1e3;
            match result {
                Ok(mut message) => {
                    intake.status.processed += 1;
                    message.model.clone_from(&model);
                    ctx.publish("output", &message).await?;
                }
                Err(e) => intake.reject(e.to_string()),
            }
            intake.publish_status(&ctx).await?;
        }
        Ok(())
    }

    fn default_topics() -> TopicsConfig {
        ObjectDetectorConfig::default().topics
    }
}
