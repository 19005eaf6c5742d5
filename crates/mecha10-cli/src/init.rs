//! `mecha10 init <name>`: a new robot project from `templates/project/`.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::args::InitArgs;
use crate::report::UsageError;

macro_rules! template {
    ($($path:literal),* $(,)?) => {
        &[$(($path, include_str!(concat!("../../../templates/project/", $path)))),*]
    };
}

/// Every file of the template, by its path in the new project. `gitignore` and
/// `cargo-config.toml` (`.cargo/config.toml`) are stored without their dots so that the
/// framework's own `.gitignore` and cargo settings do not apply to them.
const TEMPLATE: &[(&str, &str)] = template![
    "README.md",
    "mecha10.json",
    "Cargo.toml",
    "build.rs",
    "src/main.rs",
    "gitignore",
    "cargo-config.toml",
    "requirements.txt",
    "behaviors/idle_wander.json",
    "behaviors/patrol_simple.json",
    "configs/nodes/@mecha10/speaker/config.json",
    "configs/nodes/@mecha10/listener/config.json",
    "configs/nodes/@mecha10/behavior-executor/config.json",
    "configs/nodes/@mecha10/teleop/config.json",
    "configs/nodes/@mecha10/motor/config.json",
    "configs/simulation/config.json",
    "nodes/.gitkeep",
    "drivers/.gitkeep",
    "types/.gitkeep",
    "simulation/models/model.json",
    "simulation/environments/basic_arena/environment.json",
    "logs/.gitkeep",
];

pub(crate) fn run(args: InitArgs) -> anyhow::Result<()> {
    let dir = args.name;
    let name = project_name(&dir)?;
    if dir.exists() {
        let not_empty = std::fs::read_dir(&dir)
            .with_context(|| format!("cannot read {}", dir.display()))?
            .next()
            .is_some();
        if not_empty && !args.force {
            return Err(UsageError(format!(
                "{} already exists and is not empty; choose another name, or pass --force to write the template into it",
                dir.display()
            ))
            .into());
        }
    }
    let framework = mecha10_runtime::framework_root();
    let patch = mecha10_runtime::patch_table(&framework);
    let profiles = mecha10_runtime::profile_tables(&framework);
    for (path, text) in TEMPLATE {
        let target = dir.join(target_path(path));
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
        let content = text
            .replace("{{project_name}}", &name)
            .replace("{{patch_table}}", patch.trim_end())
            .replace("{{profiles}}", profiles.trim())
            .replace("{{shared_build_dir}}", mecha10_runtime::SHARED_BUILD_DIR);
        std::fs::write(&target, content)
            .with_context(|| format!("cannot write {}", target.display()))?;
    }
    copy_lock(&framework, &dir)?;
    println!("Created robot project `{name}` in {}", dir.display());
    println!();
    println!("Next:");
    println!("  cd {}", dir.display());
    println!("  mecha10 dev                    # speaker and listener talk over the bus");
    println!("  mecha10 dev --mode simulation  # a simulated rover driven by a behavior tree");
    Ok(())
}

/// The framework's own `Cargo.lock` as the project's first one, so that the project resolves
/// to the versions the node host is built with and its builds reuse the node host's artifacts
/// (cargo drops what the project does not use at its first build). A checkout without one
/// leaves cargo to resolve afresh.
fn copy_lock(framework: &Path, dir: &Path) -> anyhow::Result<()> {
    let lock = framework.join("Cargo.lock");
    let to = dir.join("Cargo.lock");
    if !lock.is_file() || to.exists() {
        return Ok(());
    }
    std::fs::copy(&lock, &to)
        .map(drop)
        .with_context(|| format!("cannot copy {} to {}", lock.display(), to.display()))
}

fn target_path(template_path: &str) -> PathBuf {
    match template_path {
        "gitignore" => PathBuf::from(".gitignore"),
        "cargo-config.toml" => PathBuf::from(".cargo/config.toml"),
        other => PathBuf::from(other),
    }
}

/// The project's name: the directory's last component, which must also be a valid crate name
/// since the project's `Cargo.toml` is named after it.
fn project_name(dir: &Path) -> anyhow::Result<String> {
    // `mecha10 init .` names the project after the directory it is run in.
    let absolute;
    let dir = if dir.file_name().is_none() {
        absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
        absolute.components().as_path()
    } else {
        dir
    };
    let name = dir.file_name().and_then(|n| n.to_str()).ok_or_else(|| {
        UsageError(format!(
            "`{}` does not end in a directory name",
            dir.display()
        ))
    })?;
    let valid = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !valid {
        return Err(UsageError(format!(
            "`{name}` cannot name a robot project: use letters, digits, `-` and `_`, starting with a letter (it becomes the crate name)"
        ))
        .into());
    }
    Ok(name.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_must_be_crate_names() {
        assert_eq!(
            project_name(Path::new("/tmp/my-robot")).unwrap(),
            "my-robot"
        );
        assert!(project_name(Path::new("9lives")).is_err());
        assert!(project_name(Path::new("my robot")).is_err());
    }

    #[test]
    fn the_project_shares_the_node_hosts_build_directory() {
        let (_, text) = TEMPLATE
            .iter()
            .find(|(path, _)| *path == "cargo-config.toml")
            .expect("the template has a cargo config");
        assert_eq!(
            target_path("cargo-config.toml"),
            PathBuf::from(".cargo/config.toml")
        );
        let config: toml_edit::DocumentMut = text
            .replace("{{shared_build_dir}}", mecha10_runtime::SHARED_BUILD_DIR)
            .parse()
            .expect("TOML");
        assert_eq!(
            config["build"]["build-dir"].as_str(),
            Some(mecha10_runtime::SHARED_BUILD_DIR)
        );
        let (_, manifest) = TEMPLATE
            .iter()
            .find(|(path, _)| *path == "Cargo.toml")
            .expect("the template has a Cargo.toml");
        assert!(manifest.contains("\n{{profiles}}\n"), "{manifest}");
    }

    #[test]
    fn the_override_files_mecha10_json_names_are_written() {
        let (_, text) = TEMPLATE
            .iter()
            .find(|(path, _)| *path == "mecha10.json")
            .expect("the template has a mecha10.json");
        let project: serde_json::Value = serde_json::from_str(text).expect("mecha10.json");
        for field in ["model_config", "environment_config"] {
            let file = project["simulation"][field]
                .as_str()
                .unwrap_or_else(|| panic!("simulation.{field} is set"));
            assert!(
                TEMPLATE.iter().any(|(path, _)| *path == file),
                "simulation.{field} names {file}, which init does not write"
            );
        }
    }

    #[test]
    fn every_template_json_file_parses() {
        for (path, text) in TEMPLATE {
            if path.ends_with(".json") {
                let text = text.replace("{{project_name}}", "x");
                mecha10_jsonc::Document::parse(*path, text)
                    .unwrap_or_else(|e| panic!("{}", e.render()));
            }
        }
    }
}
