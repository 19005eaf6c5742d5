//! What to run: a lifecycle mode resolved into nodes with their configs.

use mecha10_core::config::{resolve_node_config, Environment, NodeRef, NodeScope, ResolvedConfig};
use mecha10_jsonc::JsonPath;
use mecha10_nodes::{framework_node, framework_nodes, FrameworkNode, MissingModel};

use crate::error::{Error, Result};
use crate::project::Project;
use mecha10_project::CustomNode;

/// One node to run.
#[derive(Debug, Clone)]
pub struct NodePlan {
    /// The node as named in `mecha10.json`.
    pub node: NodeRef,
    /// Framework or custom, and what that means for starting it.
    pub kind: NodeKind,
    /// Its config for the active environment; `None` runs it on its defaults.
    pub config: Option<ResolvedConfig>,
}

impl NodePlan {
    /// The short name, used for log files and console prefixes (`speaker`).
    pub fn name(&self) -> &str {
        &self.node.name
    }
}

/// Where a node's code lives.
#[derive(Debug, Clone)]
pub enum NodeKind {
    /// Built into the `mecha10` binary.
    Framework(&'static FrameworkNode),
    /// A crate of the project, run by the project's node host.
    Custom(CustomNode),
}

/// A mode resolved into nodes.
#[derive(Debug, Clone)]
pub struct RunPlan {
    /// The mode's name.
    pub mode: String,
    /// The environment configs were resolved for.
    pub environment: Environment,
    /// The nodes to run, in the order the mode lists them.
    pub nodes: Vec<NodePlan>,
    /// Nodes of the mode that will not run, with why (disabled custom nodes).
    pub skipped: Vec<(String, String)>,
}

impl RunPlan {
    /// The custom nodes of the plan, which need building.
    pub fn custom_nodes(&self) -> Vec<&CustomNode> {
        self.nodes
            .iter()
            .filter_map(|n| match &n.kind {
                NodeKind::Custom(c) => Some(c),
                NodeKind::Framework(_) => None,
            })
            .collect()
    }
}

/// Resolves `mode` (the project's default when `None`) for `environment`, checking that every
/// node exists and that each framework node's config, in every environment, and the files it
/// names check out as the node itself will check them when it starts.
pub fn plan_mode(
    project: &Project,
    mode: Option<&str>,
    environment: Environment,
) -> Result<RunPlan> {
    let mode_name = match mode {
        Some(m) => m.to_string(),
        None => project
            .default_mode()
            .ok_or_else(|| Error::Plan {
                message: "no mode to run: `lifecycle.default_mode` is not set".into(),
                hint: Some("set `lifecycle.default_mode` in mecha10.json or pass --mode".into()),
            })?
            .to_string(),
    };
    let Some(mode) = project.config.lifecycle.modes.get(&mode_name) else {
        return Err(Error::Plan {
            message: format!("unknown mode `{mode_name}`"),
            hint: Some(project.modes_hint(&mode_name)),
        });
    };
    let mut errors = Vec::new();
    let plan = plan_nodes(project, mode_name, &mode.nodes, environment, &mut errors);
    match errors.into_iter().next() {
        Some(first) => Err(first),
        None => Ok(plan),
    }
}

/// The nodes of mode `mode_name` (listed as `listed`) planned for `environment`: each one
/// that checks out, and every mistake in `errors`, so that a check can name every broken
/// node and file at once.
fn plan_nodes(
    project: &Project,
    mode_name: String,
    listed: &[String],
    environment: Environment,
    errors: &mut Vec<Error>,
) -> RunPlan {
    let mut nodes: Vec<NodePlan> = Vec::new();
    let mut skipped = Vec::new();
    for (i, text) in listed.iter().enumerate() {
        let path = JsonPath::root()
            .key("lifecycle")
            .key("modes")
            .key(&mode_name)
            .key("nodes")
            .index(i);
        let at = |message: String, hint: Option<String>| -> Error {
            mecha10_jsonc::Error::at(&project.document, &path, message, hint).into()
        };
        let node = match NodeRef::parse(text) {
            Ok(node) => node,
            Err(why) => {
                errors.push(at(why, None));
                continue;
            }
        };
        if nodes.iter().any(|n| n.node == node) {
            errors.push(at(
                format!("`{text}` is listed twice in mode `{mode_name}`"),
                None,
            ));
            continue;
        }
        let kind = match node.scope {
            NodeScope::Framework => match framework_node(&node.name) {
                Some(f) => NodeKind::Framework(f),
                None => {
                    errors.push(at(
                        format!("unknown framework node `{text}`"),
                        Some(framework_hint(&node.name)),
                    ));
                    continue;
                }
            },
            NodeScope::Local => match project.custom_node(&node.name) {
                Some(c) if !c.enabled => {
                    skipped.push((text.clone(), "disabled in `nodes.custom`".to_string()));
                    continue;
                }
                Some(c) => NodeKind::Custom(c.clone()),
                None => {
                    errors.push(at(
                        format!("unknown node `{text}`"),
                        Some(custom_hint(project, &node.name)),
                    ));
                    continue;
                }
            },
        };
        let config = match resolve_node_config(&project.root, &node, environment) {
            Ok(config) => config,
            Err(e) => {
                errors.push(e.into());
                continue;
            }
        };
        if let NodeKind::Framework(f) = &kind {
            // Every environment, so that a mistake in `production` shows in `dev` too,
            // not first on the robot.
            let before = errors.len();
            for env in Environment::ALL {
                let checked = match env == environment {
                    true => check_node(project, f, &node, env, config.as_ref()),
                    false => resolve_node_config(&project.root, &node, env)
                        .map_err(Error::from)
                        .and_then(|other| check_node(project, f, &node, env, other.as_ref())),
                };
                if let Err(e) = checked {
                    errors.push(e);
                }
            }
            if errors.len() > before {
                continue;
            }
        }
        nodes.push(NodePlan { node, kind, config });
    }
    RunPlan {
        mode: mode_name,
        environment,
        nodes,
        skipped,
    }
}

/// The framework node's own checks ([`FrameworkNode::check_config`]) for one environment.
fn check_node(
    project: &Project,
    framework: &FrameworkNode,
    node: &NodeRef,
    environment: Environment,
    config: Option<&ResolvedConfig>,
) -> Result<()> {
    (framework.check_config)(&project.root, environment, config).map_err(|error| Error::NodeCheck {
        node: node.to_string(),
        environment,
        error,
    })
}

/// What [`check_project`] checked.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ProjectCheck {
    /// Modes planned, each in every environment.
    pub modes: usize,
    /// Framework nodes whose config and files were checked, in and out of modes.
    pub nodes: usize,
    /// Whether the simulation (`configs/simulation/config.json`, the model and environment it
    /// names, or the built-in ones) was checked.
    pub simulation: bool,
    /// Framework nodes in no mode whose model is not there yet (`@mecha10/image-classifier`
    /// and its file): not an error, since nothing runs them; said as a note.
    pub waiting: Vec<(String, MissingModel)>,
}

/// `3 mode(s) in 2 environments, 6 framework node(s) and the simulation check out`.
impl std::fmt::Display for ProjectCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} mode(s) in {} environments, {} framework node(s){} check out",
            self.modes,
            Environment::ALL.len(),
            self.nodes,
            if self.simulation {
                " and the simulation"
            } else {
                ""
            }
        )?;
        for (node, missing) in &self.waiting {
            let bare = node.strip_prefix("@mecha10/").unwrap_or(node);
            write!(
                f,
                "\n  = note: {node} is in no mode and waits for its model: {}: not found; {}; then `mecha10 add {bare} --mode MODE` runs it",
                missing.file.display(),
                missing.hint
            )?;
        }
        Ok(())
    }
}

/// Checks everything `mecha10 dev`, `run` and `sim run` read, in every environment: every
/// mode's plan; every framework node that has a config file, in a mode or not (a config
/// waiting for its mode is still read by `sim run` or by the next edit of `mecha10.json`);
/// and the simulation, always (built in when the project has no files for it). The same
/// checks the nodes run when they start: what passes here does not fail there on its config.
///
/// Fails with the first mistake; [`check_project_fully`] finds them all.
pub fn check_project(project: &Project) -> Result<ProjectCheck> {
    check_project_fully(project).map_err(|errors| {
        errors.into_iter().next().unwrap_or_else(|| Error::Plan {
            message: "the project does not check out".into(),
            hint: None,
        })
    })
}

/// What [`check_project`] checks, going on after a mistake: fails with every mistake found
/// (never an empty list), each once, in the order found, so that one run names every broken
/// file. A config file that several modes use, or that is wrong in a way both environments
/// meet, is reported once.
pub fn check_project_fully(project: &Project) -> std::result::Result<ProjectCheck, Vec<Error>> {
    let mut check = ProjectCheck::default();
    let mut errors = Vec::new();
    let mut checked = std::collections::BTreeSet::new();
    for (mode_name, mode) in &project.config.lifecycle.modes {
        for environment in Environment::ALL {
            let plan = plan_nodes(
                project,
                mode_name.clone(),
                &mode.nodes,
                environment,
                &mut errors,
            );
            checked.extend(plan.nodes.into_iter().map(|n| n.node));
        }
        check.modes += 1;
    }
    for framework in framework_nodes() {
        let node = NodeRef {
            scope: NodeScope::Framework,
            name: framework.name.to_string(),
        };
        // `sim run` reads the simulation whatever the modes say; without its files it is the
        // built-in rover in its arena, which must check out too.
        let simulated = framework.name == "simulation-bridge";
        let mut files = Vec::new();
        for environment in Environment::ALL {
            match resolve_node_config(&project.root, &node, environment) {
                Ok(file) => files.push((environment, file)),
                Err(e) => errors.push(e.into()),
            }
        }
        if checked.contains(&node) {
            check.nodes += 1;
            continue;
        }
        if files.len() < Environment::ALL.len()
            || !(simulated || files.iter().any(|(_, f)| f.is_some()))
        {
            continue;
        }
        // A model not fetched yet is no mistake in a node that no mode runs: `mecha10 add`
        // leaves such a node out of the modes until its model is there.
        let missing = files
            .iter()
            .find_map(|(_, file)| (framework.missing_model)(&project.root, file.as_ref()));
        if let Some(missing) = missing {
            check.waiting.push((node.to_string(), missing));
            continue;
        }
        for (environment, file) in &files {
            if let Err(e) = check_node(project, framework, &node, *environment, file.as_ref()) {
                errors.push(e);
            }
        }
        check.nodes += 1;
        check.simulation |= simulated;
    }
    check.simulation |= checked.iter().any(|n| n.name == "simulation-bridge");
    if errors.is_empty() {
        return Ok(check);
    }
    let mut seen = std::collections::HashSet::new();
    errors.retain(|e| seen.insert(e.to_string()));
    Err(errors)
}

fn framework_hint(name: &str) -> String {
    let names = framework_nodes().iter().map(|f| f.name);
    match mecha10_jsonc::suggest(name, names.clone()) {
        Some(close) => format!("did you mean `@mecha10/{close}`?"),
        None => format!(
            "framework nodes are: {}",
            names
                .map(|n| format!("@mecha10/{n}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn custom_hint(project: &Project, name: &str) -> String {
    let custom: Vec<&str> = project
        .config
        .nodes
        .custom
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    if let Some(close) = mecha10_jsonc::suggest(name, custom.iter().copied()) {
        return format!("did you mean `{close}`?");
    }
    if let Some(close) = mecha10_jsonc::suggest(name, framework_nodes().iter().map(|f| f.name)) {
        return format!("did you mean the framework node `@mecha10/{close}`?");
    }
    if framework_node(name).is_some() {
        return format!("framework nodes are written `@mecha10/{name}`");
    }
    "custom nodes must be listed in `nodes.custom` with their `path`".to_string()
}
