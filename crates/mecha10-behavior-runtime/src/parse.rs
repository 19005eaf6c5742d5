//! Reading a behavior file's shape into a [`BehaviorSpec`], reporting every mistake at once.
//!
//! Action configs are not looked at here (the registry owns them, see `build`); everything
//! else in the format is: node types, fields, children, policies, decorator parameters.

use mecha10_core::bounded::ranges;
use mecha10_jsonc::{suggest, Document, Error, JsonPath};
use serde_json::{Map, Value};

use crate::spec::{BehaviorSpec, NodeKind, NodeSpec, ParallelPolicy, NODE_TYPES};

/// Top-level fields of a behavior file.
pub(crate) const FILE_FIELDS: [&str; 4] = ["$schema", "name", "description", "root"];

/// Fields that every node may have.
pub(crate) const COMMON_FIELDS: [&str; 2] = ["type", "name"];

/// The fields a node of type `ty` may have besides [`COMMON_FIELDS`].
pub(crate) fn fields_of(ty: &str) -> &'static [&'static str] {
    match ty {
        "node" => &["node", "config"],
        "sequence" | "selector" => &["children"],
        "parallel" => &["policy", "children"],
        "inverter" | "force_success" | "force_failure" => &["child"],
        "repeat" => &["count", "child"],
        "retry" => &["max_attempts", "child"],
        "timeout" => &["timeout_secs", "child"],
        "cooldown" => &["cooldown_secs", "child"],
        "delay" => &["delay_secs", "child"],
        "subtree" => &["behavior"],
        _ => &[],
    }
}

/// The policies a `parallel` node may name as a string.
pub(crate) const POLICY_NAMES: [&str; 2] = ["require_all", "require_one"];

/// Describes a JSON value in words for "expected X, found Y".
pub(crate) fn describe(value: &Value) -> String {
    match value {
        Value::Null => "null".to_owned(),
        Value::Bool(b) => format!("a boolean {b}"),
        Value::Number(n) => format!("a number {n}"),
        Value::String(s) => format!("a string {}", Value::String(s.clone())),
        Value::Array(_) => "an array".to_owned(),
        Value::Object(_) => "an object".to_owned(),
    }
}

fn did_you_mean(found: Option<&str>) -> String {
    found.map_or_else(String::new, |s| format!("; did you mean `{s}`?"))
}

/// Parses the shape of a behavior file. `actions` are the registered action names, used
/// only to give a better hint when one is written as a node type.
///
/// Returns a spec whenever the root could be read, with broken children left out, so that
/// building it can report the mistakes in the rest; it is only valid if no error was pushed.
pub(crate) fn parse_file(
    doc: &Document,
    actions: &[&str],
    errors: &mut Vec<Error>,
) -> Option<ParsedFile> {
    let mut parser = Parser {
        doc,
        actions,
        errors,
        paths: Vec::new(),
    };
    let spec = parser.file()?;
    Some(ParsedFile {
        spec,
        paths: parser.paths,
    })
}

/// A parsed file: the spec, and the JSON path of each of its nodes in pre-order. Broken
/// nodes are left out of the spec, so a node's index among its siblings in the spec need
/// not be its index in the file.
#[derive(Debug)]
pub(crate) struct ParsedFile {
    pub(crate) spec: BehaviorSpec,
    pub(crate) paths: Vec<JsonPath>,
}

struct Parser<'a> {
    doc: &'a Document,
    actions: &'a [&'a str],
    errors: &'a mut Vec<Error>,
    paths: Vec<JsonPath>,
}

impl Parser<'_> {
    fn error(&mut self, path: &JsonPath, message: impl Into<String>, hint: Option<String>) {
        self.errors.push(Error::at(self.doc, path, message, hint));
    }

    fn error_at_key(&mut self, path: &JsonPath, message: impl Into<String>, hint: Option<String>) {
        self.errors
            .push(Error::at_key(self.doc, path, message, hint));
    }

    fn file(&mut self) -> Option<BehaviorSpec> {
        let top = JsonPath::root();
        let Some(obj) = self.doc.value().as_object() else {
            let found = describe(self.doc.value());
            self.error(
                &top,
                format!("expected a behavior object with a `root` node, found {found}"),
                None,
            );
            return None;
        };
        self.unknown_fields(obj, &top, &FILE_FIELDS, "a behavior file", None);
        let schema = self.opt_string(obj, &top, "$schema");
        let name = self.opt_string(obj, &top, "name");
        let description = self.opt_string(obj, &top, "description");
        let root = match obj.get("root") {
            Some(value) => self.node(&top.clone().key("root"), value),
            None => {
                let hint = Some(
                    r#"add "root": {"type": "node", "node": "idle"} or any other node"#.to_owned(),
                );
                self.error(
                    &top,
                    "missing field `root`: a behavior file needs a root node",
                    hint,
                );
                None
            }
        };
        // Broken top-level strings are reported and dropped, so the tree is still built
        // and its own mistakes found too.
        Some(BehaviorSpec {
            schema: schema.flatten(),
            name: name.flatten(),
            description: description.flatten(),
            root: root?,
        })
    }

    /// Reports fields of `obj` not in `known`. `what` names the object in messages.
    fn unknown_fields(
        &mut self,
        obj: &Map<String, Value>,
        path: &JsonPath,
        known: &[&str],
        what: &str,
        ty: Option<&str>,
    ) {
        for key in obj.keys() {
            if known.contains(&key.as_str()) {
                continue;
            }
            let suggestion = suggest(key, known.iter().copied());
            let hint = match (key.as_str(), ty) {
                ("children", Some(t)) if fields_of(t).contains(&"child") => Some(format!(
                    "`{t}` decorates one node: write it as \"child\": {{...}}"
                )),
                ("child", Some(t)) if fields_of(t).contains(&"children") => {
                    Some(format!("`{t}` takes a list: write \"children\": [{{...}}]"))
                }
                ("config", Some(t)) if t != "node" => Some(format!(
                    "only {{\"type\": \"node\"}} entries take a `config`; `{t}` has: {}",
                    known.join(", ")
                )),
                _ if suggestion.is_none() => {
                    Some(format!("the fields of {what} are: {}", known.join(", ")))
                }
                _ => None,
            };
            let message = format!(
                "unknown field `{key}` for {what}{}",
                did_you_mean(suggestion)
            );
            self.error_at_key(&path.clone().key(key.as_str()), message, hint);
        }
    }

    /// An optional string field: `Some(None)` when absent, `None` after an error.
    fn opt_string(
        &mut self,
        obj: &Map<String, Value>,
        path: &JsonPath,
        key: &str,
    ) -> Option<Option<String>> {
        match obj.get(key) {
            None => Some(None),
            Some(Value::String(s)) => Some(Some(s.clone())),
            Some(other) => {
                let found = describe(other);
                self.error(
                    &path.clone().key(key),
                    format!("expected a string, found {found}"),
                    None,
                );
                None
            }
        }
    }

    fn node(&mut self, path: &JsonPath, value: &Value) -> Option<NodeSpec> {
        let mark = self.paths.len();
        self.paths.push(path.clone());
        let node = self.node_at(path, value);
        if node.is_none() {
            self.paths.truncate(mark);
        }
        node
    }

    fn node_at(&mut self, path: &JsonPath, value: &Value) -> Option<NodeSpec> {
        let Some(obj) = value.as_object() else {
            let found = describe(value);
            let hint =
                Some(r#"a node is an object such as {"type": "node", "node": "idle"}"#.to_owned());
            self.error(path, format!("expected a node object, found {found}"), hint);
            return None;
        };
        let ty = match obj.get("type") {
            Some(Value::String(ty)) => ty.as_str(),
            Some(other) => {
                let found = describe(other);
                self.error(
                    &path.clone().key("type"),
                    format!("expected a node type string, found {found}"),
                    None,
                );
                return None;
            }
            None => {
                let hint = if obj.contains_key("node") {
                    r#"an action entry is {"type": "node", "node": "...", "config": {...}}: add "type": "node""#
                        .to_owned()
                } else {
                    format!("node types are: {}", NODE_TYPES.join(", "))
                };
                self.error(path, "missing field `type`", Some(hint));
                return None;
            }
        };
        if !NODE_TYPES.contains(&ty) {
            let type_path = path.clone().key("type");
            let hint = if self.actions.contains(&ty) {
                format!(
                    r#"`{ty}` is an action: write {{"type": "node", "node": "{ty}", "config": {{...}}}}"#
                )
            } else {
                format!("node types are: {}", NODE_TYPES.join(", "))
            };
            let message = format!(
                "unknown node type `{ty}`{}",
                did_you_mean(suggest(ty, NODE_TYPES))
            );
            self.error(&type_path, message, Some(hint));
            return None;
        }
        let mut known: Vec<&str> = COMMON_FIELDS.to_vec();
        known.extend_from_slice(fields_of(ty));
        self.unknown_fields(obj, path, &known, &format!("`{ty}`"), Some(ty));
        let name = self.opt_string(obj, path, "name");
        let kind = self.kind(ty, obj, path);
        Some(NodeSpec {
            kind: kind?,
            name: name?,
        })
    }

    fn kind(&mut self, ty: &str, obj: &Map<String, Value>, path: &JsonPath) -> Option<NodeKind> {
        let kind = match ty {
            "node" => {
                let node = match obj.get("node") {
                    Some(Value::String(s)) if !s.is_empty() => Some(s.clone()),
                    Some(other) => {
                        let found = describe(other);
                        self.error(
                            &path.clone().key("node"),
                            format!("expected an action name, found {found}"),
                            None,
                        );
                        None
                    }
                    None => {
                        let hint = Some(r#"name the action: "node": "move""#.to_owned());
                        self.error(
                            path,
                            "missing field `node`: which registered action to run",
                            hint,
                        );
                        None
                    }
                };
                let config = match obj.get("config") {
                    None => Some(None),
                    Some(v @ Value::Object(_)) => Some(Some(v.clone())),
                    Some(other) => {
                        let found = describe(other);
                        self.error(
                            &path.clone().key("config"),
                            format!("expected a config object, found {found}"),
                            None,
                        );
                        None
                    }
                };
                NodeKind::Node {
                    node: node?,
                    config: config?,
                }
            }
            "sequence" => NodeKind::Sequence {
                children: self.children(ty, obj, path)?,
            },
            "selector" => NodeKind::Selector {
                children: self.children(ty, obj, path)?,
            },
            "parallel" => {
                let children = self.children(ty, obj, path);
                let count = children.as_ref().map(Vec::len);
                let policy = self.policy(obj, path, count);
                NodeKind::Parallel {
                    policy: policy?,
                    children: children?,
                }
            }
            "inverter" => NodeKind::Inverter {
                child: self.child(ty, obj, path)?,
            },
            "force_success" => NodeKind::ForceSuccess {
                child: self.child(ty, obj, path)?,
            },
            "force_failure" => NodeKind::ForceFailure {
                child: self.child(ty, obj, path)?,
            },
            "repeat" => {
                let count = match obj.get("count") {
                    None => Some(None),
                    Some(_) => self.whole_number(obj, path, "count", ty).map(Some),
                };
                let child = self.child(ty, obj, path);
                NodeKind::Repeat {
                    count: count?,
                    child: child?,
                }
            }
            "retry" => {
                let max_attempts = self.whole_number(obj, path, "max_attempts", ty);
                let child = self.child(ty, obj, path);
                NodeKind::Retry {
                    max_attempts: max_attempts?,
                    child: child?,
                }
            }
            "timeout" => {
                let timeout_secs = self.seconds(obj, path, "timeout_secs", ty, false);
                let child = self.child(ty, obj, path);
                NodeKind::Timeout {
                    timeout_secs: timeout_secs?,
                    child: child?,
                }
            }
            "cooldown" => {
                let cooldown_secs = self.seconds(obj, path, "cooldown_secs", ty, true);
                let child = self.child(ty, obj, path);
                NodeKind::Cooldown {
                    cooldown_secs: cooldown_secs?,
                    child: child?,
                }
            }
            "delay" => {
                let delay_secs = self.seconds(obj, path, "delay_secs", ty, true);
                let child = self.child(ty, obj, path);
                NodeKind::Delay {
                    delay_secs: delay_secs?,
                    child: child?,
                }
            }
            "subtree" => match obj.get("behavior") {
                Some(Value::String(s)) if !s.trim().is_empty() => NodeKind::Subtree {
                    behavior: s.clone(),
                },
                Some(other) => {
                    let found = describe(other);
                    let message = format!("expected the name of a behavior file, found {found}");
                    self.error(&path.clone().key("behavior"), message, None);
                    return None;
                }
                None => {
                    let hint = Some(
                        r#"name the behavior to reuse: "behavior": "avoid_obstacles""#.to_owned(),
                    );
                    self.error(
                        path,
                        "missing field `behavior`: which behavior file to reuse",
                        hint,
                    );
                    return None;
                }
            },
            _ => return None,
        };
        Some(kind)
    }

    fn children(
        &mut self,
        ty: &str,
        obj: &Map<String, Value>,
        path: &JsonPath,
    ) -> Option<Vec<NodeSpec>> {
        let list_path = path.clone().key("children");
        let items = match obj.get("children") {
            Some(Value::Array(items)) => items,
            Some(other) => {
                let found = describe(other);
                self.error(
                    &list_path,
                    format!("expected a list of child nodes, found {found}"),
                    None,
                );
                return None;
            }
            None => {
                let hint = Some(r#"add "children": [{"type": "node", "node": "idle"}]"#.to_owned());
                self.error(
                    path,
                    format!("missing field `children`: a `{ty}` needs child nodes"),
                    hint,
                );
                return None;
            }
        };
        if items.is_empty() {
            let message = format!("empty `{ty}`: it needs at least one child");
            self.error(&list_path, message, None);
            return None;
        }
        // A broken child is reported and left out, so its siblings are still checked when
        // the tree is built.
        let children = items
            .iter()
            .enumerate()
            .filter_map(|(i, item)| self.node(&list_path.clone().index(i), item))
            .collect();
        Some(children)
    }

    fn child(
        &mut self,
        ty: &str,
        obj: &Map<String, Value>,
        path: &JsonPath,
    ) -> Option<Box<NodeSpec>> {
        match obj.get("child") {
            Some(value) => self.node(&path.clone().key("child"), value).map(Box::new),
            None if obj.contains_key("children") => None, // reported as an unknown field with a hint
            None => {
                let hint = Some(r#"add "child": {"type": "node", "node": "idle"}"#.to_owned());
                self.error(
                    path,
                    format!("missing field `child`: a `{ty}` decorates one node"),
                    hint,
                );
                None
            }
        }
    }

    fn policy(
        &mut self,
        obj: &Map<String, Value>,
        path: &JsonPath,
        children: Option<usize>,
    ) -> Option<ParallelPolicy> {
        let policy_path = path.clone().key("policy");
        let hint = || Some(r#"use "require_all", "require_one" or {"require_n": N}"#.to_owned());
        let policy = match obj.get("policy") {
            None => ParallelPolicy::RequireAll,
            Some(Value::String(s)) if s == "require_all" => ParallelPolicy::RequireAll,
            Some(Value::String(s)) if s == "require_one" => ParallelPolicy::RequireOne,
            Some(Value::String(s)) => {
                let guess = suggest(s, POLICY_NAMES.iter().copied().chain(["require_n"]));
                let message = format!("unknown parallel policy `{s}`{}", did_you_mean(guess));
                self.error(&policy_path, message, hint());
                return None;
            }
            Some(Value::Object(map)) if map.len() == 1 && map.contains_key("require_n") => {
                let n_path = policy_path.clone().key("require_n");
                let n = map
                    .get("require_n")
                    .and_then(Value::as_u64)
                    .filter(|n| *n >= 1);
                let Some(n) = n else {
                    let found = map.get("require_n").map(describe).unwrap_or_default();
                    self.error(
                        &n_path,
                        format!("expected a whole number of at least 1, found {found}"),
                        None,
                    );
                    return None;
                };
                let n = usize::try_from(n).unwrap_or(usize::MAX);
                if let Some(count) = children.filter(|count| n > *count) {
                    let message =
                        format!("`require_n` is {n} but the parallel has only {count} children");
                    let hint = Some(format!("use at most {count}, or add children"));
                    self.error(&n_path, message, hint);
                    return None;
                }
                ParallelPolicy::RequireN(n)
            }
            Some(other) => {
                let found = describe(other);
                self.error(
                    &policy_path,
                    format!("expected a parallel policy, found {found}"),
                    hint(),
                );
                return None;
            }
        };
        Some(policy)
    }

    fn whole_number(
        &mut self,
        obj: &Map<String, Value>,
        path: &JsonPath,
        key: &str,
        ty: &str,
    ) -> Option<u64> {
        match obj.get(key) {
            Some(v) => match v.as_u64() {
                Some(n) if n >= 1 => Some(n),
                _ => {
                    let found = describe(v);
                    let message = format!("expected a whole number of at least 1, found {found}");
                    self.error(&path.clone().key(key), message, None);
                    None
                }
            },
            None => {
                self.error(
                    path,
                    format!("missing field `{key}` of a `{ty}` node"),
                    None,
                );
                None
            }
        }
    }

    fn seconds(
        &mut self,
        obj: &Map<String, Value>,
        path: &JsonPath,
        key: &str,
        ty: &str,
        zero_ok: bool,
    ) -> Option<f64> {
        let Some(v) = obj.get(key) else {
            self.error(
                path,
                format!("missing field `{key}` of a `{ty}` node"),
                None,
            );
            return None;
        };
        let range = match zero_ok {
            true => &ranges::DURATION,
            false => &ranges::INTERVAL,
        };
        let checked = match v.as_f64() {
            Some(secs) => range.check(secs),
            None => Err(format!(
                "expected {}, found {}",
                range.expected(),
                describe(v)
            )),
        };
        match checked {
            Ok(secs) => Some(secs),
            Err(message) => {
                self.error(&path.clone().key(key), message, None);
                None
            }
        }
    }
}
