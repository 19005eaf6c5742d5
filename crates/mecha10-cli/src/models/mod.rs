//! `mecha10 models`: the ML models a project's vision nodes load from `models/<name>/`.
//!
//! A model directory holds `model.onnx`, `labels.txt` (one label per line), `config.json`
//! (the [`manifest`]) and, after `quantize`, `model-int8.onnx`. `pull` fills one from the
//! built-in [`catalog`], `import` from a file the user has, and `demo` with a small colour
//! classifier it builds itself ([`demo`]), to try the vision nodes offline.

mod catalog;
mod demo;
mod download;
mod install;
mod manifest;
mod onnx_file;
mod onnx_graph;
mod quantize;

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};

use crate::report::UsageError;
use catalog::CATALOG;
use manifest::{ChannelOrder, OutputLayout, Resize, Task};
pub(crate) use onnx_file::sha256_file;

/// The labels' file name.
use mecha10_vision::LABELS_FILE;
/// The model file's name inside `models/<name>/`.
use mecha10_vision::MODEL_FILE;
/// The int8 model `quantize` writes beside it.
use mecha10_vision::MODEL_INT8_FILE as INT8_FILE;

#[derive(Debug, Subcommand)]
pub(crate) enum ModelsCommand {
    /// List the catalog's models and the models in the project's `models/` directory.
    List(ProjectArg),
    /// Show a model: its catalog entry, and its local files with their sizes and hashes.
    Info {
        /// The model's name, e.g. `mobilenet-v2`.
        name: String,
        #[command(flatten)]
        project: ProjectArg,
    },
    /// Download a catalog model into `models/<name>/` (model.onnx, labels.txt, config.json),
    /// verifying its size and SHA-256 where the catalog knows them.
    Pull(PullArgs),
    /// Copy an ONNX file into `models/<name>/`: a catalog model fetched elsewhere, or a custom
    /// model with `--labels`, `--task` and `--input-size`.
    Import(ImportArgs),
    /// Build `models/colour-demo/`, a demo classifier that names the colour nearest a frame's
    /// average colour (it recognises no objects), with pictures for the camera: the vision
    /// nodes tried with nothing downloaded.
    Demo {
        /// Replace another model that is in `models/colour-demo/`.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        project: ProjectArg,
    },
    /// Quantize a model's weights to int8 with onnxruntime (from the project's `.venv`, made
    /// by `mecha10 setup`), writing `models/<name>/model-int8.onnx`.
    Quantize {
        /// The model's name.
        name: String,
        #[command(flatten)]
        project: ProjectArg,
    },
}

#[derive(Debug, Args)]
pub(crate) struct ProjectArg {
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub(crate) struct PullArgs {
    /// The catalog model, e.g. `mobilenet-v2` or `yolov8n`.
    pub(crate) name: String,
    /// Download from this URL (a mirror) instead of the catalog's.
    #[arg(long, value_name = "URL")]
    pub(crate) url: Option<String>,
    /// The SHA-256 the file must have (64 hex digits), instead of the catalog's; also checks a
    /// catalog model whose publisher gives no hash.
    #[arg(long, value_name = "HEX", value_parser = parse_sha256)]
    pub(crate) sha256: Option<String>,
    /// Download again even if `models/<name>/` already has the model, its labels and manifest.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) project: ProjectArg,
}

#[derive(Debug, Args)]
pub(crate) struct ImportArgs {
    /// The model's name: a catalog name, or any name for a custom model.
    pub(crate) name: String,
    /// The ONNX file to copy in.
    pub(crate) file: PathBuf,
    /// A custom model's labels, one per line.
    #[arg(long, value_name = "FILE")]
    pub(crate) labels: Option<PathBuf>,
    /// A custom model's task.
    #[arg(long, value_parser = manifest::spelled::<Task>(&["classification", "detection"]))]
    pub(crate) task: Option<Task>,
    /// A custom model's input width and height in pixels, e.g. `224,224`.
    #[arg(long, value_name = "W,H", value_parser = parse_input_size)]
    pub(crate) input_size: Option<[u32; 2]>,
    /// Per-channel mean subtracted after scaling pixels to 0..1 (default: ImageNet's
    /// `0.485,0.456,0.406` for classification, `0,0,0` for detection).
    #[arg(long, value_name = "R,G,B", value_parser = parse_triple)]
    pub(crate) mean: Option<[f32; 3]>,
    /// Per-channel divisor applied after the mean (default: ImageNet's `0.229,0.224,0.225` for
    /// classification, `1,1,1` for detection).
    #[arg(long, value_name = "R,G,B", value_parser = parse_triple)]
    pub(crate) std: Option<[f32; 3]>,
    /// The channel order the model takes (default: RGB).
    #[arg(long, ignore_case = true, value_parser = manifest::spelled::<ChannelOrder>(&["RGB", "BGR"]))]
    pub(crate) channel_order: Option<ChannelOrder>,
    /// How frames are brought to the input size (default: `stretch` for classification,
    /// `letterbox` for detection).
    #[arg(long, value_parser = manifest::spelled::<Resize>(&["stretch", "letterbox"]))]
    pub(crate) resize: Option<Resize>,
    /// What the output holds (default: `logits` for classification, `yolov8` for detection).
    #[arg(long, value_parser = manifest::spelled::<OutputLayout>(&["probabilities", "logits", "yolov8"]))]
    pub(crate) output: Option<OutputLayout>,
    /// Replace a model that is already in `models/<name>/`.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) project: ProjectArg,
}

impl ImportArgs {
    fn has_custom_options(&self) -> bool {
        self.labels.is_some()
            || self.task.is_some()
            || self.input_size.is_some()
            || self.mean.is_some()
            || self.std.is_some()
            || self.channel_order.is_some()
            || self.resize.is_some()
            || self.output.is_some()
    }
}

pub(crate) fn run(command: ModelsCommand) -> anyhow::Result<()> {
    match command {
        ModelsCommand::List(p) => list(&project_root(p)?),
        ModelsCommand::Info { name, project } => info(&project_root(project)?, &name),
        ModelsCommand::Pull(args) => {
            let root = project_root_of(&args.project)?;
            install::pull(&root, &args)
        }
        ModelsCommand::Import(args) => {
            let root = project_root_of(&args.project)?;
            install::import(&root, &args)
        }
        ModelsCommand::Demo { force, project } => demo::run(&project_root(project)?, force),
        ModelsCommand::Quantize { name, project } => {
            quantize::quantize(&project_root(project)?, &name)
        }
    }
}

fn project_root(p: ProjectArg) -> anyhow::Result<PathBuf> {
    Ok(crate::project::load_project(p.project)?.root)
}

fn project_root_of(p: &ProjectArg) -> anyhow::Result<PathBuf> {
    Ok(crate::project::load_project(p.project.clone())?.root)
}

/// `models/<name>/` of the project, after checking that `name` can name a directory.
fn model_dir(root: &Path, name: &str) -> anyhow::Result<PathBuf> {
    let valid = !name.is_empty()
        && name.len() <= 64
        && !name.starts_with(['.', '-'])
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !valid {
        return Err(UsageError(format!(
            "`{name}` cannot name a model: use letters, digits, `-`, `_` and `.` (at most 64, not starting with `.` or `-`)"
        ))
        .into());
    }
    Ok(root.join("models").join(name))
}

/// The path of `path` relative to the project root, for messages.
fn shown(root: &Path, path: &Path) -> String {
    path.strip_prefix(root)
        .unwrap_or(path)
        .display()
        .to_string()
}

fn catalog_names() -> String {
    CATALOG
        .iter()
        .map(|e| format!("`{}`", e.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Models in `models/` that are not in the catalog: directories with a model or a manifest.
fn local_models(root: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(root.join("models")) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .filter(|e| {
            let p = e.path();
            p.join(MODEL_FILE).is_file() || p.join(manifest::MANIFEST_FILE).is_file()
        })
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| catalog::find(n).is_none())
        .collect();
    names.sort();
    names
}

fn list(root: &Path) -> anyhow::Result<()> {
    let mut rows = vec![[
        "NAME".to_string(),
        "TASK".to_string(),
        "INPUT".to_string(),
        "IN PROJECT".to_string(),
        "ABOUT".to_string(),
    ]];
    for entry in CATALOG {
        rows.push([
            entry.name.to_string(),
            entry.task.as_str().to_string(),
            format!("{}x{}", entry.input_size[0], entry.input_size[1]),
            presence(&root.join("models").join(entry.name)),
            entry.description.to_string(),
        ]);
    }
    for name in local_models(root) {
        let dir = root.join("models").join(&name);
        let (task, input) = match manifest::read(&dir) {
            Ok(m) => (
                m.task.as_str().to_string(),
                format!("{}x{}", m.input_size[0], m.input_size[1]),
            ),
            Err(_) => ("?".to_string(), "?".to_string()),
        };
        let about = if demo::is_demo(&dir.join(MODEL_FILE)) {
            "the colour demo (`mecha10 models demo`): names colours, not objects"
        } else {
            "a local model, not in the catalog"
        };
        rows.push([name, task, input, presence(&dir), about.to_string()]);
    }
    let widths: Vec<usize> = (0..4)
        .map(|i| rows.iter().map(|r| r[i].len()).max().unwrap_or(0))
        .collect();
    for row in &rows {
        println!(
            "{:w0$}  {:w1$}  {:w2$}  {:w3$}  {}",
            row[0],
            row[1],
            row[2],
            row[3],
            row[4],
            w0 = widths[0],
            w1 = widths[1],
            w2 = widths[2],
            w3 = widths[3]
        );
    }
    println!();
    println!("Models live in {}; `mecha10 models pull NAME` downloads one, `mecha10 models info NAME` shows one.",
        root.join("models").display());
    println!(
        "Offline, `mecha10 models demo` builds `{}`, a colour classifier, to try the vision nodes with.",
        demo::NAME
    );
    Ok(())
}

fn presence(dir: &Path) -> String {
    match (
        dir.join(MODEL_FILE).is_file(),
        dir.join(INT8_FILE).is_file(),
    ) {
        (true, true) => "yes (+ int8)".into(),
        (true, false) => "yes".into(),
        (false, _) if dir.join(manifest::MANIFEST_FILE).is_file() => "no model.onnx".into(),
        (false, _) => "-".into(),
    }
}

fn info(root: &Path, name: &str) -> anyhow::Result<()> {
    let dir = model_dir(root, name)?;
    let entry = catalog::find(name);
    if entry.is_none() && !dir.is_dir() && name == demo::NAME {
        anyhow::bail!("no model `{name}` yet\n  = hint: `mecha10 models demo` builds it");
    }
    if entry.is_none() && !dir.is_dir() {
        anyhow::bail!(
            "no model `{name}`: it is not in the catalog ({}) and {} does not exist\n  = hint: `mecha10 models list` shows the models there are",
            catalog_names(),
            shown(root, &dir)
        );
    }
    println!("{name}");
    if let Some(e) = entry {
        println!("  catalog:        {}", e.description);
        println!("  source:         {}", e.url);
        match e.sha256 {
            Some(h) => println!("  sha256:         {h} (published)"),
            None => println!(
                "  sha256:         unknown (pull records what arrives but cannot verify it)"
            ),
        }
        if let Some(size) = e.size {
            println!("  size:           {size} bytes ({})", download::bytes(size));
        }
        println!("  hash from:      {}", e.hash_source);
        println!("  task:           {}", e.task.as_str());
        println!("  input size:     {}x{}", e.input_size[0], e.input_size[1]);
        println!("  preprocessing:  {}", manifest::summary(&e.preprocessing));
        println!("  output:         {}", e.output.as_str());
        println!(
            "  labels:         {} ({} classes)",
            e.labels_name,
            e.label_count()
        );
    } else if demo::is_demo(&dir.join(MODEL_FILE)) {
        println!(
            "  catalog:        not in the catalog: built by `mecha10 models demo`, {}",
            demo::ABOUT
        );
    } else {
        println!("  catalog:        not in the catalog (a local model)");
    }
    println!("  local files:    {}", shown(root, &dir));
    if !dir.is_dir() {
        println!("    none: `mecha10 models pull {name}` downloads it");
        return Ok(());
    }
    let manifest = manifest::read(&dir);
    for file in [MODEL_FILE, INT8_FILE, LABELS_FILE, manifest::MANIFEST_FILE] {
        let path = dir.join(file);
        if !path.is_file() {
            println!("    {file:16} missing");
            continue;
        }
        let (sha, size) = onnx_file::sha256_file(&path)?;
        let mut line = format!("    {file:16} {:>10}  sha256 {sha}", download::bytes(size));
        if file == MODEL_FILE {
            if let Ok(m) = &manifest {
                line += if manifest::recorded_sha256(m) == Some(sha.as_str()) {
                    "  (as recorded)"
                } else {
                    "  (DIFFERS from the recorded sha256)"
                };
            }
        }
        if file == LABELS_FILE {
            let count = std::fs::read_to_string(&path)
                .map(|t| t.lines().filter(|l| !l.trim().is_empty()).count())
                .unwrap_or(0);
            line += &format!("  ({count} labels)");
        }
        println!("{line}");
    }
    match manifest {
        Ok(m) => {
            println!("  manifest:");
            println!("    task:           {}", m.task.as_str());
            println!(
                "    input size:     {}x{}",
                m.input_size[0], m.input_size[1]
            );
            println!(
                "    preprocessing:  {}",
                manifest::summary(&m.preprocessing)
            );
            println!("    output:         {}", m.output.as_str());
            let source = m.source.clone().unwrap_or(manifest::ModelSource {
                url: None,
                sha256: None,
            });
            let url = match source.url.as_deref() {
                Some(url) => url,
                None if demo::is_demo(&dir.join(MODEL_FILE)) => {
                    "none: built on this machine by `mecha10 models demo`"
                }
                None => "unknown",
            };
            println!("    source url:     {url}");
            println!(
                "    recorded sha256 {}",
                source.sha256.as_deref().unwrap_or("none")
            );
        }
        Err(e) if dir.join(manifest::MANIFEST_FILE).is_file() => {
            println!("  manifest:       unreadable: {e:#}");
        }
        Err(_) => {}
    }
    Ok(())
}

fn parse_sha256(s: &str) -> Result<String, String> {
    let s = s.trim().to_ascii_lowercase();
    if s.len() == 64 && s.bytes().all(|b| b.is_ascii_hexdigit()) {
        Ok(s)
    } else {
        Err("expected 64 hex digits".into())
    }
}

fn parse_input_size(s: &str) -> Result<[u32; 2], String> {
    let parts: Vec<&str> = s.split([',', 'x']).map(str::trim).collect();
    let [w, h] = parts.as_slice() else {
        return Err("expected a width and a height, e.g. `224,224`".into());
    };
    let dim = |v: &str| match v.parse::<u32>() {
        Ok(n) if (1..=8192).contains(&n) => Ok(n),
        _ => Err(format!("`{v}` is not a size from 1 to 8192 pixels")),
    };
    Ok([dim(w)?, dim(h)?])
}

fn parse_triple(s: &str) -> Result<[f32; 3], String> {
    let values: Vec<f32> = s
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f32>()
                .map_err(|_| format!("`{v}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    match values.as_slice() {
        [r, g, b] if values.iter().all(|v| v.is_finite()) => Ok([*r, *g, *b]),
        [_, _, _] => Err("values must be finite".into()),
        _ => Err("expected three numbers, e.g. `0.485,0.456,0.406`".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn option_values_parse() {
        assert_eq!(parse_input_size("224,224"), Ok([224, 224]));
        assert_eq!(parse_input_size("320x240"), Ok([320, 240]));
        assert!(parse_input_size("0,10").is_err());
        assert!(parse_input_size("224").is_err());
        assert_eq!(parse_triple("0.5, 0.5,1"), Ok([0.5, 0.5, 1.0]));
        assert!(parse_triple("1,2").is_err());
        assert!(parse_triple("1,2,NaN").is_err());
        assert!(parse_sha256(&"A".repeat(64)).is_ok());
        assert!(parse_sha256("abc").is_err());
    }

    #[test]
    fn model_names_cannot_leave_models_dir() {
        let root = Path::new("/p");
        assert!(model_dir(root, "mobilenet-v2").is_ok());
        assert!(model_dir(root, "my_model.v2").is_ok());
        for bad in ["", "..", "../x", "a/b", ".hidden", "-x", "a b"] {
            assert!(model_dir(root, bad).is_err(), "{bad:?}");
        }
    }
}
