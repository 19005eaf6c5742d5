//! `mecha10 topology`: the static pub/sub graph of the project's modes, drawn from every
//! node config's `topics` and the behavior trees the executors run, with warnings about
//! what looks miswired.
//!
//! The graph is read the way the nodes will read their configs: the modes are planned with
//! [`mecha10_runtime::plan_mode`] (the checks of `mecha10 build` and `dev`), each node's
//! `topics` is decoded from its config file's section for the environment, and a framework
//! node without `topics` gets its defaults, as it does when it starts.

mod graph;
mod render;

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use mecha10_behavior_runtime::{
    register_builtin_actions, BehaviorLoader, NodeRegistry, CMD_VEL_NAME,
};
use mecha10_core::config::{Environment, ResolvedConfig};
use mecha10_core::TopicsConfig;
use mecha10_nodes::behavior_executor::BehaviorExecutorConfig;
use mecha10_nodes::FrameworkNode;
use mecha10_runtime::{plan_mode, NodeKind as PlanKind, NodePlan, Project};

pub(crate) use graph::Topology;
use graph::{Direction, Endpoint, GraphNode, NodeKind, TopicsSource, Via};
pub(crate) use render::warning_line;

/// `mecha10 topology`.
#[derive(Debug, Args)]
pub(crate) struct TopologyArgs {
    /// Draw only this lifecycle mode (default: every mode of `mecha10.json`).
    #[arg(long, short, value_name = "MODE")]
    pub(crate) mode: Option<String>,
    /// How to print it: `table` for people, `json` for programs (schema in
    /// docs/CLI_GUIDE.md), `dot` for Graphviz, `mermaid` for Markdown.
    #[arg(long, short, value_enum, default_value_t = Format::Table)]
    pub(crate) format: Format,
    /// The project directory (default: the nearest directory with a mecha10.json).
    #[arg(long, value_name = "DIR")]
    pub(crate) project: Option<PathBuf>,
}

/// `--format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Format {
    Table,
    Json,
    Dot,
    Mermaid,
}

pub(crate) fn run(args: TopologyArgs) -> anyhow::Result<()> {
    let project = crate::project::load_project(args.project)?;
    let environment = Environment::from_env()?;
    let topology = load(&project, args.mode.as_deref(), environment)?;
    match args.format {
        Format::Table => print!("{}", render::table(&topology)),
        Format::Json => println!(
            "{}",
            serde_json::to_string_pretty(&render::json(&topology))
                .context("cannot write the topology as JSON")?
        ),
        Format::Dot | Format::Mermaid => {
            // The picture stays well-formed on stdout; what looks wrong goes to stderr.
            match args.format {
                Format::Dot => print!("{}", render::dot(&topology)),
                _ => print!("{}", render::mermaid(&topology)),
            }
            for w in &topology.warnings {
                eprintln!("mecha10: {}", warning_line(w));
            }
        }
    }
    Ok(())
}

/// The exact topics some node of `mode` subscribes to (flat entries of unknown direction
/// too), for the supervisor: a first message on one waits until its subscriber is matched.
pub(crate) fn subscribed_topics(
    project: &Project,
    mode: &str,
    environment: Environment,
) -> anyhow::Result<Vec<String>> {
    let topology = load(project, Some(mode), environment)?;
    let mut topics: Vec<String> = topology
        .nodes
        .iter()
        .flat_map(|n| &n.endpoints)
        .filter(|e| e.direction != Direction::Publishes && !e.topic.contains('*'))
        .map(|e| e.topic.clone())
        .collect();
    topics.sort();
    topics.dedup();
    Ok(topics)
}

/// The graph of `mode` (every mode when `None`) in `environment`. Fails, with the located
/// error, where `mecha10 build` would, and on a `topics` field that does not decode.
pub(crate) fn load(
    project: &Project,
    mode: Option<&str>,
    environment: Environment,
) -> anyhow::Result<Topology> {
    let modes: Vec<String> = match mode {
        Some(m) => vec![m.to_string()],
        None => project.config.lifecycle.modes.keys().cloned().collect(),
    };
    let mut drawn = Vec::new();
    let mut nodes: Vec<GraphNode> = Vec::new();
    for mode in &modes {
        let plan = plan_mode(project, Some(mode), environment)?;
        let mut names = Vec::new();
        for node in &plan.nodes {
            let name = node.node.to_string();
            match nodes.iter_mut().find(|n| n.name == name) {
                Some(seen) => seen.modes.push(mode.clone()),
                None => {
                    let mut graph_node = graph_node(project, node)?;
                    graph_node.modes.push(mode.clone());
                    nodes.push(graph_node);
                }
            }
            names.push(name);
        }
        drawn.push((mode.clone(), names));
    }
    Ok(Topology::new(
        project.config.name.clone(),
        environment.as_str().to_string(),
        drawn,
        nodes,
    ))
}

/// The `topics` field of a config's section, decoded with errors pointing into the file;
/// `None` when the section has none.
fn topics_field(config: &ResolvedConfig) -> anyhow::Result<Option<TopicsConfig>> {
    let path = config.section.clone().key("topics");
    match config.document.get(&path) {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(_) => Ok(Some(config.document.deserialize_at(&path)?)),
    }
}

/// The topics a framework node runs on without a `topics` field.
fn framework_defaults(framework: &FrameworkNode) -> TopicsConfig {
    (framework.default_topics)()
}

fn graph_node(project: &Project, plan: &NodePlan) -> anyhow::Result<GraphNode> {
    let given = match &plan.config {
        Some(config) => topics_field(config)?,
        None => None,
    };
    let file = plan.config.as_ref().map(|c| c.file.display().to_string());
    let mut node = GraphNode {
        name: plan.node.to_string(),
        kind: NodeKind::Custom,
        modes: Vec::new(),
        source: TopicsSource::Missing { file: file.clone() },
        behavior: None,
        endpoints: Vec::new(),
    };
    match &plan.kind {
        PlanKind::Framework(framework) => {
            node.kind = NodeKind::Framework;
            let defaults = framework_defaults(framework);
            let (table, via) = match (given, file) {
                (Some(given), Some(file)) => {
                    node.source = TopicsSource::File(file);
                    // What the node runs on: the file's entries over its defaults.
                    (given.with_defaults(&defaults), Via::Config)
                }
                _ => {
                    node.source = TopicsSource::Defaults;
                    (defaults.clone(), Via::Defaults)
                }
            };
            node.endpoints = endpoints(&table, Some(&defaults), &via);
            if framework.name == "behavior-executor" {
                // A `cmd_vel` entry is where the tree's motion actions command, which the
                // tree's own endpoints show (none for a tree without one).
                node.endpoints.retain(|e| e.name != CMD_VEL_NAME);
                let (behavior, mut tree) = behavior_endpoints(project, plan.config.as_ref())?;
                node.behavior = Some(behavior);
                node.endpoints.append(&mut tree);
            }
        }
        PlanKind::Custom(_) => {
            if let (Some(given), Some(file)) = (given, file) {
                node.source = TopicsSource::File(file);
                node.endpoints = endpoints(&given, None, &Via::Config);
            }
        }
    }
    Ok(node)
}

/// The endpoints of a topic table. A flat entry's direction is the one its name has in the
/// framework node's `defaults`, else unknown.
fn endpoints(table: &TopicsConfig, defaults: Option<&TopicsConfig>, via: &Via) -> Vec<Endpoint> {
    let is_default = |list: fn(&TopicsConfig) -> &Vec<_>, name: &str, path: &str| {
        defaults.is_some_and(|d| {
            list(d)
                .iter()
                .any(|(n, p): &(String, mecha10_core::messaging::TopicPath)| {
                    n == name && p.as_str() == path
                })
        })
    };
    let mut out = Vec::new();
    let lists = [
        (Direction::Publishes, &table.publishes),
        (Direction::Subscribes, &table.subscribes),
        (Direction::Unknown, &table.named),
    ];
    for (listed, entries) in lists {
        for (name, path) in entries {
            let direction = match listed {
                Direction::Unknown => match defaults {
                    Some(d) if d.publishes.iter().any(|(n, _)| n == name) => Direction::Publishes,
                    Some(d) if d.subscribes.iter().any(|(n, _)| n == name) => Direction::Subscribes,
                    _ => Direction::Unknown,
                },
                known => known,
            };
            let default = match direction {
                Direction::Publishes => is_default(|t| &t.publishes, name, path.as_str()),
                Direction::Subscribes => is_default(|t| &t.subscribes, name, path.as_str()),
                Direction::Unknown => false,
            };
            out.push(Endpoint {
                topic: path.as_str().to_string(),
                name: name.clone(),
                direction,
                via: via.clone(),
                default,
            });
        }
    }
    out
}

/// The behavior an executor's config names, and the topics its tree's built-in actions
/// command (through the executor's `topics`, as it publishes them) and read, loaded as the
/// executor loads it.
fn behavior_endpoints(
    project: &Project,
    config: Option<&ResolvedConfig>,
) -> anyhow::Result<(String, Vec<Endpoint>)> {
    let config: BehaviorExecutorConfig =
        mecha10_core::config::decode_node_config("behavior-executor", config)?;
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let dir = project.root.join(&config.behaviors_dir);
    let tree = BehaviorLoader::new(registry)
        .behaviors_dir(dir)
        .load_tree_by_name(&config.behavior_name)
        .map_err(|e| match e.into_errors().into_iter().next() {
            Some(first) => anyhow::Error::from(first.relative_to(&project.root)),
            None => anyhow::anyhow!("behavior `{}` did not load", config.behavior_name),
        })?;
    let endpoint = |topic: &str, direction| Endpoint {
        topic: topic.to_string(),
        name: config.behavior_name.clone(),
        direction,
        via: Via::Behavior,
        default: false,
    };
    let mut out: Vec<Endpoint> = tree
        .commanded_topics_under(&config.topics)
        .iter()
        .map(|t| endpoint(t.as_str(), Direction::Publishes))
        .collect();
    out.extend(
        tree.sensed_topics()
            .into_iter()
            .map(|t| endpoint(t, Direction::Subscribes)),
    );
    Ok((config.behavior_name.clone(), out))
}
