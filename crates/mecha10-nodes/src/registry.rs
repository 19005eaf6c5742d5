//! The table of framework nodes: what `@mecha10/<name>` can be.

use std::path::Path;

use mecha10_core::config::{decode_node_config, Environment, ResolvedConfig};
use mecha10_core::{Node, NodeEntry, NodeImpl, TopicsConfig};

use crate::framework::{FrameworkNodeImpl, MissingModel, PreflightError};

/// A framework node as the CLI and the supervisor see it.
#[derive(Debug, Clone, Copy)]
pub struct FrameworkNode {
    /// The name after `@mecha10/`.
    pub name: &'static str,
    /// One line for `mecha10 add --list` and `mecha10 nodes`.
    pub description: &'static str,
    /// How to run it.
    pub entry: fn() -> NodeEntry,
    /// The environment-aware config file `mecha10 add` writes (`{"dev": .., "production": ..}`).
    pub default_config: fn() -> serde_json::Value,
    /// Checks what the node will read when it starts, the way it will read it: its config
    /// (the file's section for the environment, or its defaults when `None`), and the files
    /// that config names (a behavior tree, the simulation). `mecha10 dev`, `run` and `build`
    /// call it with the project's root, so a mistake is reported before anything starts.
    pub check_config: fn(&Path, Environment, Option<&ResolvedConfig>) -> Result<(), PreflightError>,
    /// The topic table it runs on when its config has no `topics`; a `topics` field is laid
    /// over it ([`TopicsConfig::with_defaults`]), so a file names only what it changes.
    pub default_topics: fn() -> TopicsConfig,
    /// The model file its config (as for `check_config`) names when the project lacks it:
    /// such a node waits in no mode until the model is fetched (`mecha10 add`, and `build`'s
    /// note). `None` for a node that needs no model, a model that is there, and a config
    /// that does not decode (`check_config` reports that).
    pub missing_model: fn(&Path, Option<&ResolvedConfig>) -> Option<MissingModel>,
}

impl FrameworkNode {
    /// The row of the node type `N`: its name, description and default config file as `N`
    /// gives them, and its entry and checks.
    pub(crate) const fn of<N: FrameworkNodeImpl>() -> FrameworkNode {
        FrameworkNode {
            name: N::NAME,
            description: N::DESCRIPTION,
            entry: entry::<N>,
            default_config: N::config_file,
            check_config: check::<N>,
            default_topics: N::default_topics,
            missing_model: missing_model::<N>,
        }
    }

    /// `@mecha10/<name>`.
    pub fn qualified_name(&self) -> String {
        format!("@mecha10/{}", self.name)
    }
}

fn entry<N: NodeImpl + Node>() -> NodeEntry {
    NodeEntry::of::<N>()
}

fn check<N: FrameworkNodeImpl>(
    root: &Path,
    environment: Environment,
    config: Option<&ResolvedConfig>,
) -> Result<(), PreflightError> {
    let decoded: N::Config = decode_node_config(N::NAME, config)?;
    if let Some(config) = config {
        check_topic_names::<N>(config)?;
    }
    N::preflight(root, environment, &decoded).map_err(|e| {
        let value = config.map(ResolvedConfig::value).unwrap_or_default();
        mecha10_core::config::locate_field_error(N::NAME, config, &value, e).into()
    })
}

fn missing_model<N: FrameworkNodeImpl>(
    root: &Path,
    config: Option<&ResolvedConfig>,
) -> Option<MissingModel> {
    let decoded: N::Config = decode_node_config(N::NAME, config).ok()?;
    N::missing_model(root, &decoded)
}

/// A `topics` entry whose name is not one of the node's but is close to one the file leaves
/// out is a misspelling (`"ouput"` for `"output"`): the node would run on the default topic
/// of the name it meant and never read the entry. Other names are the node's to use (the
/// listener reads any `subscribes` entry, the executor a `cmd_vel` one).
fn check_topic_names<N: NodeImpl + Node>(
    config: &ResolvedConfig,
) -> Result<(), mecha10_jsonc::Error> {
    let path = config.section.clone().key("topics");
    let Some(written) = config.document.get(&path).filter(|v| !v.is_null()) else {
        return Ok(());
    };
    let given: TopicsConfig = config.document.deserialize_at(&path)?;
    let defaults = N::default_topics();
    let known = |name: &str| {
        defaults.publish_path(name).is_some() || defaults.subscribe_path(name).is_some()
    };
    let left_out: Vec<&str> = defaults
        .publishes
        .iter()
        .filter(|(name, _)| given.publish_path(name).is_none())
        .chain(
            defaults
                .subscribes
                .iter()
                .filter(|(name, _)| given.subscribe_path(name).is_none()),
        )
        .map(|(name, _)| name.as_str())
        .collect();
    for (name, at) in entry_names(written, &path) {
        if known(&name) {
            continue;
        }
        let Some(meant) = mecha10_jsonc::suggest(&name, left_out.iter().copied()) else {
            continue;
        };
        let default = defaults
            .publish_path(meant)
            .or_else(|| defaults.subscribe_path(meant))
            .map(|p| p.to_string())
            .unwrap_or_default();
        return Err(mecha10_jsonc::Error::at_key(
            &config.document,
            &at,
            format!(
                "`{}` has no topic named `{name}`; did you mean `{meant}`?",
                N::NAME
            ),
            Some(format!(
                "a name the file leaves out keeps its default topic (`{meant}`: {default})"
            )),
        ));
    }
    Ok(())
}

/// Every entry of a written `topics` value with the path of its key: `publishes` and
/// `subscribes` as lists of one-entry objects or as one object, and the flat entries.
fn entry_names(
    topics: &serde_json::Value,
    path: &mecha10_jsonc::JsonPath,
) -> Vec<(String, mecha10_jsonc::JsonPath)> {
    let mut out = Vec::new();
    let Some(members) = topics.as_object() else {
        return out;
    };
    let object = |out: &mut Vec<_>, value: &serde_json::Value, at: mecha10_jsonc::JsonPath| {
        for name in value.as_object().into_iter().flat_map(|o| o.keys()) {
            out.push((name.clone(), at.clone().key(name)));
        }
    };
    for (key, value) in members {
        let at = path.clone().key(key);
        match (key.as_str(), value) {
            ("publishes" | "subscribes", serde_json::Value::Array(list)) => {
                for (i, entry) in list.iter().enumerate() {
                    object(&mut out, entry, at.clone().index(i));
                }
            }
            ("publishes" | "subscribes", _) => object(&mut out, value, at),
            _ => out.push((key.clone(), at)),
        }
    }
    out
}

/// Every framework node, sorted by name.
pub fn framework_nodes() -> &'static [FrameworkNode] {
    use crate::{behavior_executor, camera, listener, llm_command, motor};
    use crate::{simulation_bridge, speaker, teleop, vision};
    static NODES: [FrameworkNode; 10] = [
        FrameworkNode::of::<behavior_executor::BehaviorExecutor>(),
        FrameworkNode::of::<camera::Camera>(),
        FrameworkNode::of::<vision::ImageClassifier>(),
        FrameworkNode::of::<listener::Listener>(),
        FrameworkNode::of::<llm_command::LlmCommand>(),
        FrameworkNode::of::<motor::Motor>(),
        FrameworkNode::of::<vision::ObjectDetector>(),
        FrameworkNode::of::<simulation_bridge::SimulationBridge>(),
        FrameworkNode::of::<speaker::Speaker>(),
        FrameworkNode::of::<teleop::Teleop>(),
    ];
    &NODES
}

/// The framework node called `name` (without `@mecha10/`).
pub fn framework_node(name: &str) -> Option<&'static FrameworkNode> {
    framework_nodes().iter().find(|n| n.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_sorted_and_names_match_the_node_types() {
        let names: Vec<_> = framework_nodes().iter().map(|n| n.name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        for node in framework_nodes() {
            assert_eq!((node.entry)().name, node.name);
            let config = (node.default_config)();
            assert!(config.get("dev").is_some() && config.get("production").is_some());
        }
    }

    fn dev_section(text: &str) -> ResolvedConfig {
        let document = mecha10_jsonc::Document::parse("config.json", text).unwrap();
        ResolvedConfig {
            file: "config.json".into(),
            document: std::sync::Arc::new(document),
            section: mecha10_jsonc::JsonPath::root().key("dev"),
            environment: Environment::Dev,
        }
    }

    #[test]
    fn a_topics_field_may_name_only_the_entries_it_changes() {
        for text in [
            // The spec's classifier file: no `status`.
            r#"{"dev": {"topics": {"publishes": [{"output": "/vision/classification"}], "subscribes": [{"input": "/camera/rgb"}]}}}"#,
            r#"{"dev": {"topics": {"subscribes": []}}}"#,
            r#"{"dev": {"topics": {"publishes": {"status": "/front/status"}}}}"#,
        ] {
            check_topic_names::<crate::vision::ImageClassifier>(&dev_section(text))
                .unwrap_or_else(|e| panic!("{text}: {e:#}"));
        }
        // Names the node does not know are its own business, unless they look like a typo.
        check_topic_names::<crate::listener::Listener>(&dev_section(
            r#"{"dev": {"topics": {"subscribes": [{"detections": "/vision/object/detections"}]}}}"#,
        ))
        .unwrap();
    }

    #[test]
    fn a_misspelt_topic_name_is_a_located_error_with_the_name_it_meant() {
        let cases = [
            (
                r#"{"dev": {"topics": {"publishes": [{"ouput": "/x"}]}}}"#,
                "config.json:1:36: dev.topics.publishes[0].ouput: `image-classifier` has no topic named `ouput`; did you mean `output`?",
            ),
            (
                r#"{"dev": {"topics": {"subscribes": {"inptu": "/x"}}}}"#,
                "config.json:1:36: dev.topics.subscribes.inptu: `image-classifier` has no topic named `inptu`; did you mean `input`?",
            ),
            (
                r#"{"dev": {"topics": {"stauts": "/x"}}}"#,
                "config.json:1:21: dev.topics.stauts: `image-classifier` has no topic named `stauts`; did you mean `status`?",
            ),
        ];
        for (text, expected) in cases {
            let err = check_topic_names::<crate::vision::ImageClassifier>(&dev_section(text))
                .unwrap_err();
            let err = format!("{err:#}");
            assert!(err.starts_with(expected), "{err}");
        }
    }
}
