//! Where custom nodes are compiled: one cargo **build directory** (cargo's `build.build-dir`,
//! where its intermediate files live) shared by all of a user's projects and by each project's
//! own `cargo build`, so zenoh and the framework are compiled once per profile on a machine,
//! not once per project and again for the robot binary.
//!
//! The directory is the one cargo itself would use for the project, so that the node host
//! that `mecha10 dev` and `build` compile and the spec's `cargo build --release --features
//! target-robot` find each other's artifacts:
//!
//! 1. `CARGO_BUILD_BUILD_DIR`, when set;
//! 2. else `build.build-dir` of the first cargo config file that sets it, from the project's
//!    directory up, then `$CARGO_HOME/config.toml`. `mecha10 init` writes the project's
//!    `.cargo/config.toml` with [`SHARED_BUILD_DIR`];
//! 3. else `CARGO_TARGET_DIR` (cargo's default build directory is the target directory);
//! 4. else, for the node host only, [`SHARED_BUILD_DIR`] expanded: `~/.cargo/mecha10/build`
//!    (`<project>/target` without a home directory).
//!
//! Sharing works because every node host is built from the same resolution (the framework's
//! own `Cargo.lock`, which `init` also gives the project) with the same features and profile
//! settings, so cargo finds the framework's artifacts already built. The binaries themselves
//! go to the project's own target directory.

use std::path::{Path, PathBuf};

/// The build directory that `mecha10 init` writes into a project's `.cargo/config.toml`, as
/// cargo spells it: under cargo's home, where the crates' sources already are.
pub const SHARED_BUILD_DIR: &str = "{cargo-cache-home}/mecha10/build";

/// The file a build directory holds once the framework is compiled in it for a profile.
const PREPARED_MARKER: &str = ".mecha10-prepared";

/// The cargo build directory for the builds of the project at `root` (see the module's
/// documentation).
pub fn build_dir(root: &Path) -> PathBuf {
    if let Some(dir) = env_path("CARGO_BUILD_BUILD_DIR") {
        return std::path::absolute(&dir).unwrap_or(dir);
    }
    if let Some(dir) = configured_build_dir(root, cargo_home().as_deref()) {
        return dir;
    }
    if env_path("CARGO_TARGET_DIR").is_some() {
        return target_dir(root);
    }
    match cargo_home() {
        Some(home) => expand(SHARED_BUILD_DIR, root, &home),
        None => root.join("target"),
    }
}

/// Where the project's own binaries go, the node host's among them: `CARGO_TARGET_DIR`
/// (relative to the project), else `<project>/target`.
pub fn target_dir(root: &Path) -> PathBuf {
    env_path("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), |dir| root.join(dir))
}

fn env_path(name: &str) -> Option<PathBuf> {
    std::env::var_os(name)
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
}

/// `$CARGO_HOME`, else `~/.cargo`.
fn cargo_home() -> Option<PathBuf> {
    let absolute = |v: std::ffi::OsString| Some(PathBuf::from(v)).filter(|p| p.is_absolute());
    std::env::var_os("CARGO_HOME")
        .and_then(absolute)
        .or_else(|| {
            std::env::var_os("HOME")
                .and_then(absolute)
                .map(|home| home.join(".cargo"))
        })
}

/// `build.build-dir` as cargo reads it for a build started in `root`: the first config file
/// that sets it, from `root` up, then cargo's home. A value with a template that only cargo
/// can expand (`{workspace-path-hash}`) names no directory shared with the node host.
fn configured_build_dir(root: &Path, home: Option<&Path>) -> Option<PathBuf> {
    let mut files: Vec<PathBuf> = root
        .ancestors()
        .flat_map(|dir| {
            let dot = dir.join(".cargo");
            [dot.join("config.toml"), dot.join("config")]
        })
        .collect();
    if let Some(home) = home {
        files.push(home.join("config.toml"));
        files.push(home.join("config"));
    }
    let (file, value) = files.iter().find_map(|file| {
        let text = std::fs::read_to_string(file).ok()?;
        let table = text.parse::<toml::Table>().ok()?;
        let value = table.get("build")?.get("build-dir")?.as_str()?.to_owned();
        Some((file, value))
    })?;
    // Relative values are relative to the directory that holds `.cargo/`.
    let base = file.parent()?.parent()?;
    let dir = expand(&value, root, home.unwrap_or(base));
    let unknown = dir.to_string_lossy().contains('{');
    (!unknown).then(|| base.join(dir))
}

/// `value` with cargo's `{workspace-root}` and `{cargo-cache-home}` expanded.
fn expand(value: &str, root: &Path, cargo_home: &Path) -> PathBuf {
    PathBuf::from(
        value
            .replace("{workspace-root}", &root.to_string_lossy())
            .replace("{cargo-cache-home}", &cargo_home.to_string_lossy()),
    )
}

/// The node host's package (and binary) name for the project at `root` named `name`:
/// `mecha10-node-host-<name>-<hash of the path>`, so projects sharing a target directory, even
/// two with one name, each have their own binary.
pub(crate) fn host_package(name: &str, root: &Path) -> String {
    let root = root.canonicalize().unwrap_or_else(|_| root.to_path_buf());
    let slug: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .take(32)
        .collect();
    let slug = slug.trim_matches('-');
    let hash = fnv1a(root.as_os_str().as_encoded_bytes());
    if slug.is_empty() {
        format!("mecha10-node-host-{:08x}", hash as u32)
    } else {
        format!("mecha10-node-host-{slug}-{:08x}", hash as u32)
    }
}

/// FNV-1a, 64 bits: stable across Rust versions, unlike `DefaultHasher`.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Whether the framework has been compiled in `target` for the profile.
pub(crate) fn is_prepared(target: &Path, release: bool) -> bool {
    target
        .join(profile_dir(release))
        .join(PREPARED_MARKER)
        .is_file()
}

/// Records that the framework is compiled in `target` for the profile.
pub(crate) fn mark_prepared(target: &Path, release: bool) {
    let dir = target.join(profile_dir(release));
    // Only a hint for the next build's message: failing to write it loses nothing.
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(
        dir.join(PREPARED_MARKER),
        "The Mecha10 framework is compiled here.\n",
    );
}

/// cargo's output directory for the profile.
pub(crate) fn profile_dir(release: bool) -> &'static str {
    if release {
        "release"
    } else {
        "debug"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_packages_differ_by_path_and_are_valid_names() {
        let a = host_package("My Robot", Path::new("/nonexistent/a/my-robot"));
        let b = host_package("My Robot", Path::new("/nonexistent/b/my-robot"));
        assert!(a.starts_with("mecha10-node-host-my-robot-"), "{a}");
        assert_ne!(a, b);
        assert_eq!(
            a,
            host_package("My Robot", Path::new("/nonexistent/a/my-robot"))
        );
        assert!(host_package("???", Path::new("/x")).starts_with("mecha10-node-host-"));
        assert!(a
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'));
    }

    #[test]
    fn fnv1a_matches_its_reference_values() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn the_build_dir_is_read_as_cargo_reads_it() {
        let dir = tempfile::tempdir().expect("temp dir");
        let home = dir.path().join("cargo-home");
        let project = dir.path().join("robots/my-robot");
        std::fs::create_dir_all(project.join(".cargo")).expect("mkdir");
        assert_eq!(configured_build_dir(&project, Some(&home)), None);
        let config =
            |text: &str| std::fs::write(project.join(".cargo/config.toml"), text).expect("write");
        config(&format!("[build]\nbuild-dir = \"{SHARED_BUILD_DIR}\"\n"));
        assert_eq!(
            configured_build_dir(&project, Some(&home)),
            Some(home.join("mecha10/build"))
        );
        // Relative to the directory that holds `.cargo/`; `{workspace-root}` is the project.
        config("[build]\nbuild-dir = \"b\"\n");
        assert_eq!(
            configured_build_dir(&project, Some(&home)),
            Some(project.join("b"))
        );
        config("[build]\nbuild-dir = \"{workspace-root}/x\"\n");
        assert_eq!(
            configured_build_dir(&project, Some(&home)),
            Some(project.join("x"))
        );
        // Only cargo can expand the workspace's hash: nothing to share.
        config("[build]\nbuild-dir = \"{cargo-cache-home}/{workspace-path-hash}\"\n");
        assert_eq!(configured_build_dir(&project, Some(&home)), None);
        // A file without the key defers to the next one up, then cargo's home.
        config("[build]\njobs = 1\n");
        std::fs::create_dir_all(dir.path().join("robots/.cargo")).expect("mkdir");
        std::fs::write(
            dir.path().join("robots/.cargo/config.toml"),
            "[build]\nbuild-dir = \"shared\"\n",
        )
        .expect("write");
        assert_eq!(
            configured_build_dir(&project, Some(&home)),
            Some(dir.path().join("robots/shared"))
        );
        std::fs::remove_file(dir.path().join("robots/.cargo/config.toml")).expect("rm");
        std::fs::create_dir_all(&home).expect("mkdir");
        std::fs::write(
            home.join("config.toml"),
            "build.build-dir = \"/elsewhere\"\n",
        )
        .expect("write");
        assert_eq!(
            configured_build_dir(&project, Some(&home)),
            Some(PathBuf::from("/elsewhere"))
        );
    }

    #[test]
    fn the_prepared_marker_is_per_profile() {
        let dir = tempfile::tempdir().expect("temp dir");
        assert!(!is_prepared(dir.path(), false));
        mark_prepared(dir.path(), false);
        assert!(is_prepared(dir.path(), false));
        assert!(!is_prepared(dir.path(), true));
    }
}
