//! The top-down trajectory picture: arena, walls, objects in their colours, the path, and
//! marks at the start and the end.

use std::path::Path;

use mecha10_core::messages::Image;

use crate::color::Color;
use crate::error::{Result, SimError};
use crate::report::Recorder;
use crate::scene::Outline;
use crate::world::{Pose2, World};

/// The longer side of the picture, pixels, before the margin.
const MAX_SIDE_PX: f64 = 800.0;
/// Pixels per metre for arenas small enough.
const MAX_SCALE: f64 = 60.0;
const MARGIN_PX: f64 = 16.0;
const START_COLOR: [u8; 3] = [0x1E, 0xA0, 0x3C];
const END_COLOR: [u8; 3] = [0xD6, 0x27, 0x28];

/// An RGB canvas in world coordinates.
struct Canvas {
    width: usize,
    height: usize,
    data: Vec<u8>,
    scale: f64,
    /// World coordinates of the picture's top-left corner.
    left: f64,
    top: f64,
}

impl Canvas {
    fn to_px(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.left) * self.scale, (self.top - y) * self.scale)
    }

    fn to_world(&self, px: f64, py: f64) -> (f64, f64) {
        (self.left + px / self.scale, self.top - py / self.scale)
    }

    fn put(&mut self, px: i64, py: i64, color: [u8; 3]) {
        if px >= 0 && py >= 0 && (px as usize) < self.width && (py as usize) < self.height {
            let i = (py as usize * self.width + px as usize) * 3;
            self.data[i..i + 3].copy_from_slice(&color);
        }
    }

    /// Fills the pixels whose centres satisfy `inside`, within a world-space bounding box.
    fn fill(
        &mut self,
        min: (f64, f64),
        max: (f64, f64),
        color: [u8; 3],
        inside: impl Fn((f64, f64)) -> bool,
    ) {
        let (x0, y0) = self.to_px(min.0, max.1);
        let (x1, y1) = self.to_px(max.0, min.1);
        for py in (y0.floor().max(0.0) as i64)..=(y1.ceil() as i64) {
            for px in (x0.floor().max(0.0) as i64)..=(x1.ceil() as i64) {
                if inside(self.to_world(px as f64 + 0.5, py as f64 + 0.5)) {
                    self.put(px, py, color);
                }
            }
        }
    }

    /// A line `thickness` pixels wide between two world points.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), thickness: i64, color: [u8; 3]) {
        let (ax, ay) = self.to_px(a.0, a.1);
        let (bx, by) = self.to_px(b.0, b.1);
        let steps = (bx - ax).abs().max((by - ay).abs()).ceil().max(1.0) as i64;
        let r = thickness / 2;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = ((ax + (bx - ax) * t) as i64, (ay + (by - ay) * t) as i64);
            for dy in -r..=(thickness - 1 - r) {
                for dx in -r..=(thickness - 1 - r) {
                    self.put(x + dx, y + dy, color);
                }
            }
        }
    }

    /// A disc of `radius` pixels, or a ring when `ring` is set.
    fn disc(&mut self, center: (f64, f64), radius: f64, ring: bool, color: [u8; 3]) {
        let (cx, cy) = self.to_px(center.0, center.1);
        let r = radius.ceil() as i64 + 1;
        for dy in -r..=r {
            for dx in -r..=r {
                let d = ((dx * dx + dy * dy) as f64).sqrt();
                if d <= radius && (!ring || d >= radius - 2.0) {
                    self.put(cx as i64 + dx, cy as i64 + dy, color);
                }
            }
        }
    }
}

fn darker(c: Color, factor: f64) -> [u8; 3] {
    c.to_array().map(|v| (f64::from(v) * factor).round() as u8)
}

impl Recorder {
    /// The trajectory picture as PNG bytes.
    pub fn trajectory_png(&self, world: &World) -> Result<Vec<u8>> {
        let env = world.environment();
        let (hx, hy) = env.half_extents();
        let t = env.dimensions.wall_thickness;
        let (ex, ey) = (hx + t, hy + t);
        let scale = (MAX_SIDE_PX / (2.0 * ex.max(ey))).min(MAX_SCALE);
        let margin = MARGIN_PX / scale;
        let width = (2.0 * (ex + margin) * scale).ceil() as usize;
        let height = (2.0 * (ey + margin) * scale).ceil() as usize;
        let mut canvas = Canvas {
            width,
            height,
            data: [0xF4u8, 0xF4, 0xF4].repeat(width * height),
            scale,
            left: -ex - margin,
            top: ey + margin,
        };
        let floor = env
            .appearance
            .floor_color
            .to_array()
            .map(|v| v.saturating_add((255 - v) / 2));
        canvas.fill((-hx, -hy), (hx, hy), floor, |_| true);
        let grid = darker(Color::rgb(floor[0], floor[1], floor[2]), 0.9);
        let mut g = (-hx).ceil();
        while g <= hx {
            canvas.line((g, -hy), (g, hy), 1, grid);
            g += 1.0;
        }
        let mut g = (-hy).ceil();
        while g <= hy {
            canvas.line((-hx, g), (hx, g), 1, grid);
            g += 1.0;
        }
        for (index, solid) in world.solids().iter().enumerate() {
            // The walls are drawn darker than their colour so they stand out from the floor.
            let color = if index < 4 {
                darker(solid.color, 0.45)
            } else {
                solid.color.to_array()
            };
            let reach = match solid.outline {
                Outline::Rect { center, half, .. } => (center, half.0.hypot(half.1)),
                Outline::Circle { center, radius } => (center, radius),
            };
            let ((cx, cy), r) = reach;
            canvas.fill((cx - r, cy - r), (cx + r, cy + r), color, |p| {
                solid.contains(p)
            });
        }
        let path_color = world.model().physical_properties.color.to_array();
        for pair in self.path().windows(2) {
            canvas.line(pair[0], pair[1], 2, path_color);
        }
        let end = world.pose();
        let last = self.path().last().copied().unwrap_or((end.x, end.y));
        canvas.line(last, (end.x, end.y), 2, path_color);
        draw_footprint(
            &mut canvas,
            world,
            end,
            darker(world.model().physical_properties.color, 0.6),
        );
        let start = self.start_pose();
        canvas.disc((start.x, start.y), 7.0, true, START_COLOR);
        let tip = start.transform(0.35, 0.0);
        canvas.line((start.x, start.y), tip, 2, START_COLOR);
        canvas.disc((end.x, end.y), 5.0, false, END_COLOR);
        let tip = end.transform(0.35, 0.0);
        canvas.line((end.x, end.y), tip, 2, END_COLOR);
        encode(&canvas)
    }

    /// Writes the trajectory picture to `path` as a PNG.
    pub fn write_trajectory_png(&self, world: &World, path: &Path) -> Result<()> {
        let bytes = self.trajectory_png(world)?;
        std::fs::write(path, bytes).map_err(|source| SimError::Write {
            path: path.to_owned(),
            source,
        })
    }
}

fn draw_footprint(canvas: &mut Canvas, world: &World, pose: Pose2, color: [u8; 3]) {
    let (length, width) = world.model().footprint();
    let corners = [
        pose.transform(length / 2.0, width / 2.0),
        pose.transform(-length / 2.0, width / 2.0),
        pose.transform(-length / 2.0, -width / 2.0),
        pose.transform(length / 2.0, -width / 2.0),
    ];
    for i in 0..4 {
        canvas.line(corners[i], corners[(i + 1) % 4], 2, color);
    }
}

fn encode(canvas: &Canvas) -> Result<Vec<u8>> {
    encode_rgb(canvas.width as u32, canvas.height as u32, &canvas.data)
}

/// A camera frame as PNG bytes, for snapshots and debugging.
pub fn image_to_png(image: &Image) -> Result<Vec<u8>> {
    encode_rgb(image.width, image.height, &image.data)
}

fn encode_rgb(width: u32, height: u32, data: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(data)?;
        writer.finish()?;
    }
    Ok(out)
}
