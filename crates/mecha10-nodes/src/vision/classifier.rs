//! `@mecha10/image-classifier`: one label per frame, with the runners-up.

use std::path::Path;

use mecha10_core::bounded::Hz;
use mecha10_core::config::Environment;
use mecha10_core::invalid_field;
use mecha10_core::messages::topics;
use mecha10_core::prelude::*;
use mecha10_vision::{ClassScore, Classifier, Frame, Task};

use super::config::{vision_config, ModelFields};
use super::{check_model, config_error, off_the_runtime, FrameIntake, VisionStatus};

vision_config! {
    /// Config of the image classifier (`configs/nodes/@mecha10/image-classifier/config.json`);
    /// its model defaults to `models/mobilenet-v2/`.
    pub struct ImageClassifierConfig {
        /// Frames classified per second at most; default 5. Frames in between are dropped.
        pub processing_rate_hz: Hz = Hz::literal(5.0),
        ..ModelFields = ModelFields::named("mobilenet-v2"),
        /// How many of the best classes each message lists, 1 to 100; default 5.
        pub top_k: u32 = 5,
        /// `subscribes: [{ "input": "/camera/rgb" }]`, `publishes: [{ "output":
        /// "/vision/classification" }, { "status": "/vision/classifier/status" }]`.
        pub topics: TopicsConfig = TopicsConfig::new(
            &[
                ("output", topics::VISION_CLASSIFICATION),
                ("status", topics::VISION_CLASSIFIER_STATUS),
            ],
            &[("input", topics::CAMERA_RGB)],
        ),
    }
}

impl ImageClassifierConfig {
    fn check_top_k(&self) -> Result<usize> {
        match self.top_k {
            k @ 1..=100 => Ok(k as usize),
            k => Err(invalid_field("top_k", format!("{k} classes: use 1 to 100")).into()),
        }
    }
}

/// The classification of one frame, on `/vision/classification`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassificationMessage {
    /// The most likely class's label.
    pub label: String,
    /// Its index in the model's output.
    pub class_index: usize,
    /// Its probability, 0 to 1.
    pub confidence: f32,
    /// The best `top_k` classes, most likely first (the first is the one above).
    pub top_k: Vec<ClassScore>,
    /// The frame's own capture time, nanoseconds on its publisher's clock.
    pub frame_timestamp_ns: u64,
    /// The model file that classified it.
    pub model: String,
}

/// Classifies camera frames; see the [module](super) documentation.
#[derive(Debug, Node)]
#[node(name = "image-classifier")]
pub struct ImageClassifier {
    config: ImageClassifierConfig,
    classifier: Classifier,
}

impl crate::framework::FrameworkNodeImpl for ImageClassifier {
    const DESCRIPTION: &'static str =
        "labels /camera/rgb frames with an ONNX classifier (models/<name>/); /vision/classification out";

    fn config_file() -> serde_json::Value {
        super::classifier_config_file()
    }

    fn preflight(root: &Path, _environment: Environment, config: &Self::Config) -> Result<()> {
        config.check_top_k()?;
        check_model(root, &config.model_fields(), Task::Classification)
    }

    fn missing_model(root: &Path, config: &Self::Config) -> Option<crate::MissingModel> {
        super::missing_model(root, &config.model_fields(), Task::Classification)
    }
}

#[async_trait]
impl NodeImpl for ImageClassifier {
    type Config = ImageClassifierConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        config.check_top_k()?;
        let root = crate::project_root();
        let fields = config.model_fields();
        let options = fields.backend_options(&root)?;
        let model = fields
            .model_config()
            .resolve(&root, Task::Classification)
            .map_err(config_error)?;
        // Opening and optimising a graph takes a while; off the runtime's threads.
        let classifier = tokio::task::spawn_blocking(move || Classifier::load(model, &options))
            .await?
            .map_err(config_error)?;
        Ok(ImageClassifier { config, classifier })
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let top_k = self.config.check_top_k()?;
        let model = self.classifier.model().model_shown.display().to_string();
        let status = VisionStatus {
            model: model.clone(),
            backend: self.classifier.backend_name().to_string(),
            ..VisionStatus::default()
        };
        let mut intake = FrameIntake::open(&ctx, self.config.processing_rate_hz, status).await?;
        let mut classifier = self.classifier;
        while let Some(image) = intake.next(&ctx).await {
            // Wall time on purpose: this measures work done, not time in the robot's world.
            let started = std::time::Instant::now();
            let (back, result) = off_the_runtime(classifier, move |c| {
                let frame = Frame::new(&image.data, image.width, image.height)?;
                c.classify(frame, top_k)
                    .map(|found| (found, image.timestamp_ns))
            })
            .await?;
            classifier = back;
            intake.status.inference_ms = started.elapsed().as_secs_f64() * 1e3;
            match result {
                Ok((found, frame_timestamp_ns)) => {
                    intake.status.processed += 1;
                    let message = ClassificationMessage {
                        label: found.label,
                        class_index: found.class_index,
                        confidence: found.confidence,
                        top_k: found.top_k,
                        frame_timestamp_ns,
                        model: model.clone(),
                    };
                    ctx.publish("output", &message).await?;
                }
                Err(e) => intake.reject(e.to_string()),
            }
            intake.publish_status(&ctx).await?;
        }
        Ok(())
    }

    fn default_topics() -> TopicsConfig {
        ImageClassifierConfig::default().topics
    }
}
