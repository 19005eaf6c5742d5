//! The top-down trajectory figure (the arena, its walls, objects and goals, the path, the
//! start, the end and where collisions began, with axes in metres, a scale bar and a legend),
//! and the contact sheet: one small arena per episode of an evaluation.

use std::path::Path;

use crate::color::Color;
use crate::environment::{file_to_world, Environment};
use crate::error::{Result, SimError};
use crate::figure::{
    nice_step, text_width, tick_label, ticks, Raster, Rgb, BLACK, GREY, PAPER, WHITE,
};
use crate::model::RobotModel;
use crate::report::Recorder;
use crate::scene::{self, Outline};
use crate::world::{Pose2, World};

/// The longer side of the figure's arena, pixels.
const MAX_SIDE_PX: f64 = 800.0;
/// Pixels per metre for arenas small enough.
const MAX_SCALE: f64 = 60.0;
/// The figure's margins around the arena, pixels: room for the title, the tick labels and the
/// axes' names.
const LEFT_PX: i64 = 48;
const TOP_PX: i64 = 40;
const BOTTOM_PX: i64 = 40;
/// Between the arena and the legend.
const GAP_PX: i64 = 16;
const LEGEND_MIN_PX: i64 = 190;
const ROW_PX: i64 = 16;

const START_COLOR: Rgb = [0x1E, 0xA0, 0x3C];
const END_COLOR: Rgb = [0xD6, 0x27, 0x28];
const COLLISION_COLOR: Rgb = [0xFF, 0x7F, 0x0E];
const GOAL_FILL: Rgb = [0xCF, 0xE8, 0xFF];
const GOAL_EDGE: Rgb = [0x1F, 0x77, 0xB4];

/// One run as the pictures draw it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// The path, world metres, from the start on.
    pub path: Vec<(f64, f64)>,
    /// Where it started.
    pub start: Pose2,
    /// Where it ended.
    pub end: Pose2,
    /// Where each collision began.
    pub collisions: Vec<(f64, f64)>,
    /// Whether it succeeded (`None`: no goals to succeed at).
    pub success: Option<bool>,
    /// A short name: the figure's title, a contact sheet's tile label (`seed 7`).
    pub label: String,
    /// Lines of facts under the figure's legend.
    pub notes: Vec<String>,
}

/// Where world points land in a picture: `scale` pixels per metre, the world point
/// `(left, top)` at pixel `origin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct View {
    pub(crate) scale: f64,
    pub(crate) left: f64,
    pub(crate) top: f64,
    pub(crate) origin: (f64, f64),
}

impl View {
    /// The arena with its walls, `scale` pixels per metre, its top left at `origin`.
    fn of_arena(env: &Environment, scale: f64, origin: (f64, f64)) -> View {
        let (ex, ey) = outer_extents(env);
        View {
            scale,
            left: -ex,
            top: ey,
            origin,
        }
    }

    pub(crate) fn px(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (
            self.origin.0 + (x - self.left) * self.scale,
            self.origin.1 + (self.top - y) * self.scale,
        )
    }

    fn world(&self, (px, py): (f64, f64)) -> (f64, f64) {
        (
            self.left + (px - self.origin.0) / self.scale,
            self.top - (py - self.origin.1) / self.scale,
        )
    }
}

/// Half the arena's size with its walls, m.
fn outer_extents(env: &Environment) -> (f64, f64) {
    let (hx, hy) = env.half_extents();
    let t = env.dimensions.wall_thickness;
    (hx + t, hy + t)
}

fn darker(c: Color, factor: f64) -> Rgb {
    c.to_array().map(|v| (f64::from(v) * factor).round() as u8)
}

/// Fills the pixels whose centres satisfy `inside`, within a world-space box.
fn fill(
    r: &mut Raster,
    view: &View,
    min: (f64, f64),
    max: (f64, f64),
    color: Rgb,
    inside: impl Fn((f64, f64)) -> bool,
) {
    let (x0, y0) = view.px((min.0, max.1));
    let (x1, y1) = view.px((max.0, min.1));
    for py in (y0.floor().max(0.0) as i64)..=(y1.ceil() as i64) {
        for px in (x0.floor().max(0.0) as i64)..=(x1.ceil() as i64) {
            if inside(view.world((px as f64 + 0.5, py as f64 + 0.5))) {
                r.put(px, py, color);
            }
        }
    }
}

/// The floor (with a 1 m grid when `grid`), the goals, the walls and the objects.
fn draw_arena(r: &mut Raster, view: &View, env: &Environment, grid: bool) {
    let (hx, hy) = env.half_extents();
    let floor = env
        .appearance
        .floor_color
        .to_array()
        .map(|v| v.saturating_add((255 - v) / 2));
    fill(r, view, (-hx, -hy), (hx, hy), floor, |_| true);
    if grid {
        let line = darker(Color::rgb(floor[0], floor[1], floor[2]), 0.9);
        for g in ticks(-hx, hx, 1.0) {
            r.line(view.px((g, -hy)), view.px((g, hy)), 1, line);
        }
        for g in ticks(-hy, hy, 1.0) {
            r.line(view.px((-hx, g)), view.px((hx, g)), 1, line);
        }
    }
    for goal in &env.goals {
        let centre = file_to_world(goal.position);
        let radius = goal.radius;
        fill(
            r,
            view,
            (centre.0 - radius, centre.1 - radius),
            (centre.0 + radius, centre.1 + radius),
            GOAL_FILL,
            |p| goal.contains(p.0, p.1),
        );
        r.disc(view.px(centre), radius * view.scale, true, GOAL_EDGE);
    }
    for (index, solid) in scene::solids(env).iter().enumerate() {
        // The walls are drawn darker than their colour so they stand out from the floor.
        let color = if index < 4 {
            darker(solid.color, 0.45)
        } else {
            solid.color.to_array()
        };
        let ((cx, cy), reach) = match solid.outline {
            Outline::Rect { center, half, .. } => (center, half.0.hypot(half.1)),
            Outline::Circle { center, radius } => (center, radius),
        };
        fill(
            r,
            view,
            (cx - reach, cy - reach),
            (cx + reach, cy + reach),
            color,
            |p| solid.contains(p),
        );
    }
}

/// How big the marks are: the figure's, or a contact sheet tile's.
#[derive(Debug, Clone, Copy)]
struct Marks {
    path_px: i64,
    start_px: f64,
    end_px: f64,
    collision_px: f64,
    /// The heading ticks' length, m (0: none).
    heading_m: f64,
}

fn draw_trace(r: &mut Raster, view: &View, trace: &Trace, path_color: Rgb, marks: Marks) {
    for pair in trace.path.windows(2) {
        r.line(
            view.px(pair[0]),
            view.px(pair[1]),
            marks.path_px,
            path_color,
        );
    }
    let end = (trace.end.x, trace.end.y);
    if let Some(&last) = trace.path.last() {
        r.line(view.px(last), view.px(end), marks.path_px, path_color);
    }
    let start = (trace.start.x, trace.start.y);
    r.disc(view.px(start), marks.start_px, true, START_COLOR);
    r.disc(view.px(end), marks.end_px, false, END_COLOR);
    if marks.heading_m > 0.0 {
        let tip = trace.start.transform(marks.heading_m, 0.0);
        r.line(view.px(start), view.px(tip), 2, START_COLOR);
        let tip = trace.end.transform(marks.heading_m, 0.0);
        r.line(view.px(end), view.px(tip), 2, END_COLOR);
    }
    for &point in &trace.collisions {
        r.cross(view.px(point), marks.collision_px, COLLISION_COLOR);
    }
}

fn draw_footprint(r: &mut Raster, view: &View, model: &RobotModel, pose: Pose2, color: Rgb) {
    let (length, width) = model.footprint();
    let corners = [
        pose.transform(length / 2.0, width / 2.0),
        pose.transform(-length / 2.0, width / 2.0),
        pose.transform(-length / 2.0, -width / 2.0),
        pose.transform(length / 2.0, -width / 2.0),
    ];
    for i in 0..4 {
        r.line(view.px(corners[i]), view.px(corners[(i + 1) % 4]), 2, color);
    }
}

/// The figure's scale, pixels per metre, and the view of its arena.
pub(crate) fn figure_view(env: &Environment) -> View {
    let (ex, ey) = outer_extents(env);
    let scale = (MAX_SIDE_PX / (2.0 * ex.max(ey))).min(MAX_SCALE);
    View::of_arena(env, scale, (LEFT_PX as f64, TOP_PX as f64))
}

/// The trajectory figure of one run in `env` as PNG bytes: the arena with a 1 m grid, the
/// path in the robot's colour, the start (a green ring), the end (a red disc, with the
/// footprint), an orange × where each collision began, axes in metres, a scale bar and a
/// legend with the trace's notes.
pub fn trajectory_figure(env: &Environment, model: &RobotModel, trace: &Trace) -> Result<Vec<u8>> {
    let view = figure_view(env);
    let (ex, ey) = outer_extents(env);
    let (hx, hy) = env.half_extents();
    let plot_w = (2.0 * ex * view.scale).ceil() as i64;
    let plot_h = (2.0 * ey * view.scale).ceil() as i64;
    let path_color = model.physical_properties.color.to_array();
    let entries = Legend::entries(path_color, !env.goals.is_empty());
    let longest = trace
        .notes
        .iter()
        .map(|n| text_width(n, 1))
        .chain(entries.iter().map(|(name, _)| text_width(name, 1) + 32))
        .max()
        .unwrap_or(0);
    let legend_w = (longest + 20).max(LEGEND_MIN_PX);
    let legend_h = ROW_PX * (entries.len() + trace.notes.len() + 1) as i64 + 12;
    let title = if trace.label.is_empty() {
        format!("Trajectory in {}", env.name)
    } else {
        format!("{} in {}", trace.label, env.name)
    };
    let width = (LEFT_PX + plot_w + GAP_PX + legend_w + 12).max(text_width(&title, 2) + 24);
    let height = TOP_PX + plot_h.max(legend_h) + BOTTOM_PX;
    let mut r = Raster::new(width as usize, height as usize, PAPER);
    r.rect(
        LEFT_PX,
        TOP_PX,
        LEFT_PX + plot_w,
        TOP_PX + plot_h,
        [0xE6, 0xE6, 0xE6],
    );
    draw_arena(&mut r, &view, env, true);
    draw_trace(
        &mut r,
        &view,
        trace,
        path_color,
        Marks {
            path_px: 2,
            start_px: 7.0,
            end_px: 5.0,
            collision_px: 5.0,
            heading_m: 0.35,
        },
    );
    draw_footprint(
        &mut r,
        &view,
        model,
        trace.end,
        darker(model.physical_properties.color, 0.6),
    );
    // The axes: a frame, ticks every round number of metres, their labels and names.
    let (x0, y0, x1, y1) = (LEFT_PX - 1, TOP_PX - 1, LEFT_PX + plot_w, TOP_PX + plot_h);
    r.frame(x0, y0, x1, y1, BLACK);
    let step = nice_step(2.0 * hx.max(hy), 8.0);
    for x in ticks(-ex, ex, step) {
        let (px, _) = view.px((x, 0.0));
        r.tick_below(px as i64, y1, &tick_label(x, step));
    }
    for y in ticks(-ey, ey, step) {
        let (_, py) = view.px((0.0, y));
        r.tick_left(x0, py as i64, &tick_label(y, step));
    }
    let x_name = "x (m)";
    r.text(
        LEFT_PX + plot_w / 2 - text_width(x_name, 1) / 2,
        y1 + 22,
        x_name,
        1,
        BLACK,
    );
    r.text(4, TOP_PX - 12, "y (m)", 1, BLACK);
    r.text(LEFT_PX, 6, &title, 2, BLACK);
    // The scale bar, bottom left on the floor: `step` metres with end ticks.
    let bar_start = view.px((-hx + 0.3, -hy + 0.3));
    let bar_end = view.px((-hx + 0.3 + step, -hy + 0.3));
    let bar_label = format!("{} m", tick_label(step, step));
    let (bx, by) = (bar_start.0 as i64, bar_start.1 as i64);
    r.rect(bx - 4, by - 20, bar_end.0 as i64 + 5, by + 6, WHITE);
    r.rect(bx, by - 1, bar_end.0 as i64 + 1, by + 2, BLACK);
    r.rect(bx, by - 5, bx + 2, by + 5, BLACK);
    r.rect(
        bar_end.0 as i64 - 1,
        by - 5,
        bar_end.0 as i64 + 1,
        by + 5,
        BLACK,
    );
    r.text(
        (bx + bar_end.0 as i64) / 2 - text_width(&bar_label, 1) / 2,
        by - 16,
        &bar_label,
        1,
        BLACK,
    );
    // The legend, right of the arena.
    let lx = x1 + GAP_PX;
    r.rect(lx, TOP_PX, lx + legend_w, TOP_PX + legend_h, WHITE);
    r.frame(lx, TOP_PX, lx + legend_w, TOP_PX + legend_h, GREY);
    let mut row = TOP_PX + 8;
    for (name, mark) in &entries {
        mark.draw(&mut r, (lx + 16, row + 4));
        r.text(lx + 32, row, name, 1, BLACK);
        row += ROW_PX;
    }
    row += ROW_PX;
    for note in &trace.notes {
        r.text(lx + 8, row, note, 1, GREY);
        row += ROW_PX;
    }
    r.png()
}

/// A legend entry's sample mark.
#[derive(Debug, Clone, Copy)]
enum Legend {
    Line(Rgb),
    Ring(Rgb),
    Disc(Rgb),
    Cross(Rgb),
}

impl Legend {
    /// What the pictures draw, by name and mark, in this order: the path in `path_color`,
    /// the start, the end, the collisions, and the goals when `goals` is set.
    fn entries(path_color: Rgb, goals: bool) -> Vec<(&'static str, Legend)> {
        let mut entries = vec![
            ("path", Legend::Line(path_color)),
            ("start", Legend::Ring(START_COLOR)),
            ("end", Legend::Disc(END_COLOR)),
            ("collision", Legend::Cross(COLLISION_COLOR)),
        ];
        if goals {
            entries.push(("goal", Legend::Ring(GOAL_EDGE)));
        }
        entries
    }

    fn draw(self, r: &mut Raster, (x, y): (i64, i64)) {
        let c = (x as f64, y as f64);
        match self {
            Legend::Line(color) => r.line((c.0 - 8.0, c.1), (c.0 + 8.0, c.1), 2, color),
            Legend::Ring(color) => r.disc(c, 6.0, true, color),
            Legend::Disc(color) => r.disc(c, 5.0, false, color),
            Legend::Cross(color) => r.cross(c, 4.0, color),
        }
    }
}

/// The most tiles a contact sheet shows.
pub const CONTACT_SHEET_MAX: usize = 100;
/// A tile's arena, its longer side, pixels.
const TILE_PX: f64 = 150.0;
const TILE_LABEL_PX: i64 = 12;
const TILE_GAP_PX: i64 = 10;

/// A contact sheet as PNG bytes: one small arena per run, as its environment was for it,
/// with its path, start, end and collisions, labelled with its trace's label (green when it
/// succeeded, red when it failed) and its collision count; the first
/// [`CONTACT_SHEET_MAX`] runs, ten to a row at most.
pub fn contact_sheet(
    title: &str,
    model: &RobotModel,
    runs: &[(Environment, Trace)],
) -> Result<Vec<u8>> {
    let shown = &runs[..runs.len().min(CONTACT_SHEET_MAX)];
    let columns = ((shown.len() as f64).sqrt().ceil() as usize).clamp(1, 10);
    let rows = shown.len().div_ceil(columns).max(1);
    let (ex, ey) = shown
        .iter()
        .map(|(env, _)| outer_extents(env))
        .fold((0.5f64, 0.5f64), |(a, b), (x, y)| (a.max(x), b.max(y)));
    let scale = TILE_PX / (2.0 * ex.max(ey));
    let tile_w = (2.0 * ex * scale).ceil() as i64;
    let tile_h = (2.0 * ey * scale).ceil() as i64 + TILE_LABEL_PX;
    let head = 36;
    let foot = 28;
    let mut title = title.to_owned();
    if shown.len() < runs.len() {
        title.push_str(&format!(" (the first {} of {})", shown.len(), runs.len()));
    }
    let width = (TILE_GAP_PX + columns as i64 * (tile_w + TILE_GAP_PX))
        .max(text_width(&title, 2) + 2 * TILE_GAP_PX);
    let height = head + rows as i64 * (tile_h + TILE_GAP_PX) + foot;
    let mut r = Raster::new(width as usize, height as usize, PAPER);
    r.text(TILE_GAP_PX, 10, &title, 2, BLACK);
    let path_color = model.physical_properties.color.to_array();
    for (i, (env, trace)) in shown.iter().enumerate() {
        let x = TILE_GAP_PX + (i % columns) as i64 * (tile_w + TILE_GAP_PX);
        let y = head + (i / columns) as i64 * (tile_h + TILE_GAP_PX);
        let label_color = match trace.success {
            Some(true) => START_COLOR,
            Some(false) => END_COLOR,
            None => BLACK,
        };
        r.text(x, y, &trace.label, 1, label_color);
        if !trace.collisions.is_empty() {
            let count = format!("x{}", trace.collisions.len());
            r.text(
                x + tile_w - text_width(&count, 1),
                y,
                &count,
                1,
                COLLISION_COLOR,
            );
        }
        let (tx, ty) = outer_extents(env);
        // Centred in the tile when this arena is smaller than the largest.
        let origin = (
            x as f64 + (ex - tx) * scale,
            (y + TILE_LABEL_PX) as f64 + (ey - ty) * scale,
        );
        let view = View::of_arena(env, scale, origin);
        draw_arena(&mut r, &view, env, false);
        draw_trace(
            &mut r,
            &view,
            trace,
            path_color,
            Marks {
                path_px: 1,
                start_px: 4.0,
                end_px: 3.0,
                collision_px: 3.0,
                heading_m: 0.0,
            },
        );
    }
    // One line of legend at the foot.
    let mut lx = TILE_GAP_PX + 8;
    let ly = height - foot + 8;
    for (name, mark) in Legend::entries(path_color, true) {
        mark.draw(&mut r, (lx, ly + 4));
        r.text(lx + 14, ly, name, 1, BLACK);
        lx += 14 + text_width(name, 1) + 18;
    }
    r.text(lx, ly, "label: green reached a goal, red did not", 1, GREY);
    r.png()
}

impl Recorder {
    /// This run so far as the pictures draw it, with its facts as notes.
    pub fn trace(&self, world: &World) -> Trace {
        let report = self.report(world, 0.0);
        let mut notes = vec![
            format!("seed {}", report.seed),
            format!("{:.1} s simulated", report.sim_seconds),
            format!("{:.2} m driven", report.distance_m),
            format!("{} collision(s)", report.collisions),
            format!("{:.1} % covered", report.coverage * 100.0),
            format!("min clearance {:.2} m", report.min_clearance_m),
        ];
        match (report.success, report.time_to_goal_s) {
            (Some(_), Some(t)) => notes.push(format!("goal reached at {t:.1} s")),
            (Some(_), None) => notes.push("no goal reached".to_owned()),
            _ => {}
        }
        Trace {
            path: self.path().to_vec(),
            start: self.start_pose(),
            end: world.pose(),
            collisions: self.collision_points().to_vec(),
            success: report.success,
            label: format!("Trajectory, seed {}", report.seed),
            notes,
        }
    }

    /// The trajectory figure ([`trajectory_figure`]) of this run as PNG bytes.
    pub fn trajectory_png(&self, world: &World) -> Result<Vec<u8>> {
        trajectory_figure(world.environment(), world.model(), &self.trace(world))
    }

    /// Writes the trajectory figure to `path` as a PNG.
    pub fn write_trajectory_png(&self, world: &World, path: &Path) -> Result<()> {
        let bytes = self.trajectory_png(world)?;
        std::fs::write(path, bytes).map_err(|source| SimError::Write {
            path: path.to_owned(),
            source,
        })
    }
}
