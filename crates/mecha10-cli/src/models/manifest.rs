//! `models/<name>/config.json` as `mecha10 models` writes and shows it. The type is the
//! vision crate's [`ModelManifest`](mecha10_vision::ModelManifest), the one the nodes read, so
//! what `pull` and `import` write is by construction what the nodes accept; this module adds
//! the command line's side: its spellings of the manifest's choices, and a one-line summary.
//!
//! ```json
//! { "task": "classification",
//!   "input_size": [224, 224],
//!   "preprocessing": { "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225],
//!                      "channel_order": "RGB", "resize": "stretch" },
//!   "output": "logits",
//!   "source": { "url": "https://...", "sha256": "<hex of the file we have>" } }
//! ```
//!
//! `input_size` is `[width, height]`; `mean` and `std` apply after pixels are scaled to 0..1.

use std::path::Path;

use anyhow::Context as _;
use clap::builder::{PossibleValuesParser, TypedValueParser};
pub(crate) use mecha10_vision::{
    ChannelOrder, ModelManifest as Manifest, ModelSource, OutputKind as OutputLayout,
    Preprocessing, ResizeMode as Resize, Task, MANIFEST_FILE,
};
use serde::de::DeserializeOwned;

/// Reads `dir/config.json` as the vision nodes will.
pub(crate) fn read(dir: &Path) -> anyhow::Result<Manifest> {
    let path = dir.join(MANIFEST_FILE);
    Ok(Manifest::read(
        &path,
        &path,
        "`mecha10 models pull` or `mecha10 models import` writes it",
    )?)
}

/// Writes `dir/config.json`.
pub(crate) fn write(manifest: &Manifest, dir: &Path) -> anyhow::Result<()> {
    let path = dir.join(MANIFEST_FILE);
    let mut text = manifest.to_json_pretty();
    text.push('\n');
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// Preprocessing with every field given, as `mecha10 models` writes it (a manifest it
/// writes never leaves the nodes to guess).
pub(crate) const fn preprocessing(
    mean: [f32; 3],
    std: [f32; 3],
    channel_order: ChannelOrder,
    resize: Resize,
) -> Preprocessing {
    Preprocessing {
        mean: Some(mean),
        std: Some(std),
        channel_order: Some(channel_order),
        resize: Some(resize),
    }
}

/// Where a copy came from and its SHA-256.
pub(crate) fn source(url: &str, sha256: &str) -> Option<ModelSource> {
    Some(ModelSource {
        url: Some(url.to_owned()),
        sha256: Some(sha256.to_owned()),
    })
}

/// The SHA-256 a manifest recorded, if any.
pub(crate) fn recorded_sha256(manifest: &Manifest) -> Option<&str> {
    manifest.source.as_ref()?.sha256.as_deref()
}

/// One line, in the manifest's own words; unset fields show as the nodes' defaults would
/// make them, marked `(default)`.
pub(crate) fn summary(p: &Preprocessing) -> String {
    let or_default =
        |set: Option<String>, default: &str| set.unwrap_or_else(|| format!("{default} (default)"));
    format!(
        "mean {}, std {}, {}, resize {}",
        or_default(p.mean.map(|m| format!("{m:?}")), "[0.0, 0.0, 0.0]"),
        or_default(p.std.map(|s| format!("{s:?}")), "[1.0, 1.0, 1.0]"),
        or_default(p.channel_order.map(|c| word(&c)), "RGB"),
        or_default(p.resize.map(|r| word(&r)), "by task"),
    )
}

/// The manifest's spelling of one of its enum values.
fn word<T: serde::Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(s)) => s,
        _ => String::new(),
    }
}

/// A command-line parser for one of the manifest's enums, accepting exactly the manifest's
/// spellings (`values`, which `--help` lists); the argument's `ignore_case` lets `rgb` in.
pub(crate) fn spelled<T>(values: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: DeserializeOwned + Clone + Send + Sync + 'static,
{
    PossibleValuesParser::new(values).try_map(move |word: String| {
        // With `ignore_case`, clap hands over the word as typed.
        let canonical = values
            .iter()
            .find(|v| v.eq_ignore_ascii_case(&word))
            .map_or(word, |v| (*v).to_owned());
        serde_json::from_value::<T>(serde_json::Value::String(canonical)).map_err(|e| e.to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_wire_format_is_the_documented_one() {
        let manifest = Manifest {
            task: Task::Classification,
            input_size: [224, 224],
            preprocessing: preprocessing(
                [0.485, 0.456, 0.406],
                [0.229, 0.224, 0.225],
                ChannelOrder::Rgb,
                Resize::Stretch,
            ),
            output: OutputLayout::Logits,
            source: source("https://example.com/m.onnx", "ab"),
        };
        let json: serde_json::Value = serde_json::from_str(&manifest.to_json_pretty()).unwrap();
        assert_eq!(
            json,
            serde_json::json!({
                "task": "classification",
                "input_size": [224, 224],
                "preprocessing": {
                    "mean": [0.485, 0.456, 0.406],
                    "std": [0.229, 0.224, 0.225],
                    "channel_order": "RGB",
                    "resize": "stretch"
                },
                "output": "logits",
                "source": { "url": "https://example.com/m.onnx", "sha256": "ab" }
            })
        );
        // What `mecha10 models` writes, the nodes read.
        let back = Manifest::parse("config.json", &manifest.to_json_pretty()).unwrap();
        assert_eq!(back, manifest);
        assert_eq!(recorded_sha256(&back), Some("ab"));
    }

    #[test]
    fn the_summary_names_every_choice_and_the_defaults() {
        let full = preprocessing([0.0; 3], [1.0; 3], ChannelOrder::Bgr, Resize::Letterbox);
        assert_eq!(
            summary(&full),
            "mean [0.0, 0.0, 0.0], std [1.0, 1.0, 1.0], BGR, resize letterbox"
        );
        assert_eq!(
            summary(&Preprocessing::default()),
            "mean [0.0, 0.0, 0.0] (default), std [1.0, 1.0, 1.0] (default), RGB (default), resize by task (default)"
        );
    }

    #[test]
    fn the_command_line_takes_the_manifest_spellings() {
        #[derive(clap::Parser, Debug)]
        struct Args {
            #[arg(long, ignore_case = true, value_parser = spelled::<ChannelOrder>(&["RGB", "BGR"]))]
            order: ChannelOrder,
            #[arg(long, value_parser = spelled::<OutputLayout>(&["probabilities", "logits", "yolov8"]))]
            output: OutputLayout,
        }
        use clap::Parser as _;
        let args = Args::try_parse_from(["x", "--order", "bgr", "--output", "yolov8"]).unwrap();
        assert_eq!(
            (args.order, args.output),
            (ChannelOrder::Bgr, OutputLayout::Yolov8)
        );
        let args = Args::try_parse_from(["x", "--order", "RGB", "--output", "logits"]).unwrap();
        assert_eq!(args.order, ChannelOrder::Rgb);
        let wrong = Args::try_parse_from(["x", "--order", "GBR", "--output", "logits"])
            .unwrap_err()
            .to_string();
        assert!(wrong.contains("[possible values: RGB, BGR]"), "{wrong}");
    }
}
