//! Drawing the dashboard: a header (mode, environment, router), the node table, the log pane,
//! the teleop pane when it has the keys, and a key line.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Cell, Paragraph, Row, Table};
use ratatui::Frame;

use super::state::Dashboard;

pub(crate) fn draw(frame: &mut Frame, d: &Dashboard) {
    let teleop_rows = if d.teleop { 5 } else { 0 };
    let table_rows = (d.nodes.len() as u16).saturating_add(3).min(14);
    let [header, table, teleop, logs, keys] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Length(table_rows),
        Constraint::Length(teleop_rows),
        Constraint::Min(3),
        Constraint::Length(1),
    ])
    .areas(frame.area());
    frame.render_widget(
        Paragraph::new(Line::from(vec![
            Span::styled("mecha10 dev", Style::new().add_modifier(Modifier::BOLD)),
            Span::raw(format!(
                "  mode {}  environment {}  router {}",
                d.mode,
                d.environment,
                d.router.as_deref().unwrap_or("starting")
            )),
        ])),
        header,
    );
    draw_table(frame, d, table);
    if d.teleop {
        draw_teleop(frame, d, teleop);
    }
    match &d.sim {
        Some(sim) => {
            let [left, right] =
                Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)])
                    .areas(logs);
            draw_logs(frame, d, left);
            super::sim::draw(frame, sim, right);
        }
        None => draw_logs(frame, d, logs),
    }
    frame.render_widget(Paragraph::new(d.note.as_str()), keys);
}

fn draw_table(frame: &mut Frame, d: &Dashboard, area: Rect) {
    let rows = d.nodes.iter().enumerate().map(|(i, (name, row))| {
        let style = if i == d.selected {
            Style::new().add_modifier(Modifier::REVERSED)
        } else {
            Style::new()
        };
        Row::new(vec![
            Cell::from(name.as_str()),
            Cell::from(row.state.as_str()),
            Cell::from(row.pid.map_or("-".to_owned(), |p| p.to_string())),
            Cell::from(row.restarts.to_string()),
            Cell::from(crate::traffic::show(d.rates.get(name).map(|r| r.received))),
            Cell::from(crate::traffic::show(d.rates.get(name).map(|r| r.published))),
            Cell::from(row.last_error.as_deref().unwrap_or("")),
        ])
        .style(style)
    });
    let table = Table::new(
        rows,
        [
            Constraint::Length(24),
            Constraint::Length(13),
            Constraint::Length(8),
            Constraint::Length(8),
            Constraint::Length(6),
            Constraint::Length(6),
            Constraint::Min(10),
        ],
    )
    .header(
        Row::new(vec![
            "NODE",
            "STATE",
            "PID",
            "RESTARTS",
            "IN/S",
            "OUT/S",
            "LAST ERROR",
        ])
        .style(Style::new().add_modifier(Modifier::BOLD)),
    )
    .block(
        Block::new()
            .borders(Borders::ALL)
            .title(" nodes (↑/↓ select, r restart) "),
    );
    frame.render_widget(table, area);
}

fn draw_teleop(frame: &mut Frame, d: &Dashboard, area: Rect) {
    let (linear, angular) = d.driving;
    let lines = vec![
        Line::from(format!(
            "driving: linear {linear:+.2} m/s  angular {angular:+.2} rad/s  on /teleop/cmd"
        )),
        Line::from(if d.estop {
            "E-STOP ENGAGED (e releases)".to_owned()
        } else {
            "e-stop released (e engages)".to_owned()
        }),
        Line::from("w/a/s/d or arrows drive, space stops, Esc leaves the pane"),
    ];
    frame.render_widget(
        Paragraph::new(lines).block(Block::new().borders(Borders::ALL).title(" teleop ")),
        area,
    );
}

fn draw_logs(frame: &mut Frame, d: &Dashboard, area: Rect) {
    let height = area.height.saturating_sub(2) as usize;
    let mut lines: Vec<Line> = d
        .visible_logs()
        .rev()
        .take(height)
        .map(|(node, line)| Line::from(format!("[{node}] {line}")))
        .collect();
    lines.reverse();
    let title = match (d.follow_selected, d.selected_node()) {
        (true, Some(node)) => format!(" log: {node} (f: all nodes) "),
        _ => " log: all nodes (f: selected node) ".to_owned(),
    };
    frame.render_widget(
        Paragraph::new(lines).block(Block::new().borders(Borders::ALL).title(title)),
        area,
    );
}
