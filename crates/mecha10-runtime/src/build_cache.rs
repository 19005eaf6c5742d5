//! Where custom nodes are compiled: one cargo target directory per Rust toolchain, shared by
//! all of a user's projects, so zenoh and the framework are compiled once, not once a project.
//!
//! `CARGO_TARGET_DIR`, when set, wins (relative to the project). Otherwise the directory is
//! `$XDG_CACHE_HOME/mecha10/target/<toolchain>` (or `~/.cache/...`), where `<toolchain>` is
//! the `rustc` release and commit: a new compiler gets a new directory instead of rebuilding
//! (and growing) the old one. Without a home directory it falls back to `<project>/target`.
//!
//! Sharing works because every node host is built from the same resolution (the framework's
//! own `Cargo.lock`) with the same features, so cargo finds the framework's artifacts already
//! built. Each project's node host has its own package name, so two projects' binaries do not
//! overwrite each other.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The variable that names the cache root in place of `$XDG_CACHE_HOME/mecha10`.
pub const CACHE_DIR_VAR: &str = "MECHA10_CACHE_DIR";

/// The file a target directory holds once the framework is compiled in it for a profile.
const PREPARED_MARKER: &str = ".mecha10-prepared";

/// The cargo target directory for the builds of the project at `root` (see the module's
/// documentation).
pub fn target_dir(root: &Path) -> PathBuf {
    if let Some(dir) = std::env::var_os("CARGO_TARGET_DIR").filter(|d| !d.is_empty()) {
        let dir = PathBuf::from(dir);
        return if dir.is_absolute() {
            dir
        } else {
            root.join(dir)
        };
    }
    match cache_root() {
        Some(cache) => cache
            .join("target")
            .join(toolchain_key(&rustc_version(root))),
        None => root.join("target"),
    }
}

/// `MECHA10_CACHE_DIR`, else `$XDG_CACHE_HOME/mecha10`, else `~/.cache/mecha10`.
pub fn cache_root() -> Option<PathBuf> {
    let absolute = |v: std::ffi::OsString| Some(PathBuf::from(v)).filter(|p| p.is_absolute());
    if let Some(dir) = std::env::var_os(CACHE_DIR_VAR).and_then(absolute) {
        return Some(dir);
    }
    if let Some(dir) = std::env::var_os("XDG_CACHE_HOME").and_then(absolute) {
        return Some(dir.join("mecha10"));
    }
    std::env::var_os("HOME")
        .and_then(absolute)
        .map(|home| home.join(".cache").join("mecha10"))
}

/// `rustc -vV` as run for the project (a `rust-toolchain.toml` there applies), or "" when
/// rustc cannot run (cargo will then say why).
fn rustc_version(root: &Path) -> String {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    Command::new(rustc)
        .arg("-vV")
        .current_dir(root)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default()
}

/// A directory name for the toolchain that `rustc -vV` printed: `<release>-<commit, 9 hex>`,
/// e.g. `1.86.0-05f9846f8`; "unknown-toolchain" when the output has no release.
fn toolchain_key(version: &str) -> String {
    let field = |name: &str| {
        version
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .map(|v| v.trim().to_string())
    };
    let Some(release) = field("release:") else {
        return "unknown-toolchain".into();
    };
    let commit: String = field("commit-hash:")
        .unwrap_or_default()
        .chars()
        .take(9)
        .collect();
    let key = if commit.is_empty() || commit == "unknown" {
        release
    } else {
        format!("{release}-{commit}")
    };
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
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
fn fnv1a(bytes: &[u8]) -> u64 {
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
    fn the_toolchain_key_is_release_and_commit() {
        let out = "rustc 1.86.0 (05f9846f8 2025-03-31)\nbinary: rustc\n\
                   commit-hash: 05f9846f893b09a1be1fc8560e33fc3c815cfecb\n\
                   commit-date: 2025-03-31\nhost: x86_64-unknown-linux-gnu\nrelease: 1.86.0\n";
        assert_eq!(toolchain_key(out), "1.86.0-05f9846f8");
        let nightly = "release: 1.90.0-nightly\ncommit-hash: unknown\n";
        assert_eq!(toolchain_key(nightly), "1.90.0-nightly");
        assert_eq!(toolchain_key(""), "unknown-toolchain");
        assert_eq!(toolchain_key("release: 1/2\n"), "1_2");
    }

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
    fn the_prepared_marker_is_per_profile() {
        let dir = tempfile::tempdir().expect("temp dir");
        assert!(!is_prepared(dir.path(), false));
        mark_prepared(dir.path(), false);
        assert!(is_prepared(dir.path(), false));
        assert!(!is_prepared(dir.path(), true));
    }
}
