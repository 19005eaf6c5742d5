//! The static pub/sub graph of a project's modes, and what looks wrong in it.
//!
//! Pure data: [`Topology`] is filled from the project by `super::load`, and drawn by
//! `super::render`. Nodes and topics are the two kinds of vertex; an [`Endpoint`] is one
//! node's use of one topic.

use std::collections::BTreeMap;

use mecha10_core::messages::topics;

/// Topics that take commands from outside the robot's nodes (a person at the teleop pane
/// or a joystick, a tool publishing a behavior command, a person typing to llm-command):
/// nobody in the graph publishing them is how they are meant to be, not a mistake.
pub(crate) const OUTSIDE_INPUTS: [&str; 4] = [
    topics::TELEOP_CMD,
    topics::TELEOP_ESTOP,
    topics::BEHAVIOR_CONTROL,
    topics::AI_COMMAND,
];

/// Which way a node uses a topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Direction {
    Publishes,
    Subscribes,
    /// A flat `topics` entry (`"command_in": "/ai/command"`) whose direction only the
    /// node's code knows.
    Unknown,
}

impl Direction {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            Direction::Publishes => "publishes",
            Direction::Subscribes => "subscribes",
            Direction::Unknown => "unknown",
        }
    }
}

/// Where an endpoint was read from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Via {
    /// The node's config file, `topics`.
    Config,
    /// The framework node's default topics (its file has no `topics`, or there is no file).
    Defaults,
    /// The behavior tree the node runs (`behavior_name` of a behavior executor).
    Behavior,
}

impl Via {
    pub(crate) fn as_str(&self) -> &'static str {
        match self {
            Via::Config => "config",
            Via::Defaults => "defaults",
            Via::Behavior => "behavior",
        }
    }
}

/// One node's use of one topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Endpoint {
    /// The topic path.
    pub(crate) topic: String,
    /// The semantic name (`output`), or the behavior's name for a tree's topics.
    pub(crate) name: String,
    pub(crate) direction: Direction,
    pub(crate) via: Via,
    /// One of the framework node's documented default topics, unchanged: its outputs are
    /// offered to whoever wants them, so nobody reading one is no mistake.
    pub(crate) default: bool,
}

/// Framework or custom.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NodeKind {
    Framework,
    Custom,
}

impl NodeKind {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            NodeKind::Framework => "framework",
            NodeKind::Custom => "custom",
        }
    }
}

/// Where a node's topic table came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum TopicsSource {
    /// The `topics` field of this config file.
    File(String),
    /// The framework node's defaults.
    Defaults,
    /// Nowhere: a custom node whose config (if any) has no `topics`.
    Missing {
        /// The config file that lacks it, if there is one.
        file: Option<String>,
    },
}

/// One node of the graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct GraphNode {
    /// As `mecha10.json` names it: `@mecha10/motor`, `my-node`.
    pub(crate) name: String,
    pub(crate) kind: NodeKind,
    /// The modes (of those drawn) it runs in.
    pub(crate) modes: Vec<String>,
    pub(crate) source: TopicsSource,
    /// The behavior tree it runs, for a behavior executor.
    pub(crate) behavior: Option<String>,
    pub(crate) endpoints: Vec<Endpoint>,
}

/// What a warning is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum WarningKind {
    /// A subscribed topic nobody publishes.
    NoPublisher,
    /// A published topic nobody reads.
    NoSubscriber,
    /// Two or more nodes publishing one command or odometry topic.
    RivalPublishers,
    /// A node config without `topics`.
    NoTopics,
}

impl WarningKind {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            WarningKind::NoPublisher => "no_publisher",
            WarningKind::NoSubscriber => "no_subscriber",
            WarningKind::RivalPublishers => "rival_publishers",
            WarningKind::NoTopics => "no_topics",
        }
    }
}

/// Something in a mode's graph that is probably a mistake.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Warning {
    pub(crate) kind: WarningKind,
    /// The modes it is seen in.
    pub(crate) modes: Vec<String>,
    pub(crate) topic: Option<String>,
    /// The nodes concerned, sorted.
    pub(crate) nodes: Vec<String>,
    pub(crate) message: String,
    pub(crate) hint: Option<String>,
}

/// The graph of some modes of a project, in one environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Topology {
    pub(crate) project: String,
    pub(crate) environment: String,
    /// Each mode drawn, with its nodes in the order the mode lists them.
    pub(crate) modes: Vec<(String, Vec<String>)>,
    /// Every node of those modes, once, in first-seen order.
    pub(crate) nodes: Vec<GraphNode>,
    pub(crate) warnings: Vec<Warning>,
}

/// Who uses one topic within one mode.
#[derive(Debug, Default)]
pub(crate) struct TopicUse<'a> {
    pub(crate) publishers: Vec<(&'a GraphNode, &'a Endpoint)>,
    pub(crate) subscribers: Vec<(&'a GraphNode, &'a Endpoint)>,
    pub(crate) unknown: Vec<(&'a GraphNode, &'a Endpoint)>,
}

impl TopicUse<'_> {
    /// The distinct nodes publishing, sorted.
    fn publishing_nodes(&self) -> Vec<String> {
        distinct(&self.publishers)
    }
}

fn distinct(uses: &[(&GraphNode, &Endpoint)]) -> Vec<String> {
    let mut names: Vec<String> = uses.iter().map(|(n, _)| n.name.clone()).collect();
    names.sort();
    names.dedup();
    names
}

/// A topic only one node may write: velocity commands (`…/cmd_vel`) and odometry
/// (`…/odom`). Two writers fight: the base jerks between commands, or the pose jumps.
pub(crate) fn single_writer(topic: &str) -> bool {
    matches!(topic.rsplit('/').next(), Some("cmd_vel" | "odom"))
}

impl Topology {
    /// A topology of `nodes` in `modes`, with its warnings.
    pub(crate) fn new(
        project: String,
        environment: String,
        modes: Vec<(String, Vec<String>)>,
        nodes: Vec<GraphNode>,
    ) -> Topology {
        let mut topology = Topology {
            project,
            environment,
            modes,
            nodes,
            warnings: Vec::new(),
        };
        topology.warnings = topology.find_warnings();
        topology
    }

    /// The node called `name`.
    pub(crate) fn node(&self, name: &str) -> Option<&GraphNode> {
        self.nodes.iter().find(|n| n.name == name)
    }

    /// The nodes of `mode`, in its order.
    pub(crate) fn mode_nodes<'a>(&'a self, nodes: &'a [String]) -> Vec<&'a GraphNode> {
        nodes.iter().filter_map(|n| self.node(n)).collect()
    }

    /// Every topic used by the nodes of one mode, with who uses it.
    pub(crate) fn topics_of<'a>(&'a self, nodes: &'a [String]) -> BTreeMap<&'a str, TopicUse<'a>> {
        let mut map: BTreeMap<&str, TopicUse<'_>> = BTreeMap::new();
        for node in self.mode_nodes(nodes) {
            for endpoint in &node.endpoints {
                let entry = map.entry(endpoint.topic.as_str()).or_default();
                let list = match endpoint.direction {
                    Direction::Publishes => &mut entry.publishers,
                    Direction::Subscribes => &mut entry.subscribers,
                    Direction::Unknown => &mut entry.unknown,
                };
                list.push((node, endpoint));
            }
        }
        map
    }

    fn find_warnings(&self) -> Vec<Warning> {
        let mut found: Vec<Warning> = Vec::new();
        for (mode, names) in &self.modes {
            for warning in self.mode_warnings(names) {
                match found.iter_mut().find(|w| same_warning(w, &warning)) {
                    Some(seen) => seen.modes.push(mode.clone()),
                    None => found.push(Warning {
                        modes: vec![mode.clone()],
                        ..warning
                    }),
                }
            }
        }
        found.sort_by(|a, b| (a.kind, &a.topic, &a.nodes).cmp(&(b.kind, &b.topic, &b.nodes)));
        found
    }

    /// The warnings of one mode (their `modes` left empty).
    fn mode_warnings(&self, names: &[String]) -> Vec<Warning> {
        let mut out = Vec::new();
        for (topic, used) in self.topics_of(names) {
            // A flat entry may go either way: it could be the missing end.
            let maybe = !used.unknown.is_empty();
            let warning = |kind, nodes, message, hint| Warning {
                kind,
                modes: Vec::new(),
                topic: Some(topic.to_string()),
                nodes,
                message,
                hint,
            };
            if used.publishers.is_empty() && !maybe && !OUTSIDE_INPUTS.contains(&topic) {
                let nodes = distinct(&used.subscribers);
                out.push(warning(
                    WarningKind::NoPublisher,
                    nodes.clone(),
                    format!(
                        "nobody publishes `{topic}`, which {} subscribe{} to",
                        nodes.join(", "),
                        if nodes.len() == 1 { "s" } else { "" }
                    ),
                    Some("add its publisher to the mode, or check the path in `topics`".into()),
                ));
            }
            let offered = used
                .publishers
                .iter()
                .all(|(_, e)| e.default && !topic.ends_with("cmd_vel"));
            if used.subscribers.is_empty() && !used.publishers.is_empty() && !maybe && !offered {
                let nodes = used.publishing_nodes();
                out.push(warning(
                    WarningKind::NoSubscriber,
                    nodes.clone(),
                    format!(
                        "nobody reads `{topic}`, which {} publish{}",
                        nodes.join(", "),
                        if nodes.len() == 1 { "es" } else { "" }
                    ),
                    Some("add its reader to the mode, or check the path in `topics`".into()),
                ));
            }
            let writers = used.publishing_nodes();
            if writers.len() > 1 && single_writer(topic) {
                out.push(warning(
                    WarningKind::RivalPublishers,
                    writers.clone(),
                    format!(
                        "{} nodes publish `{topic}`: {}",
                        writers.len(),
                        writers.join(", ")
                    ),
                    Some(
                        "only one node should drive or localise the base: run them in different modes, or give one another topic"
                            .into(),
                    ),
                ));
            }
        }
        for node in self.mode_nodes(names) {
            if let TopicsSource::Missing { file } = &node.source {
                let (message, hint) = match file {
                    Some(file) => (
                        format!("{file} has no `topics`: the graph cannot show what {} publishes and reads", node.name),
                        format!("add `\"topics\": {{ \"publishes\": [...], \"subscribes\": [...] }}` to both sections of {file}"),
                    ),
                    None => (
                        format!("{} has no config file, so no `topics`: the graph cannot show what it publishes and reads", node.name),
                        format!("write configs/nodes/@local/{}/config.json with `dev` and `production` sections, each with its `topics`", node.name),
                    ),
                };
                out.push(Warning {
                    kind: WarningKind::NoTopics,
                    modes: Vec::new(),
                    topic: None,
                    nodes: vec![node.name.clone()],
                    message,
                    hint: Some(hint),
                });
            }
        }
        out
    }
}

fn same_warning(a: &Warning, b: &Warning) -> bool {
    a.kind == b.kind && a.topic == b.topic && a.nodes == b.nodes && a.message == b.message
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn endpoint(topic: &str, name: &str, direction: Direction) -> Endpoint {
        Endpoint {
            topic: topic.into(),
            name: name.into(),
            direction,
            via: Via::Config,
            default: false,
        }
    }

    pub(crate) fn node(name: &str, endpoints: Vec<Endpoint>) -> GraphNode {
        GraphNode {
            name: name.into(),
            kind: NodeKind::Custom,
            modes: vec!["m".into()],
            source: TopicsSource::File(format!("configs/nodes/@local/{name}/config.json")),
            behavior: None,
            endpoints,
        }
    }

    pub(crate) fn topology(nodes: Vec<GraphNode>) -> Topology {
        let names = nodes.iter().map(|n| n.name.clone()).collect();
        Topology::new("p".into(), "dev".into(), vec![("m".into(), names)], nodes)
    }

    fn kinds(t: &Topology) -> Vec<(WarningKind, Option<&str>)> {
        t.warnings
            .iter()
            .map(|w| (w.kind, w.topic.as_deref()))
            .collect()
    }

    use Direction::*;

    #[test]
    fn a_connected_pair_has_no_warnings() {
        let t = topology(vec![
            node("speaker", vec![endpoint("/chatter", "output", Publishes)]),
            node("listener", vec![endpoint("/chatter", "input", Subscribes)]),
        ]);
        assert_eq!(kinds(&t), []);
        let used = t.topics_of(&t.modes[0].1);
        assert_eq!(used["/chatter"].publishers[0].0.name, "speaker");
        assert_eq!(used["/chatter"].subscribers[0].0.name, "listener");
    }

    #[test]
    fn a_subscription_nobody_publishes_and_a_publication_nobody_reads_warn() {
        let t = topology(vec![
            node("a", vec![endpoint("/in", "input", Subscribes)]),
            node("b", vec![endpoint("/out", "output", Publishes)]),
        ]);
        assert_eq!(
            kinds(&t),
            [
                (WarningKind::NoPublisher, Some("/in")),
                (WarningKind::NoSubscriber, Some("/out"))
            ]
        );
        assert_eq!(
            t.warnings[0].message,
            "nobody publishes `/in`, which a subscribes to"
        );
        assert_eq!(
            t.warnings[1].message,
            "nobody reads `/out`, which b publishes"
        );
        assert_eq!(t.warnings[0].modes, ["m"]);
    }

    #[test]
    fn outside_inputs_and_offered_defaults_do_not_warn_but_unread_commands_do() {
        let mut status = endpoint("/x/status", "status", Publishes);
        status.default = true;
        let mut cmd = endpoint("/motor/cmd_vel", "cmd_vel", Publishes);
        cmd.default = true;
        let t = topology(vec![node(
            "teleop",
            vec![endpoint(topics::TELEOP_CMD, "cmd", Subscribes), status, cmd],
        )]);
        assert_eq!(
            kinds(&t),
            [(WarningKind::NoSubscriber, Some("/motor/cmd_vel"))]
        );
    }

    #[test]
    fn two_odometry_publishers_warn_once_naming_both() {
        let t = topology(vec![
            node("motor", vec![endpoint("/odom", "odom", Publishes)]),
            node("bridge", vec![endpoint("/odom", "odom", Publishes)]),
            node("reader", vec![endpoint("/odom", "odom", Subscribes)]),
        ]);
        assert_eq!(kinds(&t), [(WarningKind::RivalPublishers, Some("/odom"))]);
        assert_eq!(t.warnings[0].nodes, ["bridge", "motor"]);
        assert_eq!(
            t.warnings[0].message,
            "2 nodes publish `/odom`: bridge, motor"
        );
    }

    #[test]
    fn two_publishers_of_a_plain_topic_are_fine() {
        let t = topology(vec![
            node("a", vec![endpoint("/log", "out", Publishes)]),
            node("b", vec![endpoint("/log", "out", Publishes)]),
            node("c", vec![endpoint("/log", "in", Subscribes)]),
        ]);
        assert_eq!(kinds(&t), []);
    }

    #[test]
    fn a_flat_entry_of_unknown_direction_silences_both_ends() {
        let t = topology(vec![
            node("ai", vec![endpoint("/ai/command", "command_in", Unknown)]),
            node("ui", vec![endpoint("/ai/command", "command", Publishes)]),
            node("x", vec![endpoint("/ai/response", "response_out", Unknown)]),
        ]);
        assert_eq!(kinds(&t), []);
    }

    #[test]
    fn a_node_without_topics_warns_and_the_same_warning_in_two_modes_is_one() {
        let mut bare = node("bare", vec![]);
        bare.source = TopicsSource::Missing { file: None };
        let t = Topology::new(
            "p".into(),
            "dev".into(),
            vec![
                ("one".into(), vec!["bare".into()]),
                ("two".into(), vec!["bare".into()]),
            ],
            vec![bare],
        );
        assert_eq!(kinds(&t), [(WarningKind::NoTopics, None)]);
        assert_eq!(t.warnings[0].modes, ["one", "two"]);
        assert!(t.warnings[0].message.contains("bare has no config file"));
    }

    #[test]
    fn warnings_are_per_mode_a_reader_in_another_mode_does_not_count() {
        let t = Topology::new(
            "p".into(),
            "dev".into(),
            vec![
                ("one".into(), vec!["a".into()]),
                ("two".into(), vec!["b".into()]),
            ],
            vec![
                node("a", vec![endpoint("/t", "out", Publishes)]),
                node("b", vec![endpoint("/t", "in", Subscribes)]),
            ],
        );
        assert_eq!(
            t.warnings
                .iter()
                .map(|w| (w.kind, w.modes.clone()))
                .collect::<Vec<_>>(),
            [
                (WarningKind::NoPublisher, vec!["two".to_string()]),
                (WarningKind::NoSubscriber, vec!["one".to_string()])
            ]
        );
    }

    #[test]
    fn single_writer_topics_are_velocity_commands_and_odometry() {
        assert!(single_writer("/motor/cmd_vel"));
        assert!(single_writer("/odom"));
        assert!(single_writer("/robot2/odom"));
        assert!(!single_writer("/odometer"));
        assert!(!single_writer("/motor/status"));
    }
}
