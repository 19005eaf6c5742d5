//! The built-in catalog: models `mecha10 models pull` knows by name.
//!
//! A hash or size is given only where the publisher published it; an entry without one is
//! still pulled, and the hash of what arrived is recorded, but nothing can verify it.

use super::manifest::{self, ChannelOrder, Manifest, OutputLayout, Preprocessing, Resize, Task};

/// One model the catalog names.
#[derive(Debug)]
pub(crate) struct CatalogEntry {
    pub(crate) name: &'static str,
    pub(crate) description: &'static str,
    pub(crate) url: &'static str,
    /// The publisher's SHA-256 of the file at `url`, lower-case hex.
    pub(crate) sha256: Option<&'static str>,
    /// The publisher's size of the file at `url`, in bytes.
    pub(crate) size: Option<u64>,
    /// Where `sha256` and `size` come from, or why they are unknown.
    pub(crate) hash_source: &'static str,
    pub(crate) task: Task,
    /// Width and height the model takes.
    pub(crate) input_size: [u32; 2],
    pub(crate) preprocessing: Preprocessing,
    pub(crate) output: OutputLayout,
    pub(crate) labels_name: &'static str,
    /// One label per line.
    pub(crate) labels: &'static str,
}

const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// Every entry, in the order `mecha10 models list` shows them.
pub(crate) const CATALOG: &[CatalogEntry] = &[
    CatalogEntry {
        name: "mobilenet-v2",
        description: "MobileNet V2 image classifier (ONNX Model Zoo, opset 7)",
        url: "https://github.com/onnx/models/raw/main/validated/vision/classification/mobilenet/model/mobilenetv2-7.onnx",
        sha256: Some("c1c513582d56afceff8516c73804e484c81c6a830712ab6d682253f4a3cd042f"),
        size: Some(14_246_826),
        hash_source: "the Git LFS pointer of validated/vision/classification/mobilenet/model/mobilenetv2-7.onnx in github.com/onnx/models (commit 4c46cd00fbdb7cd30b6c1c17ab54f2e1f4f7b177)",
        task: Task::Classification,
        input_size: [224, 224],
        preprocessing: manifest::preprocessing(
            IMAGENET_MEAN,
            IMAGENET_STD,
            ChannelOrder::Rgb,
            Resize::Stretch,
        ),
        output: OutputLayout::Logits,
        labels_name: "ImageNet-1k",
        labels: include_str!("imagenet_labels.txt"),
    },
    CatalogEntry {
        name: "yolov8n",
        description: "YOLOv8 nano object detector, an Ultralytics export to ONNX (opset 12 or later)",
        url: "https://huggingface.co/Kalray/yolov8/resolve/main/yolov8n.onnx",
        sha256: None,
        size: None,
        hash_source: "unknown: Ultralytics publishes no ONNX file of yolov8n with a hash, and the hash of this mirror's copy was not checked against a published value",
        task: Task::Detection,
        input_size: [640, 640],
        preprocessing: manifest::preprocessing(
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            ChannelOrder::Rgb,
            Resize::Letterbox,
        ),
        output: OutputLayout::Yolov8,
        labels_name: "COCO",
        labels: include_str!("coco_labels.txt"),
    },
];

/// The entry named `name`.
pub(crate) fn find(name: &str) -> Option<&'static CatalogEntry> {
    CATALOG.iter().find(|e| e.name == name)
}

impl CatalogEntry {
    /// The manifest for a copy of this model from `url` whose SHA-256 is `sha256`.
    pub(crate) fn manifest(&self, url: &str, sha256: &str) -> Manifest {
        Manifest {
            task: self.task,
            input_size: self.input_size,
            preprocessing: self.preprocessing.clone(),
            output: self.output,
            source: manifest::source(url, sha256),
        }
    }

    /// How many labels the entry has.
    pub(crate) fn label_count(&self) -> usize {
        self.labels.lines().count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_files_have_the_class_counts_the_models_output() {
        let mobilenet = find("mobilenet-v2").unwrap();
        assert_eq!(mobilenet.label_count(), 1000);
        assert_eq!(mobilenet.labels.lines().next(), Some("tench"));
        assert_eq!(mobilenet.labels.lines().last(), Some("toilet tissue"));
        let yolo = find("yolov8n").unwrap();
        assert_eq!(yolo.label_count(), 80);
        assert_eq!(yolo.labels.lines().next(), Some("person"));
        assert_eq!(yolo.labels.lines().last(), Some("toothbrush"));
        for entry in CATALOG {
            assert!(entry.labels.lines().all(|l| !l.trim().is_empty()));
            assert!(entry.labels.ends_with('\n'));
        }
    }

    #[test]
    fn known_hashes_are_sha256_hex() {
        for entry in CATALOG {
            if let Some(h) = entry.sha256 {
                assert_eq!(h.len(), 64, "{}", entry.name);
                assert!(h
                    .bytes()
                    .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase()));
            }
        }
    }
}
