//! Turning a [`BehaviorSpec`](crate::BehaviorSpec) into a [`BehaviorTree`]: actions built through the registry,
//! subtrees read and expanded, every mistake collected.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::Duration;

use mecha10_jsonc::{suggest, Document, Error, JsonPath};
use serde_json::Value;

use crate::actions::ConfigAt;
use crate::io::Io;
use crate::parse::{parse_file, ParsedFile};
use crate::registry::{Built, ConfigSource, Entry, NodeRegistry};
use crate::spec::{NodeKind, NodeSpec};
use crate::tree::{BehaviorTree, Node, Slot, SlotInfo};

/// Most nodes a tree may have once subtrees are expanded.
pub(crate) const MAX_NODES: usize = 100_000;
/// Most subtree files nested inside each other.
const MAX_SUBTREE_DEPTH: usize = 32;

type Parsed = Option<Rc<(Document, ParsedFile)>>;

/// The JSON paths of a file's nodes, handed out in the pre-order the builder visits them.
struct Paths<'a> {
    paths: &'a [JsonPath],
    next: usize,
}

impl Paths<'_> {
    fn next(&mut self) -> JsonPath {
        let path = self.paths.get(self.next).cloned().unwrap_or_default();
        self.next += 1;
        path
    }
}

pub(crate) struct Builder<'r> {
    registry: &'r NodeRegistry,
    actions: Vec<&'r str>,
    slots: Vec<Slot>,
    info: Vec<SlotInfo>,
    io: Io,
    errors: Vec<Error>,
    /// The subtree files being expanded, outermost first, for finding cycles.
    files: Vec<PathBuf>,
    /// Every file the tree is made of, in the order first read.
    sources: Vec<PathBuf>,
    /// Subtree files read so far; `None` for one with mistakes (reported once).
    parsed: HashMap<PathBuf, Parsed>,
    too_big: bool,
}

impl<'r> Builder<'r> {
    pub(crate) fn new(registry: &'r NodeRegistry) -> Self {
        Self {
            registry,
            actions: registry.names().collect(),
            slots: Vec::new(),
            info: Vec::new(),
            io: Io::default(),
            errors: Vec::new(),
            files: Vec::new(),
            sources: Vec::new(),
            parsed: HashMap::new(),
            too_big: false,
        }
    }

    pub(crate) fn actions(&self) -> &[&'r str] {
        &self.actions
    }

    /// Builds the tree of `spec`, read from `doc`; `file` is its path when it came from
    /// one, and `dir` is where its subtrees are looked up.
    pub(crate) fn build(
        mut self,
        doc: &Document,
        parsed: &ParsedFile,
        file: Option<&Path>,
        dir: &Path,
        fallback_name: &str,
    ) -> Result<BehaviorTree, Vec<Error>> {
        if let Some(file) = file {
            let canonical = file.canonicalize().unwrap_or_else(|_| file.to_owned());
            self.sources.push(canonical.clone());
            self.files.push(canonical);
        }
        let spec = &parsed.spec;
        let mut paths = Paths {
            paths: &parsed.paths,
            next: 0,
        };
        self.node(doc, &spec.root, &mut paths, None, 0, "", dir);
        if !self.errors.is_empty() {
            return Err(dedup(self.errors));
        }
        let name = spec
            .name
            .clone()
            .unwrap_or_else(|| fallback_name.to_owned());
        Ok(BehaviorTree::new(
            name,
            spec.description.clone(),
            self.slots,
            self.info,
            self.io,
            self.sources,
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn node(
        &mut self,
        doc: &Document,
        spec: &NodeSpec,
        paths: &mut Paths<'_>,
        parent: Option<u32>,
        depth: u16,
        prefix: &str,
        dir: &Path,
    ) {
        let path = paths.next();
        if self.slots.len() >= MAX_NODES {
            if !self.too_big {
                self.too_big = true;
                let message =
                    format!("the tree has more than {MAX_NODES} nodes once subtrees are expanded");
                self.errors.push(Error::at(doc, &path, message, None));
            }
            return;
        }
        let id = self.slots.len() as u32;
        let kind = spec.kind.type_name();
        let name = match (&spec.name, &spec.kind) {
            (Some(label), _) => label.clone(),
            (None, NodeKind::Node { node, .. }) => node.clone(),
            (None, NodeKind::Subtree { behavior }) => behavior.clone(),
            (None, _) => kind.to_owned(),
        };
        let path_text = format!("{prefix}{path}");
        self.slots.push(Slot {
            node: Node::Subtree,
            end: id + 1,
            status: None,
            latched: false,
            stamp: 0,
        });
        self.info.push(SlotInfo {
            parent,
            depth,
            path: path_text.clone(),
            kind,
            name,
            label: spec.label(),
        });
        let node = match &spec.kind {
            NodeKind::Node { node, config } => self.action(doc, &path, node, config.as_ref()),
            NodeKind::Subtree { behavior } => {
                self.subtree(doc, &path, behavior, id, depth, &path_text, dir);
                Some(Node::Subtree)
            }
            other => {
                for child in other.children() {
                    self.node(doc, child, paths, Some(id), depth + 1, prefix, dir);
                }
                Some(composite(other))
            }
        };
        let end = self.slots.len() as u32;
        let slot = &mut self.slots[id as usize];
        slot.end = end;
        if let Some(node) = node {
            slot.node = node;
        }
    }

    fn action(
        &mut self,
        doc: &Document,
        path: &JsonPath,
        name: &str,
        config: Option<&Value>,
    ) -> Option<Node> {
        let Some(entry) = self.registry.get(name) else {
            let guess = suggest(name, self.actions.iter().copied());
            let mut message = format!("unknown action `{name}`");
            if let Some(guess) = guess {
                message.push_str(&format!("; did you mean `{guess}`?"));
            }
            message.push_str(&format!(
                " (registered actions: {})",
                self.actions.join(", ")
            ));
            let hint = Some(
                "an action of your own is registered with NodeRegistry::register before loading; in a project, by `pub fn register_custom_behaviors(registry: &mut NodeRegistry)` at the root of one of its crates"
                    .to_owned(),
            );
            self.errors
                .push(Error::at(doc, &path.clone().key("node"), message, hint));
            return None;
        };
        match entry {
            Entry::Builtin(builtin) => {
                let at = ConfigAt {
                    doc,
                    node_path: path.clone(),
                    present: config.is_some(),
                };
                builtin
                    .build(&at, &mut self.io, &mut self.errors)
                    .map(Node::Action)
            }
            Entry::Custom(factory) => {
                let value = config
                    .cloned()
                    .unwrap_or_else(|| Value::Object(Default::default()));
                match factory(value) {
                    Ok(built) => Some(custom(built)),
                    Err(e) => {
                        let at = if config.is_some() {
                            path.clone().key("config")
                        } else {
                            path.clone()
                        };
                        let message = format!("action `{name}` rejected its config: {e:#}");
                        self.errors.push(Error::at(doc, &at, message, None));
                        None
                    }
                }
            }
            Entry::Typed(build) => {
                let source = ConfigSource {
                    doc,
                    node_path: path,
                    present: config.is_some(),
                    action: name,
                };
                build(&source)
                    .map(custom)
                    .map_err(|e| self.errors.push(e))
                    .ok()
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn subtree(
        &mut self,
        doc: &Document,
        path: &JsonPath,
        behavior: &str,
        id: u32,
        depth: u16,
        path_text: &str,
        dir: &Path,
    ) {
        let at = path.clone().key("behavior");
        let file_name = if behavior.ends_with(".json") {
            behavior.to_owned()
        } else {
            format!("{behavior}.json")
        };
        let file = dir.join(&file_name);
        if !file.is_file() {
            self.missing_subtree(doc, &at, behavior, &file, dir);
            return;
        }
        let canonical = file.canonicalize().unwrap_or_else(|_| file.clone());
        if let Some(start) = self.files.iter().position(|f| *f == canonical) {
            let chain: Vec<String> = self.files[start..]
                .iter()
                .chain(std::iter::once(&canonical))
                .map(|f| {
                    f.file_name().map_or_else(
                        || f.display().to_string(),
                        |n| n.to_string_lossy().into_owned(),
                    )
                })
                .collect();
            let message = format!("subtree cycle: {}", chain.join(" → "));
            let hint = Some("a behavior cannot contain itself; break the loop".to_owned());
            self.errors.push(Error::at(doc, &at, message, hint));
            return;
        }
        if self.files.len() >= MAX_SUBTREE_DEPTH {
            let message = format!("subtrees nested more than {MAX_SUBTREE_DEPTH} files deep");
            self.errors.push(Error::at(doc, &at, message, None));
            return;
        }
        let Some(parsed) = self.read(&canonical, &file) else {
            return;
        };
        let (sub_doc, sub_parsed) = &*parsed;
        let mut sub_paths = Paths {
            paths: &sub_parsed.paths,
            next: 0,
        };
        let sub_dir = file
            .parent()
            .map(Path::to_owned)
            .unwrap_or_else(|| dir.to_owned());
        self.files.push(canonical);
        let prefix = format!("{path_text}/");
        self.node(
            sub_doc,
            &sub_parsed.spec.root,
            &mut sub_paths,
            Some(id),
            depth + 1,
            &prefix,
            &sub_dir,
        );
        self.files.pop();
    }

    /// Reports that `behavior` (looked for at `file`) does not exist, with the behaviors
    /// that do exist in that directory and the closest of them.
    fn missing_subtree(
        &mut self,
        doc: &Document,
        at: &JsonPath,
        behavior: &str,
        file: &Path,
        dir: &Path,
    ) {
        let folder = file.parent().unwrap_or(dir);
        let stems = behavior_names(folder);
        // `behavior` may name a file in a subdirectory: compare its last part, and suggest
        // the whole name.
        let (prefix, wanted) = match behavior.rsplit_once('/') {
            Some((prefix, last)) => (format!("{prefix}/"), last),
            None => (String::new(), behavior),
        };
        let wanted = wanted.strip_suffix(".json").unwrap_or(wanted);
        let mut message = format!(
            "no behavior `{behavior}`: {} does not exist",
            file.display()
        );
        if let Some(guess) = suggest(wanted, stems.iter().map(String::as_str)) {
            message.push_str(&format!("; did you mean `{prefix}{guess}`?"));
        }
        const SHOWN: usize = 12;
        let hint = (!stems.is_empty()).then(|| {
            let more = stems.len().saturating_sub(SHOWN);
            let mut list = stems
                .iter()
                .take(SHOWN)
                .cloned()
                .collect::<Vec<_>>()
                .join(", ");
            if more > 0 {
                list.push_str(&format!(" and {more} more"));
            }
            format!("behaviors in {}: {list}", folder.display())
        });
        self.errors.push(Error::at(doc, at, message, hint));
    }

    /// Reads and parses a subtree file once; its mistakes are reported the first time.
    fn read(&mut self, canonical: &Path, file: &Path) -> Parsed {
        if let Some(parsed) = self.parsed.get(canonical) {
            return parsed.clone();
        }
        let parsed = match Document::read(file) {
            Ok(doc) => {
                let before = self.errors.len();
                let parsed = parse_file(&doc, &self.actions, &mut self.errors);
                match parsed {
                    Some(parsed) if self.errors.len() == before => Some(Rc::new((doc, parsed))),
                    _ => None,
                }
            }
            Err(e) => {
                self.errors.push(e);
                None
            }
        };
        self.sources.push(canonical.to_owned());
        self.parsed.insert(canonical.to_owned(), parsed.clone());
        parsed
    }
}

fn composite(kind: &NodeKind) -> Node {
    // The parser accepted only durations that convert; MAX keeps this total anyway.
    let secs = |s: f64| Duration::try_from_secs_f64(s).unwrap_or(Duration::MAX);
    match kind {
        NodeKind::Sequence { .. } => Node::Sequence { current: 0 },
        NodeKind::Selector { .. } => Node::Selector { running: 0 },
        NodeKind::Parallel { policy, .. } => Node::Parallel { policy: *policy },
        NodeKind::Inverter { .. } => Node::Inverter,
        NodeKind::ForceSuccess { .. } => Node::ForceSuccess,
        NodeKind::ForceFailure { .. } => Node::ForceFailure,
        NodeKind::Repeat { count, .. } => Node::Repeat {
            count: *count,
            done: 0,
        },
        NodeKind::Retry { max_attempts, .. } => Node::Retry {
            max_attempts: *max_attempts,
            failures: 0,
        },
        NodeKind::Timeout { timeout_secs, .. } => Node::Timeout {
            limit: secs(*timeout_secs),
            started: None,
        },
        NodeKind::Cooldown { cooldown_secs, .. } => Node::Cooldown {
            period: secs(*cooldown_secs),
            finished_at: None,
        },
        NodeKind::Delay { delay_secs, .. } => Node::Delay {
            wait: secs(*delay_secs),
            started: None,
        },
        NodeKind::Node { .. } | NodeKind::Subtree { .. } => Node::Subtree,
    }
}

/// The behavior names (`.json` files without the extension) in `dir`, sorted: the
/// [`behavior_entries`] that are files.
pub(crate) fn behavior_names(dir: &Path) -> Vec<String> {
    behavior_entries(dir)
        .into_iter()
        .filter(|name| dir.join(format!("{name}.json")).is_file())
        .collect()
}

/// Every entry of `dir` named `*.json`, whatever it is (a file, a directory, a dangling or
/// looping link), without the extension, sorted: what `behavior validate` must account for,
/// as the build that embeds the directory does.
pub(crate) fn behavior_entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|entry| {
            let path = entry.ok()?.path();
            (path.extension()? == "json").then(|| path.file_stem()?.to_str().map(str::to_owned))?
        })
        .collect();
    names.sort();
    names
}

/// Errors in order, each once (a subtree used twice would report its mistakes twice).
fn dedup(errors: Vec<Error>) -> Vec<Error> {
    let mut seen = std::collections::HashSet::new();
    errors
        .into_iter()
        .filter(|e| seen.insert(e.to_string()))
        .collect()
}

/// The tree node of what a custom action's factory built.
fn custom(built: Built) -> Node {
    match built {
        Built::Async(behavior) => Node::Custom(behavior),
        Built::Sync(action) => Node::Sync(action),
    }
}
