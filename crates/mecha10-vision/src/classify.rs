//! Classification: class scores to labelled confidences, and the [`Classifier`] a node runs.

use serde::{Deserialize, Serialize};

use crate::backend::{load_backend, BackendOptions, InferenceBackend, LoadRequest, OutputTensor};
use crate::config::ResolvedModel;
use crate::error::{Error, Result};
use crate::manifest::{OutputKind, Task};
use crate::preprocess::{Frame, Preprocessor};

/// What a classifier says about one frame; `label`, `class_index` and `confidence` are the
/// best class, `top_k` the best classes in order (the best first).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Classification {
    /// The best class's label.
    pub label: String,
    /// The best class's index in the model's output (its line in `labels.txt`, from 0).
    pub class_index: usize,
    /// The best class's probability, 0 to 1.
    pub confidence: f32,
    /// The best classes, most confident first.
    pub top_k: Vec<ClassScore>,
}

/// One class and its probability.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassScore {
    /// The class's label.
    pub label: String,
    /// The class's index in the model's output.
    pub class_index: usize,
    /// Its probability, 0 to 1.
    pub confidence: f32,
}

/// Replaces `scores` by their softmax, in place.
///
/// ```
/// let mut scores = [0.0f32, 0.0];
/// mecha10_vision::softmax(&mut scores);
/// assert_eq!(scores, [0.5, 0.5]);
/// ```
pub fn softmax(scores: &mut [f32]) {
    let max = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for s in scores.iter_mut() {
        *s = (*s - max).exp();
        sum += *s;
    }
    if sum > 0.0 && sum.is_finite() {
        for s in scores.iter_mut() {
            *s /= sum;
        }
    }
}

/// Whether `scores` already look like probabilities: each in 0..1, summing to 1.
fn are_probabilities(scores: &[f32]) -> bool {
    let sum: f32 = scores.iter().sum();
    scores.iter().all(|s| (0.0..=1.0).contains(s)) && (sum - 1.0).abs() < 1e-3
}

/// The `k` best of `probabilities` (at least one, at most all), most confident first; ties
/// keep the lower class index first.
pub fn top_k(probabilities: &[f32], labels: &[String], k: usize) -> Vec<ClassScore> {
    let mut order: Vec<usize> = (0..probabilities.len()).collect();
    order.sort_by(|&a, &b| probabilities[b].total_cmp(&probabilities[a]));
    order
        .into_iter()
        .take(k.max(1))
        .map(|i| ClassScore {
            label: labels.get(i).cloned().unwrap_or_else(|| i.to_string()),
            class_index: i,
            confidence: probabilities[i],
        })
        .collect()
}

/// A classification model loaded and ready for frames: backend, preprocessing buffer, labels.
pub struct Classifier {
    model: ResolvedModel,
    backend: Box<dyn InferenceBackend>,
    preprocessor: Preprocessor,
    probabilities: Vec<f32>,
}

impl std::fmt::Debug for Classifier {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Classifier")
            .field("model", &self.model.model_shown)
            .field("backend", &self.backend.name())
            .finish()
    }
}

impl Classifier {
    /// Loads `model` on its configured backend and checks it against its labels and input
    /// size by running it once.
    pub fn load(model: ResolvedModel, options: &BackendOptions) -> Result<Classifier> {
        let backend = load_backend(model.backend, &load_request(&model), options)?;
        Classifier::with_backend(model, backend)
    }

    /// Like [`Classifier::load`], on a backend already loaded for `model`'s input size.
    pub fn with_backend(
        model: ResolvedModel,
        backend: Box<dyn InferenceBackend>,
    ) -> Result<Classifier> {
        if model.task != Task::Classification {
            return Err(Error::WrongTask {
                field: model.model_field(),
                path: model.model_shown.clone(),
                message: "is a detection model; the classifier needs a classification model"
                    .to_string(),
            });
        }
        let mut classifier = Classifier {
            preprocessor: Preprocessor::new(model.preprocessing),
            probabilities: Vec::new(),
            model,
            backend,
        };
        let [w, h] = classifier.model.input_size;
        let gray = vec![128u8; w as usize * h as usize * 3];
        classifier
            .classify(Frame::new(&gray, w, h)?, 1)
            .map_err(|e| warm_up_error(&classifier.model, e))?;
        Ok(classifier)
    }

    /// The model this classifier runs.
    pub fn model(&self) -> &ResolvedModel {
        &self.model
    }

    /// `tract` or `onnxruntime`.
    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }

    /// Classifies one frame, returning its `top_k` best classes (at least one).
    pub fn classify(&mut self, frame: Frame<'_>, top_k: usize) -> Result<Classification> {
        let (input, _) = self.preprocessor.run(frame);
        let outputs = self.backend.run(input)?;
        let scores = class_scores(&outputs, &self.model)?;
        self.probabilities.clear();
        self.probabilities.extend_from_slice(scores);
        let softmaxed = match self.model.output {
            Some(OutputKind::Probabilities) => false,
            Some(_) => true,
            None => !are_probabilities(&self.probabilities),
        };
        if softmaxed {
            softmax(&mut self.probabilities);
        }
        let top = self::top_k(&self.probabilities, &self.model.labels, top_k);
        let best = top[0].clone();
        Ok(Classification {
            label: best.label,
            class_index: best.class_index,
            confidence: best.confidence,
            top_k: top,
        })
    }
}

/// The backend request for `model`.
pub(crate) fn load_request(model: &ResolvedModel) -> LoadRequest<'_> {
    LoadRequest {
        path: &model.model_path,
        shown: &model.model_shown,
        input_size: model.input_size,
        hint: &model.hint,
        model_field: model.model_field(),
        input_size_field: model.input_size_field(),
    }
}

/// A first run that fails is a config error: the model cannot take the configured input.
pub(crate) fn warm_up_error(model: &ResolvedModel, error: Error) -> Error {
    match error {
        Error::Inference { path, reason } => {
            let [w, h] = model.input_size;
            Error::InputSize {
                field: model.input_size_field(),
                path,
                size: model.input_size,
                reason: format!("running it on a [1, 3, {h}, {w}] input failed: {reason}"),
            }
        }
        other => other,
    }
}

/// The first output as one row of class scores, checked against the labels.
fn class_scores<'a>(outputs: &'a [OutputTensor], model: &ResolvedModel) -> Result<&'a [f32]> {
    let Some(first) = outputs.first() else {
        return Err(Error::OutputLayout {
            field: model.model_field(),
            path: model.model_shown.clone(),
            message: "the model has no output".to_string(),
        });
    };
    let wide = first.shape.iter().filter(|d| **d != 1).count();
    if wide > 1 || first.data.is_empty() {
        return Err(Error::OutputLayout {
            field: model.model_field(),
            path: model.model_shown.clone(),
            message: format!(
                "its output is {:?}; a classifier outputs [1, classes]",
                first.shape
            ),
        });
    }
    if first.data.len() != model.labels.len() {
        return Err(Error::LabelCount {
            field: model.labels_field(),
            labels_path: model.labels_shown.clone(),
            model_path: model.model_shown.clone(),
            labels: model.labels.len(),
            classes: first.data.len(),
        });
    }
    Ok(&first.data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("c{i}")).collect()
    }

    #[test]
    fn softmax_of_logits_sums_to_one_and_keeps_order() {
        let mut s = [1.0f32, 2.0, 3.0];
        softmax(&mut s);
        let e = [1.0f32.exp(), 2.0f32.exp(), 3.0f32.exp()];
        let sum: f32 = e.iter().sum();
        for (a, b) in s.iter().zip(e) {
            assert!((a - b / sum).abs() < 1e-6);
        }
        let mut big = [1000.0f32, 1000.0];
        softmax(&mut big);
        assert_eq!(big, [0.5, 0.5]);
    }

    #[test]
    fn top_k_orders_by_confidence_and_clamps_k() {
        let top = top_k(&[0.1, 0.6, 0.3], &labels(3), 2);
        let got: Vec<_> = top
            .iter()
            .map(|c| (c.class_index, c.label.as_str()))
            .collect();
        assert_eq!(got, [(1, "c1"), (2, "c2")]);
        assert_eq!(top_k(&[0.1, 0.6, 0.3], &labels(3), 0).len(), 1);
        assert_eq!(top_k(&[0.1, 0.6, 0.3], &labels(3), 10).len(), 3);
        let tie = top_k(&[0.5, 0.5], &labels(2), 2);
        assert_eq!(tie[0].class_index, 0);
    }

    #[test]
    fn probabilities_are_told_from_logits() {
        assert!(are_probabilities(&[0.25, 0.75]));
        assert!(!are_probabilities(&[2.0, -1.0]));
        assert!(!are_probabilities(&[0.2, 0.2]));
    }

    #[test]
    fn classification_wire_format_is_pinned() {
        let c = Classification {
            label: "cat".into(),
            class_index: 3,
            confidence: 0.75,
            top_k: vec![
                ClassScore {
                    label: "cat".into(),
                    class_index: 3,
                    confidence: 0.75,
                },
                ClassScore {
                    label: "dog".into(),
                    class_index: 1,
                    confidence: 0.25,
                },
            ],
        };
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(
            json,
            r#"{"label":"cat","class_index":3,"confidence":0.75,"top_k":[{"label":"cat","class_index":3,"confidence":0.75},{"label":"dog","class_index":1,"confidence":0.25}]}"#
        );
        assert_eq!(serde_json::from_str::<Classification>(&json).unwrap(), c);
    }
}
