//! Drawing the dashboard: a header (mode, environment, router), the node table, the log pane,
//! the teleop pane when it has the keys, and a key line.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Cell, Paragraph, Row, Table};
use ratatui::Frame;

use super::state::Dashboard;

pub(crate) fn draw(frame: &mut Frame, d: &Dashboard) {
    let teleop_rows = if d.teleop { 6 } else { 0 };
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
            Span::raw(match &d.web_url {
                Some(url) => format!("  web {url}"),
                None => String::new(),
            }),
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
            Cell::from(
                d.rates
                    .get(name)
                    .map_or("-".to_owned(), |r| r.blocked.to_string()),
            ),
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
            Constraint::Length(8),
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
            "BLOCKED",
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

fn key_name(key: ratatui::crossterm::event::KeyCode) -> String {
    use ratatui::crossterm::event::KeyCode;
    match key {
        KeyCode::Char(c) => c.to_string(),
        KeyCode::Up => "↑".into(),
        KeyCode::Down => "↓".into(),
        KeyCode::Left => "←".into(),
        KeyCode::Right => "→".into(),
        other => format!("{other:?}"),
    }
}

fn draw_teleop(frame: &mut Frame, d: &Dashboard, area: Rect) {
    let keys = match d.hold.held() {
        Some((key, (linear, angular))) => format!(
            "holding {}: linear {linear:+.2} m/s  angular {angular:+.2} rad/s  on /teleop/cmd",
            key_name(key)
        ),
        None => "released: no drive key held".to_owned(),
    };
    let teleop = match (&d.teleop_status, d.estop) {
        (_, true) => "E-STOP ENGAGED (e releases)".to_owned(),
        (Some(status), false) => format!(
            "e-stop released (e engages)  teleop: {} drives",
            status.active.as_deref().unwrap_or("nobody")
        ),
        (None, false) => "e-stop released (e engages)  teleop: no /teleop/status yet".to_owned(),
    };
    let lines = vec![
        Line::from(keys),
        Line::from(teleop),
        Line::from(super::state::odom_line(d.odom.as_ref())),
        Line::from("hold a key to drive (s: backwards), space stops, Esc leaves the pane"),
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
