//! The simulation pane: the arena, its objects, the rover's pose and its trail, drawn in
//! braille from the project's simulation files and the bridge's `/sim/state`.

use std::collections::VecDeque;
use std::path::Path;

use mecha10_core::config::Environment;
use mecha10_sim::{file_to_world, ObjectKind, SimState};
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::symbols::Marker;
use ratatui::widgets::canvas::{Canvas, Circle, Line, Points, Rectangle};
use ratatui::widgets::{Block, Borders};
use ratatui::Frame;

/// Trail points kept: a few minutes of driving at the bridge's state rate, thinned.
const TRAIL: usize = 2000;
/// A new trail point only after the rover moved this far, m.
const TRAIL_STEP: f64 = 0.02;

/// One obstacle, axis-aligned on the floor plane (the pane ignores objects' yaw).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Shape {
    /// Centre and size, m.
    Box { x: f64, y: f64, w: f64, h: f64 },
    /// Centre and radius, m.
    Round { x: f64, y: f64, r: f64 },
}

/// What the pane draws.
#[derive(Debug, Clone, Default)]
pub(crate) struct SimView {
    /// Half the arena's extent along x and y, m.
    pub(crate) half: (f64, f64),
    pub(crate) shapes: Vec<Shape>,
    pub(crate) pose: Option<(f64, f64, f64)>,
    pub(crate) trail: VecDeque<(f64, f64)>,
    pub(crate) collisions: u64,
    pub(crate) time: f64,
}

impl SimView {
    /// The arena of the project at `root`, read the way the bridge reads it.
    pub(crate) fn load(root: &Path, environment: Environment) -> anyhow::Result<SimView> {
        let setup = mecha10_nodes::simulation_bridge::SimulationSetup::load(root, environment)?;
        let env = &setup.environment;
        let shapes = env
            .objects
            .iter()
            .map(|o| {
                let (x, y) = file_to_world(o.position);
                match o.kind {
                    ObjectKind::Box => Shape::Box {
                        x,
                        y,
                        w: o.scale[0],
                        h: o.scale[2],
                    },
                    _ => Shape::Round {
                        x,
                        y,
                        r: o.scale[0].max(o.scale[2]) / 2.0,
                    },
                }
            })
            .collect();
        Ok(SimView {
            half: env.half_extents(),
            shapes,
            ..Default::default()
        })
    }

    /// Takes in one `/sim/state`.
    pub(crate) fn on_state(&mut self, state: &SimState) {
        let (x, y) = (state.pose.x, state.pose.y);
        if self
            .trail
            .back()
            .is_none_or(|(px, py)| (px - x).hypot(py - y) >= TRAIL_STEP)
        {
            if self.trail.len() == TRAIL {
                self.trail.pop_front();
            }
            self.trail.push_back((x, y));
        }
        self.pose = Some((x, y, state.pose.theta));
        self.collisions = state.collisions;
        self.time = state.timestamp;
    }
}

pub(crate) fn draw(frame: &mut Frame, view: &SimView, area: Rect) {
    let (hx, hy) = view.half;
    let title = format!(
        " simulation: t {:.1} s, {} collision(s) ",
        view.time, view.collisions
    );
    let trail: Vec<(f64, f64)> = view.trail.iter().copied().collect();
    let canvas = Canvas::default()
        .block(Block::new().borders(Borders::ALL).title(title))
        .marker(Marker::Braille)
        .x_bounds([-hx, hx])
        .y_bounds([-hy, hy])
        .paint(move |ctx| {
            ctx.draw(&Rectangle {
                x: -hx,
                y: -hy,
                width: 2.0 * hx,
                height: 2.0 * hy,
                color: Color::Gray,
            });
            for shape in &view.shapes {
                match *shape {
                    Shape::Box { x, y, w, h } => ctx.draw(&Rectangle {
                        x: x - w / 2.0,
                        y: y - h / 2.0,
                        width: w,
                        height: h,
                        color: Color::Yellow,
                    }),
                    Shape::Round { x, y, r } => ctx.draw(&Circle {
                        x,
                        y,
                        radius: r,
                        color: Color::Yellow,
                    }),
                }
            }
            ctx.draw(&Points {
                coords: &trail,
                color: Color::Blue,
            });
            if let Some((x, y, theta)) = view.pose {
                ctx.draw(&Circle {
                    x,
                    y,
                    radius: 0.15,
                    color: Color::Green,
                });
                ctx.draw(&Line {
                    x1: x,
                    y1: y,
                    x2: x + 0.3 * theta.cos(),
                    y2: y + 0.3 * theta.sin(),
                    color: Color::Green,
                });
            }
        });
    frame.render_widget(canvas, area);
}
