//! YOLOv8 detection: decoding, class-wise NMS, boxes back in frame pixels, and the
//! [`Detector`] a node runs.

use serde::{Deserialize, Serialize};

use crate::backend::{load_backend, BackendOptions, InferenceBackend, OutputTensor};
use crate::classify::{load_request, warm_up_error};
use crate::config::ResolvedModel;
use crate::error::{Error, Result};
use crate::manifest::{OutputKind, Task};
use crate::preprocess::{Frame, FrameTransform, Preprocessor};

/// One detected object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// The class's label.
    pub label: String,
    /// The class's index in the model's output (its line in `labels.txt`, from 0).
    pub class_index: usize,
    /// The class score, 0 to 1.
    pub confidence: f32,
    /// Where it is in the frame.
    pub bbox: BoundingBox,
}

/// A box in frame pixels: top-left corner and size, inside the frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox {
    /// Left edge, pixels from the frame's left.
    pub x: f32,
    /// Top edge, pixels from the frame's top.
    pub y: f32,
    /// Width in pixels.
    pub width: f32,
    /// Height in pixels.
    pub height: f32,
}

/// A box before it is mapped to the frame: corners `[x1, y1, x2, y2]` in input pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// The best class of the anchor.
    pub class_index: usize,
    /// Its score.
    pub confidence: f32,
    /// `[x1, y1, x2, y2]`, input pixels.
    pub corners: [f32; 4],
}

/// The thresholds a detector applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionThresholds {
    /// Anchors whose best class score is not above this are dropped.
    pub confidence: f32,
    /// Of two boxes of one class overlapping by more than this IoU, the less confident goes.
    pub iou: f32,
}

impl Default for DetectionThresholds {
    /// YOLOv8's own defaults: confidence 0.25, IoU 0.45.
    fn default() -> Self {
        DetectionThresholds {
            confidence: 0.25,
            iou: 0.45,
        }
    }
}

/// Intersection over union of two `[x1, y1, x2, y2]` boxes; 0 when either is empty.
pub fn iou(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let area = |r: &[f32; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// Class-wise greedy non-maximum suppression: most confident first, a box goes when it
/// overlaps a kept box of its class by more than `iou_threshold`. Returns the kept boxes,
/// most confident first (ties in input order).
///
/// ```
/// use mecha10_vision::{non_max_suppression, Candidate};
/// let boxes = vec![
///     Candidate { class_index: 0, confidence: 0.9, corners: [0.0, 0.0, 10.0, 10.0] },
///     Candidate { class_index: 0, confidence: 0.8, corners: [1.0, 0.0, 11.0, 10.0] },
///     Candidate { class_index: 1, confidence: 0.7, corners: [1.0, 0.0, 11.0, 10.0] },
/// ];
/// let kept = non_max_suppression(boxes, 0.5);
/// let confidences: Vec<f32> = kept.iter().map(|c| c.confidence).collect();
/// assert_eq!(confidences, [0.9, 0.7]); // the 0.8 box overlaps the 0.9 one of its class
/// ```
pub fn non_max_suppression(mut candidates: Vec<Candidate>, iou_threshold: f32) -> Vec<Candidate> {
    candidates.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
    let mut kept: Vec<Candidate> = Vec::new();
    for candidate in candidates {
        let overlaps = kept.iter().any(|k| {
            k.class_index == candidate.class_index
                && iou(&k.corners, &candidate.corners) > iou_threshold
        });
        if !overlaps {
            kept.push(candidate);
        }
    }
    kept
}

/// The anchors of a YOLOv8 output `[1, 4 + classes, anchors]` whose best class score is above
/// `confidence_threshold`, in anchor order.
pub fn yolov8_candidates(
    output: &OutputTensor,
    classes: usize,
    confidence_threshold: f32,
) -> std::result::Result<Vec<Candidate>, String> {
    let shape = &output.shape;
    let rows = 4 + classes;
    if shape.len() != 3 || shape[0] != 1 || shape[1] != rows {
        let transposed = shape.len() == 3 && shape[2] == rows;
        return Err(format!(
            "its output is {shape:?}; a YOLOv8 detector with {classes} classes outputs [1, {rows}, anchors]{}",
            if transposed { " (this one looks transposed)" } else { "" }
        ));
    }
    let anchors = shape[2];
    let data = &output.data;
    if data.len() != rows * anchors {
        return Err(format!(
            "its output has {} values for shape {shape:?}",
            data.len()
        ));
    }
    // Scan class rows in memory order, keeping each anchor's best so far.
    let mut best = vec![(f32::NEG_INFINITY, 0usize); anchors];
    for class in 0..classes {
        let row = &data[(4 + class) * anchors..][..anchors];
        for (b, &score) in best.iter_mut().zip(row) {
            if score > b.0 {
                *b = (score, class);
            }
        }
    }
    let column = |r: usize, i: usize| data[r * anchors + i];
    Ok(best
        .iter()
        .enumerate()
        .filter(|(_, (score, _))| *score > confidence_threshold)
        .map(|(i, &(confidence, class_index))| {
            let (cx, cy, w, h) = (column(0, i), column(1, i), column(2, i), column(3, i));
            Candidate {
                class_index,
                confidence,
                corners: [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0],
            }
        })
        .collect())
}

/// Decodes a YOLOv8 output to detections in the frame's pixels: threshold, class-wise NMS
/// (in input pixels), then each box mapped through `transform` and clamped to the
/// `frame_size` (`[width, height]`); boxes with nothing left inside the frame are dropped.
pub fn decode_yolov8(
    output: &OutputTensor,
    labels: &[String],
    thresholds: DetectionThresholds,
    transform: &FrameTransform,
    frame_size: [u32; 2],
) -> std::result::Result<Vec<Detection>, String> {
    let candidates = yolov8_candidates(output, labels.len(), thresholds.confidence)?;
    let (fw, fh) = (frame_size[0] as f32, frame_size[1] as f32);
    Ok(non_max_suppression(candidates, thresholds.iou)
        .into_iter()
        .filter_map(|c| {
            let (x1, y1) = transform.to_frame(c.corners[0], c.corners[1]);
            let (x2, y2) = transform.to_frame(c.corners[2], c.corners[3]);
            let (x1, x2) = (x1.clamp(0.0, fw), x2.clamp(0.0, fw));
            let (y1, y2) = (y1.clamp(0.0, fh), y2.clamp(0.0, fh));
            (x2 > x1 && y2 > y1).then(|| Detection {
                label: labels[c.class_index].clone(),
                class_index: c.class_index,
                confidence: c.confidence,
                bbox: BoundingBox {
                    x: x1,
                    y: y1,
                    width: x2 - x1,
                    height: y2 - y1,
                },
            })
        })
        .collect())
}

/// A YOLOv8 detection model loaded and ready for frames.
pub struct Detector {
    model: ResolvedModel,
    backend: Box<dyn InferenceBackend>,
    preprocessor: Preprocessor,
    thresholds: DetectionThresholds,
}

impl std::fmt::Debug for Detector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Detector")
            .field("model", &self.model.model_shown)
            .field("backend", &self.backend.name())
            .field("thresholds", &self.thresholds)
            .finish()
    }
}

impl Detector {
    /// Loads `model` on its configured backend and checks it against its labels and input
    /// size by running it once.
    pub fn load(
        model: ResolvedModel,
        thresholds: DetectionThresholds,
        options: &BackendOptions,
    ) -> Result<Detector> {
        let backend = load_backend(model.backend, &load_request(&model), options)?;
        Detector::with_backend(model, thresholds, backend)
    }

    /// Like [`Detector::load`], on a backend already loaded for `model`'s input size.
    pub fn with_backend(
        model: ResolvedModel,
        thresholds: DetectionThresholds,
        backend: Box<dyn InferenceBackend>,
    ) -> Result<Detector> {
        if model.task != Task::Detection || model.output != Some(OutputKind::Yolov8) {
            return Err(Error::WrongTask {
                field: model.model_field(),
                path: model.model_shown.clone(),
                message: "is not a YOLOv8 detection model; the detector needs one".to_string(),
            });
        }
        let mut detector = Detector {
            preprocessor: Preprocessor::new(model.preprocessing),
            model,
            backend,
            thresholds,
        };
        let [w, h] = detector.model.input_size;
        let gray = vec![128u8; w as usize * h as usize * 3];
        detector
            .detect(Frame::new(&gray, w, h)?)
            .map_err(|e| warm_up_error(&detector.model, e))?;
        Ok(detector)
    }

    /// The model this detector runs.
    pub fn model(&self) -> &ResolvedModel {
        &self.model
    }

    /// `tract` or `onnxruntime`.
    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }

    /// The thresholds it applies.
    pub fn thresholds(&self) -> DetectionThresholds {
        self.thresholds
    }

    /// Detects objects in one frame, most confident first.
    pub fn detect(&mut self, frame: Frame<'_>) -> Result<Vec<Detection>> {
        let (input, transform) = self.preprocessor.run(frame);
        let outputs = self.backend.run(input)?;
        let layout = |message: String| Error::OutputLayout {
            field: self.model.model_field(),
            path: self.model.model_shown.clone(),
            message,
        };
        let Some(first) = outputs.first() else {
            return Err(layout("the model has no output".to_string()));
        };
        let labels = &self.model.labels;
        if first.shape.len() == 3 && first.shape[1] >= 4 && first.shape[1] - 4 != labels.len() {
            return Err(Error::LabelCount {
                field: self.model.labels_field(),
                labels_path: self.model.labels_shown.clone(),
                model_path: self.model.model_shown.clone(),
                labels: labels.len(),
                classes: first.shape[1] - 4,
            });
        }
        decode_yolov8(
            first,
            labels,
            self.thresholds,
            &transform,
            [frame.width(), frame.height()],
        )
        .map_err(layout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("c{i}")).collect()
    }

    /// `[1, 4 + 2, anchors]` from per-anchor `(cx, cy, w, h, s0, s1)`.
    fn output(anchors: &[[f32; 6]]) -> OutputTensor {
        let n = anchors.len();
        let mut data = vec![0.0; 6 * n];
        for (i, a) in anchors.iter().enumerate() {
            for (r, v) in a.iter().enumerate() {
                data[r * n + i] = *v;
            }
        }
        OutputTensor {
            shape: vec![1, 6, n],
            data,
        }
    }

    const IDENTITY: FrameTransform = FrameTransform {
        scale_x: 1.0,
        scale_y: 1.0,
        pad_x: 0.0,
        pad_y: 0.0,
    };

    #[test]
    fn iou_of_worked_examples() {
        assert_eq!(iou(&[0., 0., 2., 2.], &[1., 0., 3., 2.]), 2.0 / 6.0);
        assert_eq!(iou(&[0., 0., 1., 1.], &[2., 2., 3., 3.]), 0.0);
        assert_eq!(iou(&[0., 0., 0., 0.], &[0., 0., 0., 0.]), 0.0);
    }

    #[test]
    fn nms_is_class_wise_and_keeps_the_most_confident() {
        let out = output(&[
            [10., 10., 10., 10., 0.9, 0.0],
            [11., 10., 10., 10., 0.8, 0.0], // IoU 9/11 with the first: suppressed
            [11., 10., 10., 10., 0.0, 0.7], // same place, other class: kept
            [40., 40., 10., 10., 0.6, 0.1], // elsewhere: kept
            [40., 40., 10., 10., 0.2, 0.1], // under the threshold
        ]);
        let thresholds = DetectionThresholds {
            confidence: 0.25,
            iou: 0.5,
        };
        let found = decode_yolov8(&out, &labels(2), thresholds, &IDENTITY, [100, 100]).unwrap();
        let got: Vec<_> = found
            .iter()
            .map(|d| (d.class_index, d.confidence))
            .collect();
        assert_eq!(got, [(0, 0.9), (1, 0.7), (0, 0.6)]);
        assert_eq!(
            found[0].bbox,
            BoundingBox {
                x: 5.0,
                y: 5.0,
                width: 10.0,
                height: 10.0
            }
        );
        assert_eq!(found[1].label, "c1");
    }

    #[test]
    fn boxes_map_back_through_the_letterbox_and_are_clamped() {
        // A 200x100 frame letterboxed into 100x100: scale 0.5, 25 rows of padding on top.
        let transform = FrameTransform {
            scale_x: 0.5,
            scale_y: 0.5,
            pad_x: 0.0,
            pad_y: 25.0,
        };
        let out = output(&[
            [50., 50., 20., 10., 0.9, 0.0], // input (40,45)-(60,55): frame (80,40)-(120,60)
            [95., 30., 20., 20., 0.0, 0.8], // input (85,20)-(105,40): frame (170,-10)-(210,30)
            [50., 5., 10., 10., 0.7, 0.0],  // all in the padding: dropped
        ]);
        let found = decode_yolov8(
            &out,
            &labels(2),
            DetectionThresholds::default(),
            &transform,
            [200, 100],
        )
        .unwrap();
        let boxes: Vec<_> = found.iter().map(|d| d.bbox).collect();
        assert_eq!(
            boxes,
            [
                BoundingBox {
                    x: 80.0,
                    y: 40.0,
                    width: 40.0,
                    height: 20.0
                },
                BoundingBox {
                    x: 170.0,
                    y: 0.0,
                    width: 30.0,
                    height: 30.0
                },
            ]
        );
    }

    #[test]
    fn a_wrong_layout_is_an_error_not_a_panic() {
        let out = OutputTensor {
            shape: vec![1, 10, 6],
            data: vec![0.0; 60],
        };
        let message = yolov8_candidates(&out, 2, 0.25).unwrap_err();
        assert!(message.contains("looks transposed"), "{message}");
        let short = OutputTensor {
            shape: vec![1, 6, 10],
            data: vec![0.0; 5],
        };
        assert!(yolov8_candidates(&short, 2, 0.25).is_err());
    }

    #[test]
    fn detection_wire_format_is_pinned() {
        let d = Detection {
            label: "person".into(),
            class_index: 0,
            confidence: 0.5,
            bbox: BoundingBox {
                x: 1.5,
                y: 2.0,
                width: 30.0,
                height: 40.25,
            },
        };
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(
            json,
            r#"{"label":"person","class_index":0,"confidence":0.5,"bbox":{"x":1.5,"y":2.0,"width":30.0,"height":40.25}}"#
        );
        assert_eq!(serde_json::from_str::<Detection>(&json).unwrap(), d);
    }
}
