//! A [`Topology`] as text: a table for people, JSON for programs, Graphviz and Mermaid for
//! pictures.
//!
//! The graphs are bipartite, as pub/sub is: nodes are boxes, topics are rounded, an arrow
//! goes from a publisher to its topic and from a topic to each subscriber; a flat `topics`
//! entry of unknown direction is a dashed line without arrowhead.

use std::fmt::Write as _;

use serde_json::{json, Value};

use super::graph::{
    Direction, Endpoint, GraphNode, TopicsSource, Topology, Warning, OUTSIDE_INPUTS,
};

/// The version of the JSON document's shape; it changes only when a field changes meaning
/// or goes away (new fields may be added).
pub(crate) const JSON_VERSION: u32 = 1;

/// `warning (mode, mode): message` and its hint, for the table and for stderr.
pub(crate) fn warning_line(w: &Warning) -> String {
    let mut line = format!("warning ({}): {}", w.modes.join(", "), w.message);
    if let Some(hint) = &w.hint {
        let _ = write!(line, "\n  = hint: {hint}");
    }
    line
}

/// Per mode: its nodes, then one row per topic with who publishes and who reads it; then
/// the warnings.
pub(crate) fn table(t: &Topology) -> String {
    let mut out = format!(
        "project `{}`, environment `{}`: {} mode(s), {} node(s)\n",
        t.project,
        t.environment,
        t.modes.len(),
        t.nodes.len()
    );
    for (mode, names) in &t.modes {
        let _ = writeln!(out, "\nmode `{mode}`: {}", names.join(", "));
        let used = t.topics_of(names);
        let any_unknown = used.values().any(|u| !u.unknown.is_empty());
        let mut rows = vec![{
            let mut header = vec!["TOPIC".to_string(), "PUBLISHED BY".into(), "READ BY".into()];
            if any_unknown {
                header.push("DIRECTION UNKNOWN".into());
            }
            header
        }];
        for (topic, u) in &used {
            let publishers = match (u.publishers.is_empty(), OUTSIDE_INPUTS.contains(topic)) {
                (true, true) => "(outside)".to_string(),
                _ => cell(&u.publishers),
            };
            let mut row = vec![topic.to_string(), publishers, cell(&u.subscribers)];
            if any_unknown {
                row.push(cell(&u.unknown));
            }
            rows.push(row);
        }
        if used.is_empty() {
            out.push_str("  (no topics)\n");
        } else {
            out.push_str(&columns(&rows));
        }
        for node in t.mode_nodes(names) {
            if let Some(note) = source_note(node) {
                let _ = writeln!(out, "  {}: {note}", node.name);
            }
        }
    }
    out.push('\n');
    if t.warnings.is_empty() {
        out.push_str("no warnings\n");
    }
    for w in &t.warnings {
        let _ = writeln!(out, "{}", warning_line(w));
    }
    out
}

/// What a reader of the table should know about where a node's topics came from.
fn source_note(node: &GraphNode) -> Option<String> {
    let behavior = node
        .behavior
        .as_ref()
        .map(|b| format!("runs behavior `{b}`"));
    let source = match &node.source {
        TopicsSource::File(_) => None,
        TopicsSource::Defaults => Some("default topics (its config has no `topics`)".to_string()),
        TopicsSource::Missing { .. } => Some("no `topics`: not in the graph".to_string()),
    };
    match (behavior, source) {
        (None, None) => None,
        (Some(a), None) | (None, Some(a)) => Some(a),
        (Some(a), Some(b)) => Some(format!("{a}; {b}")),
    }
}

/// `node (name), node (name)`, or `-` for nobody.
fn cell(uses: &[(&GraphNode, &Endpoint)]) -> String {
    if uses.is_empty() {
        return "-".into();
    }
    uses.iter()
        .map(|(n, e)| format!("{} ({})", n.name, label(e)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The edge's label: its semantic name, or `behavior <name>` for a tree's topic.
fn label(e: &Endpoint) -> String {
    match e.via {
        super::graph::Via::Behavior => format!("behavior {}", e.name),
        _ => e.name.clone(),
    }
}

/// Rows as left-aligned columns two spaces apart, indented by two.
fn columns(rows: &[Vec<String>]) -> String {
    let count = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..count)
        .map(|i| {
            rows.iter()
                .filter_map(|r| r.get(i))
                .map(|c| c.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::from(" ");
        for (i, cell) in row.iter().enumerate() {
            let _ = write!(line, " {cell:<width$}", width = widths[i]);
            line.push(' ');
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// The document `--format json` prints; its fields are in docs/CLI_GUIDE.md.
pub(crate) fn json(t: &Topology) -> Value {
    let nodes: Vec<Value> = t
        .nodes
        .iter()
        .map(|n| {
            let topics_from = match &n.source {
                TopicsSource::File(file) => json!(file),
                TopicsSource::Defaults => json!("defaults"),
                TopicsSource::Missing { .. } => Value::Null,
            };
            json!({
                "name": n.name,
                "kind": n.kind.as_str(),
                "modes": n.modes,
                "topics_from": topics_from,
                "behavior": n.behavior,
            })
        })
        .collect();
    let edges: Vec<Value> = t
        .nodes
        .iter()
        .flat_map(|n| {
            n.endpoints.iter().map(move |e| {
                json!({
                    "node": n.name,
                    "topic": e.topic,
                    "direction": e.direction.as_str(),
                    "name": e.name,
                    "from": e.via.as_str(),
                })
            })
        })
        .collect();
    let warnings: Vec<Value> = t
        .warnings
        .iter()
        .map(|w| {
            json!({
                "kind": w.kind.as_str(),
                "modes": w.modes,
                "topic": w.topic,
                "nodes": w.nodes,
                "message": w.message,
                "hint": w.hint,
            })
        })
        .collect();
    let modes: Vec<Value> = t
        .modes
        .iter()
        .map(|(name, nodes)| json!({ "name": name, "nodes": nodes }))
        .collect();
    json!({
        "version": JSON_VERSION,
        "project": t.project,
        "environment": t.environment,
        "modes": modes,
        "nodes": nodes,
        "edges": edges,
        "warnings": warnings,
    })
}

/// Every topic the graph's nodes use, sorted, each once.
fn all_topics(t: &Topology) -> Vec<&str> {
    let mut topics: Vec<&str> = t
        .nodes
        .iter()
        .flat_map(|n| n.endpoints.iter().map(|e| e.topic.as_str()))
        .collect();
    topics.sort_unstable();
    topics.dedup();
    topics
}

/// A quoted Graphviz ID.
fn dot_id(text: &str) -> String {
    format!("\"{}\"", text.replace('\\', "\\\\").replace('"', "\\\""))
}

/// A node's label: its name, and its modes when more than one mode is drawn.
fn node_label(t: &Topology, n: &GraphNode, newline: &str) -> String {
    match t.modes.len() {
        1 => n.name.clone(),
        _ => format!("{}{newline}({})", n.name, n.modes.join(", ")),
    }
}

/// Graphviz: `mecha10 topology --format dot | dot -Tsvg > topology.svg`.
pub(crate) fn dot(t: &Topology) -> String {
    let mut out = String::from("digraph topology {\n  rankdir=LR;\n");
    for n in &t.nodes {
        let _ = writeln!(
            out,
            "  {} [shape=box, label={}];",
            dot_id(&n.name),
            dot_id(&node_label(t, n, "\n"))
        );
    }
    for topic in all_topics(t) {
        let _ = writeln!(out, "  {} [shape=ellipse];", dot_id(topic));
    }
    for n in &t.nodes {
        for e in &n.endpoints {
            let (from, to, style) = match e.direction {
                Direction::Publishes => (&n.name, &e.topic, ""),
                Direction::Subscribes => (&e.topic, &n.name, ""),
                Direction::Unknown => (&n.name, &e.topic, ", style=dashed, dir=none"),
            };
            let _ = writeln!(
                out,
                "  {} -> {} [label={}{style}];",
                dot_id(from),
                dot_id(to),
                dot_id(&label(e))
            );
        }
    }
    out.push_str("}\n");
    out
}

/// Mermaid text for a label in `["..."]` or `|"..."|`.
fn mermaid_text(text: &str) -> String {
    text.replace('"', "#quot;")
}

/// Mermaid: a `flowchart LR`, for Markdown that renders it (GitHub does).
pub(crate) fn mermaid(t: &Topology) -> String {
    let mut out = String::from("flowchart LR\n");
    let topics = all_topics(t);
    let topic_id = |topic: &str| topics.iter().position(|x| *x == topic).unwrap_or(0);
    for (i, n) in t.nodes.iter().enumerate() {
        let _ = writeln!(
            out,
            "  n{i}[\"{}\"]",
            mermaid_text(&node_label(t, n, "<br>"))
        );
    }
    for (i, topic) in topics.iter().enumerate() {
        let _ = writeln!(out, "  t{i}([\"{}\"])", mermaid_text(topic));
    }
    for (i, n) in t.nodes.iter().enumerate() {
        for e in &n.endpoints {
            let j = topic_id(&e.topic);
            let text = mermaid_text(&label(e));
            let _ = match e.direction {
                Direction::Publishes => writeln!(out, "  n{i} -->|\"{text}\"| t{j}"),
                Direction::Subscribes => writeln!(out, "  t{j} -->|\"{text}\"| n{i}"),
                Direction::Unknown => writeln!(out, "  n{i} -.-|\"{text}\"| t{j}"),
            };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::graph::tests::{endpoint, node, topology};
    use super::super::graph::Direction::*;
    use super::*;

    fn pair() -> Topology {
        topology(vec![
            node("speaker", vec![endpoint("/chatter", "output", Publishes)]),
            node("listener", vec![endpoint("/chatter", "input", Subscribes)]),
        ])
    }

    #[test]
    fn the_table_shows_who_publishes_and_reads_each_topic() {
        let text = table(&pair());
        assert_eq!(
            text,
            "project `p`, environment `dev`: 1 mode(s), 2 node(s)\n\
             \n\
             mode `m`: speaker, listener\n  \
             TOPIC     PUBLISHED BY      READ BY\n  \
             /chatter  speaker (output)  listener (input)\n\
             \n\
             no warnings\n"
        );
    }

    #[test]
    fn the_table_ends_with_the_warnings_and_their_hints() {
        let t = topology(vec![node("a", vec![endpoint("/in", "input", Subscribes)])]);
        let text = table(&t);
        assert!(
            text.ends_with(
                "warning (m): nobody publishes `/in`, which a subscribes to\n  \
                 = hint: add its publisher to the mode, or check the path in `topics`\n"
            ),
            "{text}"
        );
    }

    #[test]
    fn json_has_nodes_edges_and_warnings() {
        let v = json(&pair());
        assert_eq!(v["version"], 1);
        assert_eq!(v["nodes"][0]["name"], "speaker");
        assert_eq!(
            v["edges"][0],
            serde_json::json!({"node": "speaker", "topic": "/chatter", "direction": "publishes", "name": "output", "from": "config"})
        );
        assert_eq!(v["edges"][1]["direction"], "subscribes");
        assert_eq!(v["warnings"], serde_json::json!([]));
        assert_eq!(
            v["modes"][0]["nodes"],
            serde_json::json!(["speaker", "listener"])
        );
    }

    #[test]
    fn dot_draws_publishers_into_topics_and_topics_into_subscribers() {
        assert_eq!(
            dot(&pair()),
            "digraph topology {\n  rankdir=LR;\n  \
             \"speaker\" [shape=box, label=\"speaker\"];\n  \
             \"listener\" [shape=box, label=\"listener\"];\n  \
             \"/chatter\" [shape=ellipse];\n  \
             \"speaker\" -> \"/chatter\" [label=\"output\"];\n  \
             \"/chatter\" -> \"listener\" [label=\"input\"];\n}\n"
        );
    }

    #[test]
    fn dot_escapes_quotes_and_draws_unknown_directions_dashed() {
        let t = topology(vec![node(
            "we\"ird",
            vec![endpoint("/ai/command", "command_in", Unknown)],
        )]);
        let text = dot(&t);
        assert!(text.contains("\"we\\\"ird\" [shape=box"), "{text}");
        assert!(
            text.contains(
                "\"we\\\"ird\" -> \"/ai/command\" [label=\"command_in\", style=dashed, dir=none];"
            ),
            "{text}"
        );
    }

    #[test]
    fn mermaid_is_a_flowchart_of_numbered_vertices() {
        assert_eq!(
            mermaid(&pair()),
            "flowchart LR\n  \
             n0[\"speaker\"]\n  \
             n1[\"listener\"]\n  \
             t0([\"/chatter\"])\n  \
             n0 -->|\"output\"| t0\n  \
             t0 -->|\"input\"| n1\n"
        );
    }
}
