//! Which files of a shared build directory belong to which project, and removing them.
//!
//! Every project's node host is built in one build directory (see [`crate::build_cache`]), so
//! the framework compiles once. The price is that a deleted project's own compiled files (its
//! node host's binary, its node crates) stay there: deleting `<project>/target` frees nothing,
//! because cargo hard-links the binary it uplifts. cargo records no project paths we could
//! read back (workspace members' sources are written relative to a root it does not record),
//! so Mecha10 keeps the ownership itself:
//!
//! - after every node-host build, [`record_build`] reads cargo's JSON messages and writes
//!   `<build dir>/mecha10-projects/<hash of the root>.json`: the project's root and every file
//!   of its own packages' units (package ids under the root), relative to the build directory;
//! - it also writes `toolchain.json` there: the `rustc -vV` that built, and the `rustc` value
//!   cargo writes into each unit's fingerprint for it;
//! - [`clean_project`] removes one project's files; [`clean_cache`] removes those of projects
//!   that no longer exist, the units of other toolchains, and with an age, units not read for
//!   that long. A file that a live project's record also lists stays (projects laid out alike
//!   share their node crates' units: cargo hashes a path dependency by its relative path).
//!
//! What is not recorded: a `cargo build` the user runs by hand (the robot binary's, say). Its
//! files go only when an age (`--older-than`) reaches them.

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};

/// The directory of ownership records inside a build directory.
pub const OWNERS_DIR: &str = "mecha10-projects";
const TOOLCHAIN_FILE: &str = "toolchain.json";

/// One project's record: its root and its files, relative to the build directory.
#[derive(Debug, Default, Serialize, Deserialize)]
struct Record {
    root: PathBuf,
    files: BTreeSet<String>,
}

/// The toolchain that last built in a build directory.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct Toolchain {
    /// `rustc -vV`'s first line.
    version: String,
    /// The `rustc` value of the fingerprints that toolchain writes.
    fingerprint: u64,
}

/// Records the files of `root`'s own packages that a build wrote or used in `build`.
/// `messages` is cargo's stdout with `--message-format=json-render-diagnostics`; `started` is
/// when cargo started (incremental directories touched since then are the build's).
/// Errors are I/O errors writing the record: the build itself succeeded.
pub fn record_build(
    build: &Path,
    root: &Path,
    messages: &[u8],
    started: SystemTime,
) -> std::io::Result<()> {
    let root = root.canonicalize().unwrap_or_else(|_| root.to_path_buf());
    let build = build.canonicalize().unwrap_or_else(|_| build.to_path_buf());
    let own = own_units(&build, &root, messages, started);
    if own.files.is_empty() {
        return Ok(());
    }
    let dir = build.join(OWNERS_DIR);
    std::fs::create_dir_all(&dir)?;
    let path = dir.join(record_name(&root));
    let mut record: Record = read_json(&path).unwrap_or_default();
    record.root = root;
    record.files.extend(own.files);
    write_json(&path, &record)?;
    if let (Some(fingerprint), Some(version)) = (own.rustc, rustc_version()) {
        write_json(
            &dir.join(TOOLCHAIN_FILE),
            &Toolchain {
                version,
                fingerprint,
            },
        )?;
    }
    Ok(())
}

/// What one build showed of a project's own units.
struct OwnUnits {
    files: BTreeSet<String>,
    /// The `rustc` value in their fingerprints.
    rustc: Option<u64>,
}

fn own_units(build: &Path, root: &Path, messages: &[u8], started: SystemTime) -> OwnUnits {
    // Each profile directory, with the hashes of the units of ours found in it.
    let mut hashes: BTreeMap<PathBuf, HashSet<String>> = BTreeMap::new();
    let mut crates: BTreeSet<String> = BTreeSet::new();
    for line in messages.split(|b| *b == b'\n') {
        let Ok(message) = serde_json::from_slice::<serde_json::Value>(line) else {
            continue;
        };
        let Some(package) = message["package_id"].as_str() else {
            continue;
        };
        let package = package_path(package).map(|p| p.canonicalize().unwrap_or(p));
        if !package.is_some_and(|p| p.starts_with(root)) {
            continue;
        }
        match message["reason"].as_str() {
            Some("compiler-artifact") => {
                let name = message["target"]["name"].as_str().unwrap_or_default();
                let crate_name = name.replace('-', "_");
                for file in message["filenames"].as_array().into_iter().flatten() {
                    let Some(file) = file.as_str().map(Path::new) else {
                        continue;
                    };
                    let file = file.canonicalize().unwrap_or_else(|_| file.to_path_buf());
                    if let Some((profile, hash)) = unit_of(build, &file, &crate_name) {
                        hashes.entry(profile).or_default().insert(hash);
                    }
                }
                crates.insert(crate_name);
            }
            Some("build-script-executed") => {
                let out = message["out_dir"].as_str().map(Path::new);
                let dir = out.and_then(|o| o.parent()).map(|d| d.canonicalize());
                if let Some((profile, hash)) =
                    dir.and_then(|d| d.ok()).and_then(|d| hash_dir(build, &d))
                {
                    hashes.entry(profile).or_default().insert(hash);
                }
            }
            _ => {}
        }
    }
    let mut files = BTreeSet::new();
    let mut rustc = None;
    for (profile, hashes) in &hashes {
        for path in unit_files(profile, hashes) {
            let fingerprint =
                path.parent().and_then(Path::file_name) == Some(".fingerprint".as_ref());
            if fingerprint && rustc.is_none() {
                rustc = fingerprint_rustc(&path);
            }
            files.insert(relative(build, &path));
        }
    }
    // Incremental directories are named by rustc's own crate id, which cargo does not report:
    // the ones of the build's crates that it touched belong to it (cargo's lock on the build
    // directory keeps other builds out meanwhile).
    for profile in hashes.keys() {
        let dir = profile.join("incremental");
        for entry in entries(&dir) {
            let Some((name, _)) = entry.rsplit_once('-') else {
                continue;
            };
            let touched = std::fs::metadata(dir.join(&entry))
                .and_then(|m| m.modified())
                .is_ok_and(|t| t >= started);
            if touched && crates.contains(name) {
                files.insert(relative(build, &dir.join(&entry)));
            }
        }
    }
    OwnUnits { files, rustc }
}

/// The directory of a `path+file://` package id, e.g. `path+file:///p/nodes/a#0.1.0`.
fn package_path(id: &str) -> Option<PathBuf> {
    let rest = id.strip_prefix("path+file://")?;
    let path = rest.split('#').next()?;
    Some(PathBuf::from(percent_decode(path)))
}

/// `%XX` escapes in a file URL's path (cargo escapes spaces and the like).
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (bytes[i], bytes.get(i + 1), bytes.get(i + 2)) {
            (b'%', Some(&h), Some(&l)) if hex(h).is_some() && hex(l).is_some() => {
                out.push((hex(h).unwrap_or(0) * 16 + hex(l).unwrap_or(0)) as u8);
                i += 3;
            }
            (b, _, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The profile directory and unit hash of an artifact cargo reported: a file in
/// `<profile>/deps` named `[lib]<crate>-<hash>.<ext>`, a build script in
/// `<profile>/build/<pkg>-<hash>/`, or a binary uplifted elsewhere, which is a hard link of
/// `<profile>/deps/<crate>-<hash>`.
fn unit_of(build: &Path, file: &Path, crate_name: &str) -> Option<(PathBuf, String)> {
    let parent = file.parent()?;
    if parent.starts_with(build) {
        if parent.file_name()? == "deps" {
            let hash = unit_hash(file.file_name()?.to_str()?)?;
            return Some((parent.parent()?.to_path_buf(), hash.to_owned()));
        }
        return hash_dir(build, parent);
    }
    uplifted_unit(build, file, crate_name)
}

/// `<profile>/build/<pkg>-<hash>` → (profile, hash).
fn hash_dir(build: &Path, dir: &Path) -> Option<(PathBuf, String)> {
    if !dir.starts_with(build) || dir.parent()?.file_name()? != "build" {
        return None;
    }
    let hash = unit_hash(dir.file_name()?.to_str()?)?;
    Some((dir.parent()?.parent()?.to_path_buf(), hash.to_owned()))
}

#[cfg(unix)]
fn uplifted_unit(build: &Path, file: &Path, crate_name: &str) -> Option<(PathBuf, String)> {
    use std::os::unix::fs::MetadataExt;
    let meta = std::fs::metadata(file).ok()?;
    for profile in entries(build) {
        let deps = build.join(&profile).join("deps");
        for entry in entries(&deps) {
            let Some(hash) = entry
                .strip_prefix(crate_name)
                .and_then(|r| r.strip_prefix('-'))
            else {
                continue;
            };
            if hash.contains('.') {
                continue;
            }
            let same = std::fs::metadata(deps.join(&entry))
                .is_ok_and(|m| m.ino() == meta.ino() && m.dev() == meta.dev());
            if same {
                return Some((build.join(&profile), hash.to_owned()));
            }
        }
    }
    None
}

#[cfg(not(unix))]
fn uplifted_unit(_: &Path, _: &Path, _: &str) -> Option<(PathBuf, String)> {
    None
}

/// The unit hash in the name of a `deps`, `build` or `.fingerprint` entry:
/// `<name>-<hash>` or `<name>-<hash>.<ext>`.
fn unit_hash(entry: &str) -> Option<&str> {
    let stem = entry.split('.').next().unwrap_or(entry);
    stem.rsplit_once('-').map(|(_, hash)| hash)
}

/// The files and directories of `profile`'s units whose hash is one of `hashes`: in its
/// `deps`, `build` and `.fingerprint` directories.
fn unit_files(profile: &Path, hashes: &HashSet<String>) -> Vec<PathBuf> {
    ["deps", "build", ".fingerprint"]
        .iter()
        .flat_map(|sub| {
            let dir = profile.join(sub);
            entries(&dir)
                .into_iter()
                .filter(|e| unit_hash(e).is_some_and(|h| hashes.contains(h)))
                .map(move |e| dir.join(e))
        })
        .collect()
}

/// The `rustc` value of a unit's fingerprint (any of its `*.json` files).
fn fingerprint_rustc(dir: &Path) -> Option<u64> {
    entries(dir)
        .into_iter()
        .filter(|e| e.ends_with(".json"))
        .find_map(|e| {
            let v: serde_json::Value = read_json(&dir.join(e))?;
            v["rustc"].as_u64()
        })
}

/// `rustc -vV`'s first line, from `$RUSTC` or `rustc`.
fn rustc_version() -> Option<String> {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let out = std::process::Command::new(rustc).arg("-vV").output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    out.status
        .success()
        .then(|| text.lines().next().unwrap_or_default().to_owned())
}

/// What a clean removed.
#[derive(Debug, Default)]
pub struct Freed {
    /// Bytes freed, counting each hard-linked file once.
    pub bytes: u64,
    /// Entries (files or directories) removed.
    pub entries: usize,
}

impl Freed {
    fn add(&mut self, other: &Freed) {
        self.bytes += other.bytes;
        self.entries += other.entries;
    }
}

/// What [`clean_project`] removed.
#[derive(Debug, Default)]
pub struct ProjectClean {
    /// The project's target directory, when it was removed.
    pub target: Option<Freed>,
    /// The project's own files in the shared build directory.
    pub own: Freed,
}

/// Removes the project at `root`'s target directory `target` (unless the shared build
/// directory `build` lies inside it) and the files recorded as its own in `build`, with their
/// record. Files another live project's record also lists stay: cargo hashes a path
/// dependency's units by its path relative to the workspace, so projects laid out alike (every
/// project `init` makes) share their node crates' units. Holds cargo's lock on `build` while
/// it removes, so that a build using those units meanwhile is not broken.
pub fn clean_project(build: &Path, root: &Path, target: &Path) -> std::io::Result<ProjectClean> {
    let root = root.canonicalize().unwrap_or_else(|_| root.to_path_buf());
    let mut links = Links::default();
    let mut clean = ProjectClean::default();
    let holds_build = build.starts_with(target)
        || build
            .canonicalize()
            .ok()
            .zip(target.canonicalize().ok())
            .is_some_and(|(b, t)| b.starts_with(t));
    if target.is_dir() && !holds_build {
        let parent = target.parent().unwrap_or(target);
        clean.target = Some(remove_all(
            parent,
            [target.to_path_buf()].into_iter(),
            &mut links,
        ));
    }
    let path = build.join(OWNERS_DIR).join(record_name(&root));
    if let Some(record) = read_json::<Record>(&path) {
        let _locks = lock(&profiles(build))?;
        let claimed = live_claims(build, &root);
        clean.own = remove_all(
            build,
            record
                .files
                .iter()
                .filter(|f| !claimed.contains(*f))
                .map(|f| build.join(f)),
            &mut links,
        );
        std::fs::remove_file(&path)?;
    }
    Ok(clean)
}

/// The recorded projects of `build`: each record's file and contents.
fn records(build: &Path) -> Vec<(PathBuf, Record)> {
    let owners = build.join(OWNERS_DIR);
    entries(&owners)
        .into_iter()
        .filter(|e| e != TOOLCHAIN_FILE && e.ends_with(".json"))
        .filter_map(|e| {
            let path = owners.join(e);
            let record = read_json::<Record>(&path)?;
            Some((path, record))
        })
        .collect::<std::collections::BTreeMap<_, _>>()
        .into_iter()
        .collect()
}

/// Whether a recorded project still exists.
fn is_live(record: &Record) -> bool {
    record.root.join(crate::PROJECT_FILE).is_file()
}

/// The files that the records of live projects other than `except` list.
fn live_claims(build: &Path, except: &Path) -> HashSet<String> {
    records(build)
        .into_iter()
        .filter(|(_, r)| r.root != except && is_live(r))
        .flat_map(|(_, r)| r.files)
        .collect()
}

/// The profile directories of `build` (`debug`, `release`, ...), in order.
fn profiles(build: &Path) -> Vec<PathBuf> {
    let mut profiles: Vec<PathBuf> = entries(build)
        .into_iter()
        .map(|e| build.join(e))
        .filter(|p| p.join(".fingerprint").is_dir())
        .collect();
    profiles.sort();
    profiles
}

/// cargo's locks on each of `profiles`, taken in order.
fn lock(profiles: &[PathBuf]) -> std::io::Result<Vec<Lock>> {
    profiles
        .iter()
        .map(|p| Lock::exclusive(&p.join(".cargo-lock")))
        .collect()
}

/// What [`clean_cache`] did.
#[derive(Debug, Default)]
pub struct CacheSweep {
    /// Projects whose directory is gone, with what their files freed.
    pub deleted_projects: Vec<(PathBuf, Freed)>,
    /// Units built by a toolchain other than the current one; `None` when the current
    /// toolchain has not built here yet, so its units cannot be told apart.
    pub old_toolchains: Option<Freed>,
    /// Units not read for the age asked for.
    pub unused: Option<Freed>,
}

impl CacheSweep {
    /// Everything freed.
    pub fn total(&self) -> Freed {
        let mut all = Freed::default();
        let projects = self.deleted_projects.iter().map(|(_, f)| f);
        for f in projects
            .chain(self.old_toolchains.iter())
            .chain(self.unused.iter())
        {
            all.add(f);
        }
        all
    }
}

/// Sweeps `build`: the files of recorded projects that no longer exist (their root has no
/// `mecha10.json`), units whose fingerprint another toolchain wrote, and with `older_than`,
/// units whose fingerprint nobody read for that long (cargo reads it on every build; on a
/// file system mounted `noatime` that is the time it was written). Holds cargo's lock on
/// each profile directory while it works there, so no build runs meanwhile.
pub fn clean_cache(build: &Path, older_than: Option<Duration>) -> std::io::Result<CacheSweep> {
    let mut sweep = CacheSweep::default();
    let profiles = profiles(build);
    let _locks = lock(&profiles)?;
    let owners = build.join(OWNERS_DIR);
    let (live, deleted): (Vec<_>, Vec<_>) =
        records(build).into_iter().partition(|(_, r)| is_live(r));
    let claimed: HashSet<&String> = live.iter().flat_map(|(_, r)| &r.files).collect();
    for (path, record) in deleted {
        let freed = remove_all(
            build,
            record
                .files
                .iter()
                .filter(|f| !claimed.contains(f))
                .map(|f| build.join(f)),
            &mut Links::default(),
        );
        std::fs::remove_file(&path)?;
        sweep.deleted_projects.push((record.root, freed));
    }
    let current = read_json::<Toolchain>(&owners.join(TOOLCHAIN_FILE))
        .filter(|t| rustc_version().as_deref() == Some(t.version.as_str()));
    if let Some(current) = &current {
        let mut freed = Freed::default();
        for profile in &profiles {
            freed.add(&remove_units(build, profile, |dir| {
                fingerprint_rustc(dir).is_some_and(|r| r != current.fingerprint)
            }));
        }
        sweep.old_toolchains = Some(freed);
    }
    if let Some(age) = older_than {
        let cutoff = SystemTime::now()
            .checked_sub(age)
            .unwrap_or(SystemTime::UNIX_EPOCH);
        let mut freed = Freed::default();
        for profile in &profiles {
            freed.add(&remove_units(build, profile, |dir| {
                last_read(dir).is_some_and(|t| t < cutoff)
            }));
        }
        sweep.unused = Some(freed);
    }
    Ok(sweep)
}

/// Removes every unit of `profile` whose fingerprint directory `stale` picks: the
/// directory, and the unit's files in `deps` and `build`.
fn remove_units(build: &Path, profile: &Path, stale: impl Fn(&Path) -> bool) -> Freed {
    let fingerprints = profile.join(".fingerprint");
    let hashes: HashSet<String> = entries(&fingerprints)
        .into_iter()
        .filter(|e| stale(&fingerprints.join(e)))
        .filter_map(|e| unit_hash(&e).map(str::to_owned))
        .collect();
    if hashes.is_empty() {
        return Freed::default();
    }
    let doomed = unit_files(profile, &hashes);
    remove_all(build, doomed.into_iter(), &mut Links::default())
}

/// The newest access time of a fingerprint directory's files.
fn last_read(dir: &Path) -> Option<SystemTime> {
    entries(dir)
        .into_iter()
        .filter_map(|e| std::fs::metadata(dir.join(e)).ok()?.accessed().ok())
        .max()
}

/// Removes each path (files or whole directories) that lies inside `within`; returns what
/// that freed. A path already gone is skipped.
fn remove_all(within: &Path, paths: impl Iterator<Item = PathBuf>, links: &mut Links) -> Freed {
    let mut freed = Freed::default();
    for path in paths {
        // A record is a file anyone can edit: never follow it out of the directory.
        let inside = path
            .components()
            .all(|c| !matches!(c, std::path::Component::ParentDir))
            && path.starts_with(within)
            && path != within;
        if !inside {
            continue;
        }
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        let bytes = links.usage(&path, &meta);
        let removed = if meta.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        if removed.is_ok() {
            freed.bytes += bytes;
            freed.entries += 1;
        }
    }
    freed
}

/// The hard links met while measuring what a removal frees: a file's blocks are freed with
/// its last name, so a file of several names counts once all of them have been met (cargo
/// hard-links the binaries it uplifts from the build directory into the target directory).
#[derive(Default)]
struct Links(std::collections::HashMap<(u64, u64), u64>);

impl Links {
    /// Bytes that removing `path` (a file, or a directory tree) frees.
    fn usage(&mut self, path: &Path, meta: &std::fs::Metadata) -> u64 {
        if meta.is_dir() {
            return entries(path)
                .into_iter()
                .filter_map(|e| {
                    let p = path.join(e);
                    let m = std::fs::symlink_metadata(&p).ok()?;
                    Some(self.usage(&p, &m))
                })
                .sum();
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            if meta.nlink() > 1 {
                let met = self.0.entry((meta.dev(), meta.ino())).or_insert(0);
                *met += 1;
                return if *met >= meta.nlink() { meta.len() } else { 0 };
            }
        }
        meta.len()
    }
}

/// The names in a directory; none when it cannot be read.
fn entries(dir: &Path) -> Vec<String> {
    let Ok(read) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    read.filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect()
}

fn relative(build: &Path, path: &Path) -> String {
    path.strip_prefix(build)
        .unwrap_or(path)
        .to_string_lossy()
        .into_owned()
}

/// The record's file name for a project root: the FNV-1a hash of its path.
fn record_name(root: &Path) -> String {
    format!(
        "{:016x}.json",
        crate::build_cache::fnv1a(root.as_os_str().as_encoded_bytes())
    )
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

/// Writes `value` to `path` through a temporary file, so a reader never sees half of it.
fn write_json<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let text = serde_json::to_vec_pretty(value).map_err(std::io::Error::other)?;
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}

/// cargo's lock on a profile directory (`.cargo-lock`, `flock`ed), held until dropped.
struct Lock(#[allow(dead_code)] std::fs::File);

impl Lock {
    fn exclusive(path: &Path) -> std::io::Result<Lock> {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)?;
        #[cfg(unix)]
        {
            use std::os::fd::AsRawFd;
            // SAFETY: flock on a descriptor this function owns; no memory is touched.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                eprintln!(
                    "mecha10: waiting for cargo's lock on {} (a build is running there)",
                    path.display()
                );
                // SAFETY: as above.
                if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) } != 0 {
                    return Err(std::io::Error::last_os_error());
                }
            }
        }
        Ok(Lock(file))
    }
}

/// A summary of sizes for people: `512 B`, `3.4 MiB`, `1.2 GiB`.
pub fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let mut value = bytes as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit < UNITS.len() - 1 {
        value /= 1024.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(path: &Path, text: &str) {
        std::fs::create_dir_all(path.parent().expect("a parent")).expect("mkdir");
        std::fs::write(path, text).expect("write");
    }

    /// A unit's files as cargo lays them out: `deps/lib<c>-<h>.{rlib,rmeta}`,
    /// `deps/<c>-<h>.d` and a fingerprint with `rustc`.
    fn lib_unit(profile: &Path, krate: &str, hash: &str, rustc: u64) {
        write(
            &profile.join(format!("deps/lib{krate}-{hash}.rlib")),
            "rlib",
        );
        write(
            &profile.join(format!("deps/lib{krate}-{hash}.rmeta")),
            "rmeta",
        );
        write(&profile.join(format!("deps/{krate}-{hash}.d")), "d");
        write(
            &profile.join(format!(".fingerprint/{krate}-{hash}/lib-{krate}.json")),
            &format!("{{\"rustc\":{rustc},\"features\":\"[]\"}}"),
        );
    }

    fn artifact(package: &Path, name: &str, files: &[PathBuf]) -> String {
        serde_json::json!({
            "reason": "compiler-artifact",
            "package_id": format!("path+file://{}#0.1.0", package.display()),
            "target": {"name": name},
            "filenames": files,
        })
        .to_string()
    }

    /// A build directory with: the project's node crate `hello` and its node host `host`
    /// (a binary hard-linked into the project's target, and a build script that ran), another
    /// project's `hello`, and the framework's `zenoh`.
    struct World {
        _dir: tempfile::TempDir,
        build: PathBuf,
        root: PathBuf,
        other: PathBuf,
        messages: String,
    }

    fn world() -> World {
        let dir = tempfile::tempdir().expect("temp dir");
        let base = dir.path().canonicalize().expect("canonical");
        let build = base.join("build");
        let debug = build.join("debug");
        let root = base.join("bot");
        let other = base.join("other");
        for project in [&root, &other] {
            write(&project.join(crate::PROJECT_FILE), "{}");
        }
        lib_unit(&debug, "hello", "aaaa", 7);
        lib_unit(&debug, "hello", "eeee", 7);
        lib_unit(&debug, "zenoh", "ffff", 7);
        write(&debug.join("deps/host-bbbb"), "a binary of 20 bytes");
        write(&debug.join("deps/host-bbbb.d"), "d");
        write(
            &debug.join(".fingerprint/host-bbbb/bin-host.json"),
            "{\"rustc\":7}",
        );
        write(&debug.join("build/host-cccc/build-script-build"), "script");
        write(&debug.join("build/host-dddd/out/generated.rs"), "out");
        write(
            &debug.join(".fingerprint/host-dddd/run.json"),
            "{\"rustc\":7}",
        );
        std::fs::create_dir_all(root.join("target/debug")).expect("mkdir");
        std::fs::hard_link(debug.join("deps/host-bbbb"), root.join("target/debug/host"))
            .expect("hard link");
        let host_dir = root.join(".mecha10/node-host");
        let messages = [
            artifact(
                &root.join("nodes/hello"),
                "hello",
                &[
                    debug.join("deps/libhello-aaaa.rlib"),
                    debug.join("deps/libhello-aaaa.rmeta"),
                ],
            ),
            artifact(
                &base.join("framework/zenoh"),
                "zenoh",
                &[debug.join("deps/libzenoh-ffff.rlib")],
            ),
            artifact(
                &host_dir,
                "build-script-build",
                &[debug.join("build/host-cccc/build-script-build")],
            ),
            serde_json::json!({
                "reason": "build-script-executed",
                "package_id": format!("path+file://{}#0.1.0", host_dir.display()),
                "out_dir": debug.join("build/host-dddd/out"),
            })
            .to_string(),
            artifact(&host_dir, "host", &[root.join("target/debug/host")]),
            "not json: cargo's stdout holds only JSON, but a stray line loses nothing".into(),
        ]
        .join("\n");
        World {
            _dir: dir,
            build,
            root,
            other,
            messages,
        }
    }

    impl World {
        /// Records the project's build (`messages`).
        fn record(&self) {
            record_build(
                &self.build,
                &self.root,
                self.messages.as_bytes(),
                SystemTime::UNIX_EPOCH,
            )
            .expect("record");
        }

        /// Records the other project's build of its `hello`, into the rlib `rlib`.
        fn record_other(&self, rlib: &str) {
            let hello = artifact(
                &self.other.join("nodes/hello"),
                "hello",
                &[self.build.join(rlib)],
            );
            record_build(
                &self.build,
                &self.other,
                hello.as_bytes(),
                SystemTime::UNIX_EPOCH,
            )
            .expect("record");
        }
    }

    fn exists(w: &World, relative: &str) -> bool {
        w.build.join(relative).exists()
    }

    #[test]
    fn a_build_records_exactly_the_projects_own_units() {
        let w = world();
        w.record();
        let record: Record =
            read_json(&w.build.join(OWNERS_DIR).join(record_name(&w.root))).expect("a record");
        assert_eq!(record.root, w.root);
        let files: Vec<&str> = record.files.iter().map(String::as_str).collect();
        assert_eq!(
            files,
            [
                "debug/.fingerprint/hello-aaaa",
                "debug/.fingerprint/host-bbbb",
                "debug/.fingerprint/host-dddd",
                "debug/build/host-cccc",
                "debug/build/host-dddd",
                "debug/deps/hello-aaaa.d",
                "debug/deps/host-bbbb",
                "debug/deps/host-bbbb.d",
                "debug/deps/libhello-aaaa.rlib",
                "debug/deps/libhello-aaaa.rmeta",
            ]
        );
    }

    #[test]
    fn cleaning_a_project_removes_its_files_and_target_and_nothing_else() {
        let w = world();
        w.record();
        let clean = clean_project(&w.build, &w.root, &w.root.join("target")).expect("clean");
        assert!(!w.root.join("target").exists());
        for gone in [
            "debug/deps/host-bbbb",
            "debug/deps/libhello-aaaa.rlib",
            "debug/build/host-dddd",
        ] {
            assert!(!exists(&w, gone), "{gone} is still there");
        }
        for kept in [
            "debug/deps/libhello-eeee.rlib",
            "debug/deps/libzenoh-ffff.rlib",
        ] {
            assert!(exists(&w, kept), "{kept} was removed");
        }
        // The binary's two names (target and build directory) count once, with the last one.
        assert_eq!(clean.target.as_ref().map(|f| f.bytes), Some(0));
        assert_eq!(clean.own.entries, 10);
        assert_eq!(clean.own.bytes, 20 + 4 + 5 + 1 + 1 + 27 + 11 + 11 + 6 + 3);
        assert!(!w.build.join(OWNERS_DIR).join(record_name(&w.root)).exists());
        // Cleaning again finds nothing.
        assert_eq!(
            clean_project(&w.build, &w.root, &w.root.join("target"))
                .expect("clean")
                .own
                .entries,
            0
        );
    }

    #[test]
    fn a_unit_two_projects_share_stays_until_neither_exists() {
        let w = world();
        w.record();
        // Laid out alike, the other project's `hello` has the same unit.
        w.record_other("debug/deps/libhello-aaaa.rlib");
        clean_project(&w.build, &w.root, &w.root.join("target")).expect("clean");
        assert!(!exists(&w, "debug/deps/host-bbbb"));
        assert!(exists(&w, "debug/deps/libhello-aaaa.rlib"));
        std::fs::remove_dir_all(&w.other).expect("delete the other project");
        let sweep = clean_cache(&w.build, None).expect("sweep");
        assert_eq!(sweep.deleted_projects.len(), 1);
        assert!(!exists(&w, "debug/deps/libhello-aaaa.rlib"));
    }

    #[test]
    fn the_cache_sweep_removes_deleted_projects_and_keeps_live_ones() {
        let w = world();
        w.record();
        w.record_other("debug/deps/libhello-eeee.rlib");
        std::fs::remove_dir_all(&w.root).expect("delete the project");
        let sweep = clean_cache(&w.build, None).expect("sweep");
        let roots: Vec<&Path> = sweep
            .deleted_projects
            .iter()
            .map(|(r, _)| r.as_path())
            .collect();
        assert_eq!(roots, [w.root.as_path()]);
        assert!(!exists(&w, "debug/deps/host-bbbb"));
        assert!(!exists(&w, "debug/deps/libhello-aaaa.rlib"));
        assert!(exists(&w, "debug/deps/libhello-eeee.rlib"));
        assert!(exists(&w, "debug/deps/libzenoh-ffff.rlib"));
        assert!(sweep.total().bytes > 0);
        // The live project's record stays, and a second sweep removes nothing.
        assert!(clean_cache(&w.build, None)
            .expect("sweep")
            .deleted_projects
            .is_empty());
    }

    #[test]
    fn the_cache_sweep_removes_other_toolchains_units_once_the_current_one_is_known() {
        let w = world();
        let debug = w.build.join("debug");
        lib_unit(&debug, "serde", "1111", 3);
        // Nothing has recorded the current toolchain yet: no unit is judged by its toolchain.
        let sweep = clean_cache(&w.build, None).expect("sweep");
        assert!(sweep.old_toolchains.is_none());
        assert!(exists(&w, "debug/deps/libserde-1111.rlib"));
        w.record();
        let toolchain: Toolchain =
            read_json(&w.build.join(OWNERS_DIR).join(TOOLCHAIN_FILE)).expect("the toolchain");
        assert_eq!(toolchain.fingerprint, 7);
        let sweep = clean_cache(&w.build, None).expect("sweep");
        assert_eq!(sweep.old_toolchains.map(|f| f.entries), Some(4));
        assert!(!exists(&w, "debug/deps/libserde-1111.rlib"));
        assert!(!exists(&w, "debug/.fingerprint/serde-1111"));
        assert!(exists(&w, "debug/deps/libzenoh-ffff.rlib"));
    }

    #[test]
    fn an_age_removes_units_nobody_read_since() {
        let w = world();
        let sweep = clean_cache(&w.build, Some(Duration::from_secs(3600))).expect("sweep");
        assert_eq!(sweep.unused.map(|f| f.entries), Some(0));
        let sweep = clean_cache(&w.build, Some(Duration::ZERO)).expect("sweep");
        assert!(sweep.unused.is_some_and(|f| f.entries > 0));
        assert!(!exists(&w, "debug/deps/libzenoh-ffff.rlib"));
    }

    #[test]
    fn a_record_cannot_point_out_of_the_build_directory() {
        let w = world();
        let outside = w.root.join("mecha10.json");
        let dir = w.build.join(OWNERS_DIR);
        std::fs::create_dir_all(&dir).expect("mkdir");
        let record = Record {
            root: w.build.join("gone"),
            files: [
                "../bot/mecha10.json".to_owned(),
                outside.display().to_string(),
            ]
            .into(),
        };
        write_json(&dir.join("forged.json"), &record).expect("write");
        clean_cache(&w.build, None).expect("sweep");
        assert!(outside.is_file());
    }

    #[test]
    fn package_ids_give_their_directory() {
        assert_eq!(
            package_path("path+file:///p/my%20bot/nodes/a#0.1.0"),
            Some(PathBuf::from("/p/my bot/nodes/a"))
        );
        assert_eq!(
            package_path("path+file:///p/x#my-node@0.2.0"),
            Some(PathBuf::from("/p/x"))
        );
        assert_eq!(
            package_path("registry+https://github.com/rust-lang/crates.io-index#serde@1.0.0"),
            None
        );
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(3 * 1024 * 1024 + 400 * 1024), "3.4 MiB");
    }
}
