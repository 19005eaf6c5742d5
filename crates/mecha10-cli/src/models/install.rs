//! `models pull` and `models import`: a model file, its labels and its manifest into
//! `models/<name>/`; [`install`] is their last step, and `models demo`'s.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use super::catalog::{self, CatalogEntry};
use super::download::{self, DownloadError};
use super::manifest::{self, ChannelOrder, Manifest, OutputLayout, Resize, Task};
use super::onnx_file::{check_onnx, sha256_file};
use super::{
    catalog_names, model_dir, shown, ImportArgs, PullArgs, INT8_FILE, LABELS_FILE, MODEL_FILE,
};
use crate::report::UsageError;

/// What the file must be, and who said so.
struct Expected {
    sha256: Option<String>,
    size: Option<u64>,
    from: &'static str,
}

pub(crate) fn pull(root: &Path, args: &PullArgs) -> anyhow::Result<()> {
    let name = args.name.as_str();
    let dir = model_dir(root, name)?;
    let entry = catalog::find(name).ok_or_else(|| {
        UsageError(format!(
            "`{name}` is not in the catalog ({}); for a model of your own, use `mecha10 models import {name} FILE --labels FILE --task TASK --input-size W,H`",
            catalog_names()
        ))
    })?;
    let model = dir.join(MODEL_FILE);
    let complete = [MODEL_FILE, LABELS_FILE, super::manifest::MANIFEST_FILE]
        .iter()
        .all(|f| dir.join(f).is_file());
    if complete && !args.force {
        let (sha, _) = sha256_file(&model)?;
        println!(
            "{} is already there (sha256 {sha}); nothing to do. Pass --force to download it again.",
            shown(root, &model)
        );
        return Ok(());
    }
    let url = args.url.as_deref().unwrap_or(entry.url);
    let expected = match &args.sha256 {
        Some(h) => Expected {
            sha256: Some(h.clone()),
            size: None,
            from: "--sha256",
        },
        None => Expected {
            sha256: entry.sha256.map(str::to_string),
            size: entry.size,
            from: "the catalog",
        },
    };
    let created = CreatedDirs::create(&dir)?;
    let part = dir.join(".model.onnx.part");
    eprintln!("Downloading {name} from {url}");
    let got = match download::download(url, &part) {
        Ok(got) => got,
        Err(e) => {
            let _ = std::fs::remove_file(&part);
            return Err(match e {
                DownloadError::Network(why) => anyhow::anyhow!(
                    "cannot download `{name}` from {url}: {why}\n  = hint: fetch the file another way (a browser, another machine) and run `mecha10 models import {name} FILE`; to try the vision nodes meanwhile, `mecha10 models demo` builds a colour classifier offline"
                ),
                DownloadError::Local(e) => e,
            });
        }
    };
    let checked = verify(got.size, &got.sha256, &expected)
        .map_err(anyhow::Error::msg)
        .and_then(|()| check_onnx(&part));
    if let Err(e) = checked {
        let _ = std::fs::remove_file(&part);
        anyhow::bail!("the file downloaded for `{name}` from {url} was not kept: {e:#}");
    }
    install(
        &dir,
        &part,
        created,
        entry.labels,
        &entry.manifest(url, &got.sha256),
    )?;
    println!(
        "Pulled {name} ({}) into {}: {MODEL_FILE}, {LABELS_FILE}, config.json",
        download::bytes(got.size),
        shown(root, &dir)
    );
    println!("  sha256 {} {}", got.sha256, verdict(&expected));
    Ok(())
}

pub(crate) fn import(root: &Path, args: &ImportArgs) -> anyhow::Result<()> {
    let name = args.name.as_str();
    let dir = model_dir(root, name)?;
    let file = &args.file;
    if !file.is_file() {
        anyhow::bail!("cannot import `{name}`: {} is not a file", file.display());
    }
    let entry = catalog::find(name);
    if entry.is_some() && args.has_custom_options() {
        return Err(UsageError(format!(
            "`{name}` is a catalog model: its labels and manifest come from the catalog; to set your own, import it under another name"
        ))
        .into());
    }
    let model = dir.join(MODEL_FILE);
    if model.is_file() && !args.force {
        anyhow::bail!(
            "cannot import `{name}`: {} is already there\n  = hint: pass --force to replace it",
            shown(root, &model)
        );
    }
    check_onnx(file).with_context(|| format!("cannot import `{name}`"))?;
    let (labels, manifest_for) = match entry {
        Some(e) => (e.labels.to_string(), Plan::Catalog(e)),
        None => custom_plan(name, args)?,
    };
    let created = CreatedDirs::create(&dir)?;
    let part = dir.join(".model.onnx.part");
    std::fs::copy(file, &part)
        .with_context(|| format!("cannot copy {} to {}", file.display(), part.display()))?;
    let (sha, size) = sha256_file(&part)?;
    let expected = match entry {
        Some(e) => Expected {
            sha256: e.sha256.map(str::to_string),
            size: e.size,
            from: "the catalog",
        },
        None => Expected {
            sha256: None,
            size: None,
            from: "",
        },
    };
    if let Err(why) = verify(size, &sha, &expected) {
        let _ = std::fs::remove_file(&part);
        anyhow::bail!(
            "cannot import {} as `{name}`: {why}\n  = hint: if it is another build of the model on purpose, import it under another name with --labels, --task and --input-size",
            file.display()
        );
    }
    let manifest = match manifest_for {
        Plan::Catalog(e) => e.manifest(e.url, &sha),
        Plan::Custom(m) => Manifest {
            source: manifest::source(&file_url(file), &sha),
            ..*m
        },
    };
    install(&dir, &part, created, &labels, &manifest)?;
    println!(
        "Imported {} as {name} ({}) into {}: {MODEL_FILE}, {LABELS_FILE}, config.json",
        file.display(),
        download::bytes(size),
        shown(root, &dir)
    );
    let note = if entry.is_some() {
        verdict(&expected)
    } else {
        "(recorded in config.json)".to_string()
    };
    println!("  sha256 {sha} {note}");
    Ok(())
}

/// The directories that making `models/<name>/` created (it, and `models/` when that was
/// missing too). Unless the model is kept, they are removed again when this is dropped, if
/// they are still empty: a failed or refused pull or import leaves no empty `models/<name>/`.
pub(super) struct CreatedDirs {
    /// Deepest first, so each is empty by the time its parent is tried.
    dirs: Vec<PathBuf>,
}

impl CreatedDirs {
    pub(super) fn create(dir: &Path) -> anyhow::Result<CreatedDirs> {
        let dirs = dir
            .ancestors()
            .take_while(|d| !d.as_os_str().is_empty() && !d.exists())
            .map(Path::to_path_buf)
            .collect();
        let created = CreatedDirs { dirs };
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(created)
    }

    /// The model is in: nothing is removed.
    fn keep(mut self) {
        self.dirs.clear();
    }
}

impl Drop for CreatedDirs {
    fn drop(&mut self) {
        for dir in &self.dirs {
            // `remove_dir` removes only an empty directory, so nothing of the user's goes.
            let _ = std::fs::remove_dir(dir);
        }
    }
}

enum Plan {
    Catalog(&'static CatalogEntry),
    Custom(Box<Manifest>),
}

fn custom_plan(name: &str, args: &ImportArgs) -> anyhow::Result<(String, Plan)> {
    let (Some(labels_path), Some(task), Some(input_size)) =
        (&args.labels, args.task, args.input_size)
    else {
        return Err(UsageError(format!(
            "`{name}` is not in the catalog ({}), so a custom model needs --labels FILE, --task classification|detection and --input-size W,H",
            catalog_names()
        ))
        .into());
    };
    let labels = read_labels(labels_path)?;
    let detection = task == Task::Detection;
    let std = args.std.unwrap_or(if detection {
        [1.0; 3]
    } else {
        [0.229, 0.224, 0.225]
    });
    let manifest = Manifest {
        task,
        input_size,
        preprocessing: manifest::preprocessing(
            args.mean.unwrap_or(if detection {
                [0.0; 3]
            } else {
                [0.485, 0.456, 0.406]
            }),
            std,
            args.channel_order.unwrap_or(ChannelOrder::Rgb),
            args.resize.unwrap_or(if detection {
                Resize::Letterbox
            } else {
                Resize::Stretch
            }),
        ),
        output: args.output.unwrap_or(if detection {
            OutputLayout::Yolov8
        } else {
            OutputLayout::Logits
        }),
        source: None,
    };
    if detection != (manifest.output == OutputLayout::Yolov8) {
        return Err(UsageError(format!(
            "--output {} does not go with --task {}: detection models give `yolov8`, classifiers `logits` or `probabilities`",
            manifest.output.as_str(),
            task.as_str()
        ))
        .into());
    }
    if let Some(i) = std.iter().position(|&s| s == 0.0) {
        return Err(UsageError(format!("--std value {} is 0, which cannot divide", i + 1)).into());
    }
    Ok((labels, Plan::Custom(Box::new(manifest))))
}

/// A labels file as `labels.txt` stores it: one label per line, no blank lines, `\n` endings.
fn read_labels(path: &Path) -> anyhow::Result<String> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the labels file {}", path.display()))?;
    let labels: Vec<&str> = text.lines().map(str::trim).collect();
    let labels: Vec<&str> = match labels.iter().rposition(|l| !l.is_empty()) {
        Some(last) => labels[..=last].to_vec(),
        None => anyhow::bail!("the labels file {} has no labels", path.display()),
    };
    if let Some(i) = labels.iter().position(|l| l.is_empty()) {
        anyhow::bail!(
            "the labels file {} has an empty line {}: labels are one per line, a line's number is its class index plus one",
            path.display(),
            i + 1
        );
    }
    Ok(labels.iter().map(|l| format!("{l}\n")).collect())
}

fn verify(size: u64, sha256: &str, expected: &Expected) -> Result<(), String> {
    if let Some(want) = expected.size {
        if want != size {
            return Err(format!(
                "it is {size} bytes, but {} says {want}",
                expected.from
            ));
        }
    }
    if let Some(want) = &expected.sha256 {
        if want != sha256 {
            return Err(format!(
                "its sha256 is {sha256}, but {} says {want}",
                expected.from
            ));
        }
    }
    Ok(())
}

fn verdict(expected: &Expected) -> String {
    match &expected.sha256 {
        Some(_) => format!("(verified against {})", expected.from),
        None => "(recorded in config.json; not verified: the catalog has no published hash for this model)".to_string(),
    }
}

/// The last step of `pull`, `import` and `demo`, once `part` (`dir/.model.onnx.part`) is
/// checked: it becomes `model.onnx`, the directories made for it stay, and its labels and
/// manifest are written beside it.
pub(super) fn install(
    dir: &Path,
    part: &Path,
    created: CreatedDirs,
    labels: &str,
    manifest: &Manifest,
) -> anyhow::Result<()> {
    replace_model(dir, part)?;
    created.keep();
    write_companions(dir, labels, manifest)
}

/// Renames `part` to `dir/model.onnx`, dropping an int8 model made from the one it replaces.
fn replace_model(dir: &Path, part: &Path) -> anyhow::Result<()> {
    let int8 = dir.join(INT8_FILE);
    if int8.exists() {
        std::fs::remove_file(&int8)
            .with_context(|| format!("cannot remove the old {}", int8.display()))?;
    }
    let model = dir.join(MODEL_FILE);
    std::fs::rename(part, &model)
        .with_context(|| format!("cannot move {} to {}", part.display(), model.display()))
}

fn write_companions(dir: &Path, labels: &str, manifest: &Manifest) -> anyhow::Result<()> {
    let path = dir.join(LABELS_FILE);
    std::fs::write(&path, labels).with_context(|| format!("cannot write {}", path.display()))?;
    manifest::write(manifest, dir)
}

fn file_url(file: &Path) -> String {
    let absolute: PathBuf = std::path::absolute(file).unwrap_or_else(|_| file.to_path_buf());
    format!("file://{}", absolute.display())
}
