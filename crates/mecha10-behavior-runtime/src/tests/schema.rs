//! `schemas/behavior-composition-v1.json` is kept in sync with the loader: it names exactly
//! the node types, fields and built-in config fields the loader knows, every example
//! behavior validates against it, and it rejects the malformed files it can express.
//!
//! The schema is checked with the small validator below, which implements the subset of
//! JSON Schema 2020-12 the file uses and fails on any keyword outside it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use mecha10_jsonc::{Document, ErrorKind};
use serde_json::{json, Value};

use crate::actions::BuiltinAction;
use crate::parse::{fields_of, COMMON_FIELDS, FILE_FIELDS, POLICY_NAMES};
use crate::spec::NODE_TYPES;
use crate::{register_builtin_actions, BehaviorLoader, NodeRegistry};

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn schema() -> Value {
    let path = manifest_dir().join("../../schemas/behavior-composition-v1.json");
    let text = std::fs::read_to_string(&path).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The `$defs` entry a node `"type"` is described by.
fn def_name(ty: &str) -> &str {
    if ty == "node" {
        "action"
    } else {
        ty
    }
}

fn keys(value: &Value) -> BTreeSet<String> {
    value
        .as_object()
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// The fields a built-in action's config accepts, as its serde struct reports them.
fn config_fields(action: BuiltinAction) -> BTreeSet<String> {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let text = json!({"root": {"type": "node", "node": action.name(), "config": {"__probe__": 1}}})
        .to_string();
    let error = BehaviorLoader::new(registry)
        .load_tree_from_str("probe.json", &text)
        .unwrap_err();
    let found = error.errors().iter().find_map(|e| match e.kind() {
        ErrorKind::UnknownField { expected, .. } => Some(expected.iter().cloned().collect()),
        _ => None,
    });
    found.unwrap_or_else(|| panic!("no unknown-field error for `{}`: {error}", action.name()))
}

#[test]
fn schema_names_every_node_type_and_its_fields() {
    let schema = schema();
    assert_eq!(keys(&schema["properties"]), set(&FILE_FIELDS));
    let one_of: BTreeSet<String> = schema["$defs"]["node"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r["$ref"]
                .as_str()
                .unwrap()
                .trim_start_matches("#/$defs/")
                .to_owned()
        })
        .collect();
    let expected: BTreeSet<String> = NODE_TYPES.iter().map(|t| def_name(t).to_owned()).collect();
    assert_eq!(one_of, expected);
    for ty in NODE_TYPES {
        let def = &schema["$defs"][def_name(ty)];
        let mut fields = COMMON_FIELDS.to_vec();
        fields.extend_from_slice(fields_of(ty));
        assert_eq!(keys(&def["properties"]), set(&fields), "fields of `{ty}`");
        assert_eq!(def["properties"]["type"]["const"], *ty);
        assert_eq!(def["additionalProperties"], false, "`{ty}`");
    }
    let policies = &schema["$defs"]["parallel"]["properties"]["policy"]["oneOf"][0]["enum"];
    assert_eq!(*policies, json!(POLICY_NAMES));
}

#[test]
fn schema_names_every_built_in_action_and_its_config_fields() {
    let schema = schema();
    let conditional: BTreeSet<String> = schema["$defs"]["action"]["allOf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            c["if"]["properties"]["node"]["const"]
                .as_str()
                .unwrap()
                .to_owned()
        })
        .collect();
    let builtins: BTreeSet<String> = BuiltinAction::ALL
        .iter()
        .map(|a| a.name().to_owned())
        .collect();
    assert_eq!(conditional, builtins);
    for action in BuiltinAction::ALL {
        let def = &schema["$defs"][format!("config_{}", action.name())];
        let fields = if action == BuiltinAction::Idle {
            BTreeSet::new()
        } else {
            config_fields(action)
        };
        assert_eq!(
            keys(&def["properties"]),
            fields,
            "config of `{}`",
            action.name()
        );
        // A config holding only the schema's required fields, with example values, loads.
        let mut config = serde_json::Map::new();
        for field in def["required"].as_array().unwrap() {
            let field = field.as_str().unwrap();
            config.insert(field.to_owned(), example_value(action, field));
        }
        let text =
            json!({"root": {"type": "node", "node": action.name(), "config": config}}).to_string();
        let mut registry = NodeRegistry::new();
        register_builtin_actions(&mut registry);
        if let Err(e) = BehaviorLoader::new(registry).load_tree_from_str("required.json", &text) {
            panic!(
                "the schema's required fields of `{}` are not enough: {e}",
                action.name()
            );
        }
    }
}

fn example_value(action: BuiltinAction, field: &str) -> Value {
    match (action, field) {
        (_, "topic") => json!("/sensors/obstacle"),
        (_, "field") => json!("distance"),
        (_, "operator") => json!("less_than"),
        _ => json!(1.0),
    }
}

fn json_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    files
}

fn read(path: &Path) -> Value {
    Document::read(path).unwrap().into_value()
}

#[test]
fn every_example_behavior_validates_against_the_schema() {
    let schema = schema();
    let mut dirs = vec![
        manifest_dir().join("tests/behaviors"),
        manifest_dir().join("tests/malformed/subtrees"),
    ];
    let examples = manifest_dir().join("../../examples/custom-behavior/behaviors");
    if examples.is_dir() {
        dirs.push(examples);
    }
    let mut checked = 0;
    for dir in dirs {
        for file in json_files(&dir) {
            if file.ends_with("cycle_a.json")
                || file.ends_with("cycle_b.json")
                || file.ends_with("broken.json")
            {
                continue;
            }
            let errors = Validator::new(&schema).errors(&read(&file));
            assert!(errors.is_empty(), "{}: {errors:?}", file.display());
            checked += 1;
        }
    }
    assert!(checked >= 5, "{checked}");
}

#[test]
fn the_schema_rejects_the_malformed_files_it_can_express() {
    // Not here: syntax errors (not JSON), subtree cycles and missing files (other files),
    // `require_n` beyond the children (not expressible), topic and field-path rules (the
    // validator skips `pattern`), and the corpus' subtree cases.
    let expressible = [
        "action_written_as_type",
        "bad_parallel_policy",
        "bad_sensor_operator",
        "child_not_an_object",
        "children_not_a_list",
        "config_not_an_object",
        "config_on_a_composite",
        "decorator_missing_child",
        "decorator_with_children",
        "delay_negative",
        "empty_sequence",
        "idle_with_config_field",
        "many_errors_at_once",
        "missing_children",
        "missing_node_field",
        "missing_required_config_field",
        "missing_root",
        "missing_type",
        "misspelt_children_field",
        "name_not_a_string",
        "negative_duration",
        "not_an_object",
        "parallel_policy_wrong_type",
        "repeat_fractional_count",
        "require_n_zero",
        "retry_missing_max_attempts",
        "root_not_an_object",
        "subtree_missing_behavior_field",
        "timeout_zero",
        "type_not_a_string",
        "unknown_config_field",
        "unknown_node_type",
        "unknown_top_level_field",
        "wander_missing_speeds",
        "wrong_type_in_config",
    ];
    let schema = schema();
    for case in expressible {
        let value = read(&manifest_dir().join(format!("tests/malformed/{case}.json")));
        assert!(
            !Validator::new(&schema).errors(&value).is_empty(),
            "the schema accepts {case}.json"
        );
    }
}

/// A validator for the subset of JSON Schema 2020-12 the behavior schema uses.
struct Validator<'s> {
    root: &'s Value,
}

const ANNOTATIONS: [&str; 6] = [
    "$schema",
    "$id",
    "title",
    "description",
    "default",
    "pattern",
];

impl<'s> Validator<'s> {
    fn new(root: &'s Value) -> Self {
        Self { root }
    }

    fn errors(&self, value: &Value) -> Vec<String> {
        let mut errors = Vec::new();
        self.check(self.root, value, "$", &mut errors);
        errors
    }

    fn resolve(&self, reference: &str) -> &'s Value {
        let name = reference
            .strip_prefix("#/$defs/")
            .unwrap_or_else(|| panic!("unsupported $ref {reference}"));
        &self.root["$defs"][name]
    }

    fn valid(&self, schema: &Value, value: &Value) -> bool {
        let mut errors = Vec::new();
        self.check(schema, value, "$", &mut errors);
        errors.is_empty()
    }

    fn check(&self, schema: &Value, value: &Value, at: &str, errors: &mut Vec<String>) {
        let Some(schema) = schema.as_object() else {
            panic!("schema at {at} is not an object");
        };
        if let Some(reference) = schema.get("$ref") {
            let target = self.resolve(reference.as_str().unwrap_or_default());
            self.check(target, value, at, errors);
        }
        self.check_rest(schema, value, at, errors);
    }

    fn check_rest(
        &self,
        schema: &serde_json::Map<String, Value>,
        value: &Value,
        at: &str,
        errors: &mut Vec<String>,
    ) {
        let mut fail = |why: String| errors.push(format!("{at}: {why}"));
        let mut nested: Vec<(String, &Value, &Value)> = Vec::new();
        for (keyword, arg) in schema {
            match keyword.as_str() {
                k if ANNOTATIONS.contains(&k) => {}
                "$defs" | "$ref" => {}
                "type" => {
                    let types: Vec<&str> = match arg {
                        Value::String(t) => vec![t.as_str()],
                        Value::Array(ts) => ts.iter().filter_map(Value::as_str).collect(),
                        _ => panic!("bad type keyword"),
                    };
                    if !types.iter().any(|t| is_type(value, t)) {
                        fail(format!("expected {types:?}"));
                    }
                }
                "const" => {
                    if value != arg {
                        fail(format!("expected {arg}"));
                    }
                }
                "enum" => {
                    if !arg.as_array().unwrap().contains(value) {
                        fail(format!("expected one of {arg}"));
                    }
                }
                "minimum" | "exclusiveMinimum" => {
                    if let (Some(x), Some(min)) = (value.as_f64(), arg.as_f64()) {
                        let ok = if keyword == "minimum" {
                            x >= min
                        } else {
                            x > min
                        };
                        if !ok {
                            fail(format!("{x} is below {keyword} {min}"));
                        }
                    }
                }
                "maximum" => {
                    if let (Some(x), Some(max)) = (value.as_f64(), arg.as_f64()) {
                        if x > max {
                            fail(format!("{x} is above maximum {max}"));
                        }
                    }
                }
                "minLength" => {
                    if let Some(s) = value.as_str() {
                        if (s.chars().count() as u64) < arg.as_u64().unwrap() {
                            fail("too short".into());
                        }
                    }
                }
                "minItems" => {
                    if let Some(items) = value.as_array() {
                        if (items.len() as u64) < arg.as_u64().unwrap() {
                            fail("too few items".into());
                        }
                    }
                }
                "items" => {
                    if let Some(items) = value.as_array() {
                        for (i, item) in items.iter().enumerate() {
                            nested.push((format!("{at}[{i}]"), arg, item));
                        }
                    }
                }
                "required" => {
                    if let Some(obj) = value.as_object() {
                        for name in arg.as_array().unwrap().iter().filter_map(Value::as_str) {
                            if !obj.contains_key(name) {
                                fail(format!("missing {name}"));
                            }
                        }
                    }
                }
                "properties" => {
                    if let Some(obj) = value.as_object() {
                        for (name, sub) in arg.as_object().unwrap() {
                            if let Some(v) = obj.get(name) {
                                nested.push((format!("{at}.{name}"), sub, v));
                            }
                        }
                    }
                }
                "additionalProperties" => {
                    assert_eq!(
                        *arg,
                        json!(false),
                        "only additionalProperties: false is supported"
                    );
                    if let Some(obj) = value.as_object() {
                        let known = schema.get("properties").map(keys).unwrap_or_default();
                        for name in obj.keys().filter(|k| !known.contains(*k)) {
                            fail(format!("unknown property {name}"));
                        }
                    }
                }
                "oneOf" => {
                    let matches = arg
                        .as_array()
                        .unwrap()
                        .iter()
                        .filter(|s| self.valid(s, value))
                        .count();
                    if matches != 1 {
                        fail(format!("matches {matches} of oneOf"));
                    }
                }
                "allOf" => {
                    for sub in arg.as_array().unwrap() {
                        nested.push((at.to_owned(), sub, value));
                    }
                }
                "if" => {
                    let then = schema.get("then").expect("`if` without `then`");
                    if self.valid(arg, value) {
                        nested.push((at.to_owned(), then, value));
                    }
                }
                "then" => {}
                other => panic!("the validator does not support `{other}`"),
            }
        }
        for (path, sub, v) in nested {
            self.check(sub, v, &path, errors);
        }
    }
}

fn is_type(value: &Value, ty: &str) -> bool {
    match ty {
        "object" => value.is_object(),
        "array" => value.is_array(),
        "string" => value.is_string(),
        "boolean" => value.is_boolean(),
        "null" => value.is_null(),
        "number" => value.is_number(),
        "integer" => value.as_i64().is_some() || value.as_u64().is_some(),
        other => panic!("unknown type {other}"),
    }
}
