//! The CPU camera: a column ray-caster over the planar scene with heights.
//!
//! For each image column one ray is cast across the floor plane; every solid it enters gives
//! a front face (its side), and, when the camera looks down on it, a top face. Faces are
//! painted far to near over a sky and floor background, lit by Lambert's law with the
//! environment's directional light and ambient light. A level camera's horizon is the image's
//! middle row; pitch shifts the horizon (a vertical shear, exact for small angles).

use mecha10_core::messages::Image;

use crate::color::Color;
use crate::environment::Environment;
use crate::scene::{RayHit, Solid};

/// Where a camera is and how it sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CameraView {
    pub(crate) x: f64,
    pub(crate) y: f64,
    /// Height above the floor, m.
    pub(crate) z: f64,
    pub(crate) heading: f64,
    /// Horizontal field of view, rad.
    pub(crate) hfov: f64,
    /// Downward tilt, rad.
    pub(crate) pitch: f64,
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) far: f64,
}

/// Lighting resolved to the world frame, and scratch space reused between frames.
#[derive(Debug, Clone)]
pub(crate) struct Renderer {
    /// Unit vector pointing toward the light, world frame with z up.
    to_light: [f64; 3],
    sun: [f32; 3],
    ambient: [f32; 3],
    sky: [f32; 3],
    floor: u32,
    floor_alt: u32,
    tile: f64,
    hits: Vec<(RayHit, usize)>,
    /// The frame being drawn, column-major.
    columns: Vec<u32>,
    sky_rows: Vec<u32>,
    /// Distance along the optical axis to the floor seen in each row; infinite above the
    /// horizon and beyond the far limit.
    depth_rows: Vec<f64>,
    /// What `sky_rows` and `depth_rows` were computed for.
    rows_key: Option<(usize, u64, u64, u64)>,
}

impl Renderer {
    pub(crate) fn new(env: &Environment) -> Renderer {
        let light = &env.lighting;
        let [dx, dy, dz] = light.directional.direction;
        // File (x, y up, z) → world (x, -z, y up); the light travels along `direction`.
        let world = [-dx, dz, -dy];
        let len = (world[0] * world[0] + world[1] * world[1] + world[2] * world[2]).sqrt();
        let to_light = if len > 1e-12 {
            [world[0] / len, world[1] / len, world[2] / len]
        } else {
            [0.0, 0.0, 1.0]
        };
        let scale = |c: Color, energy: f64| c.to_f32().map(|v| v * energy as f32);
        let sun = scale(light.directional.color, light.directional.energy);
        let ambient = scale(light.ambient.color, light.ambient.energy);
        let mut renderer = Renderer {
            to_light,
            sun,
            ambient,
            sky: env.appearance.sky_color.to_f32(),
            floor: 0,
            floor_alt: 0,
            tile: env.appearance.floor_tile,
            hits: Vec::new(),
            columns: Vec::new(),
            sky_rows: Vec::new(),
            depth_rows: Vec::new(),
            rows_key: None,
        };
        renderer.floor = pack(renderer.shade(env.appearance.floor_color, [0.0, 0.0, 1.0]));
        renderer.floor_alt = pack(renderer.shade(env.appearance.floor_alt_color, [0.0, 0.0, 1.0]));
        renderer
    }

    /// `albedo` lit on a surface with unit normal `normal` (world frame, z up).
    fn shade(&self, albedo: Color, normal: [f64; 3]) -> [u8; 3] {
        let lambert = (normal[0] * self.to_light[0]
            + normal[1] * self.to_light[1]
            + normal[2] * self.to_light[2])
            .max(0.0) as f32;
        let a = albedo.to_f32();
        let mut out = [0u8; 3];
        for i in 0..3 {
            let light = self.ambient[i] + self.sun[i] * lambert;
            out[i] = ((a[i] * light).clamp(0.0, 1.0) * 255.0).round() as u8;
        }
        out
    }

    /// Draws the view of `solids` into `image`, resizing it to the view's resolution.
    ///
    /// Columns are drawn into a column-major scratch image (each column is contiguous, so
    /// filling a face is a run of stores) and transposed into `image` at the end.
    pub(crate) fn render(&mut self, solids: &[Solid], view: &CameraView, image: &mut Image) {
        let (w, h) = (view.width as usize, view.height as usize);
        image.width = view.width;
        image.height = view.height;
        image.data.resize(w * h * 3, 0);
        if w == 0 || h == 0 {
            return;
        }
        let half_tan = (view.hfov / 2.0).tan();
        let focal = (w as f64 / 2.0) / half_tan;
        let horizon = h as f64 / 2.0 + focal * view.pitch.tan();
        let (sin_h, cos_h) = view.heading.sin_cos();
        let forward = (cos_h, sin_h);
        let right = (sin_h, -cos_h);
        self.prepare_rows(h, horizon, focal * view.z, view.far);
        let first_floor_row = (horizon - 0.5).ceil().clamp(0.0, h as f64) as usize;
        let row_of = |z: f64, depth: f64| horizon - focal * (z - view.z) / depth;
        // Offsetting by a whole number of tiles keeps coordinates positive, so truncation is
        // floor (which, without SSE4.1, is a libm call per pixel).
        let inv_tile = if self.tile > 0.0 {
            1.0 / self.tile
        } else {
            0.0
        };
        let offset = 4096.0;

        let mut hits = std::mem::take(&mut self.hits);
        let mut columns = std::mem::take(&mut self.columns);
        columns.resize(w * h, 0);
        for col in 0..w {
            let k = ((col as f64 + 0.5) / w as f64 * 2.0 - 1.0) * half_tan;
            // Forward component 1: the ray parameter is the depth along the optical axis.
            let dir = (forward.0 + k * right.0, forward.1 + k * right.1);
            hits.clear();
            for (index, solid) in solids.iter().enumerate() {
                if let Some(hit) = solid.intersect((view.x, view.y), dir) {
                    if hit.enter <= view.far && hit.enter > 1e-6 {
                        hits.push((hit, index));
                    }
                }
            }
            // Far to near, so nearer faces paint over farther ones; the sort is stable, so
            // equal depths keep scene order and frames are reproducible.
            hits.sort_by(|a, b| b.0.enter.total_cmp(&a.0.enter));

            let column = &mut columns[col * h..(col + 1) * h];
            column[..first_floor_row].copy_from_slice(&self.sky_rows[..first_floor_row]);
            // Floor hidden behind the farthest face standing on it need not be shaded.
            let floor_from = match hits.first() {
                Some((hit, index)) if solids[*index].bottom <= 0.0 => {
                    ((row_of(0.0, hit.enter) - 0.5).floor() + 1.0)
                        .clamp(first_floor_row as f64, h as f64) as usize
                }
                _ => first_floor_row,
            };
            for (px, &depth) in column[floor_from..]
                .iter_mut()
                .zip(&self.depth_rows[floor_from..])
            {
                *px = if inv_tile > 0.0 && depth.is_finite() {
                    let fx = (view.x + dir.0 * depth) * inv_tile + offset;
                    let fy = (view.y + dir.1 * depth) * inv_tile + offset;
                    if (fx as i64 + fy as i64) & 1 == 0 {
                        self.floor
                    } else {
                        self.floor_alt
                    }
                } else {
                    self.floor
                };
            }
            for (hit, index) in &hits {
                let solid = &solids[*index];
                let side = pack(self.shade(solid.color, [hit.normal.0, hit.normal.1, 0.0]));
                fill(
                    column,
                    row_of(solid.top, hit.enter),
                    row_of(solid.bottom, hit.enter),
                    side,
                );
                let far_depth = hit.exit.min(view.far);
                if solid.top < view.z {
                    let top = pack(self.shade(solid.color, [0.0, 0.0, 1.0]));
                    fill(
                        column,
                        row_of(solid.top, far_depth),
                        row_of(solid.top, hit.enter),
                        top,
                    );
                } else if solid.bottom > view.z {
                    let under = pack(self.shade(solid.color, [0.0, 0.0, -1.0]));
                    fill(
                        column,
                        row_of(solid.bottom, hit.enter),
                        row_of(solid.bottom, far_depth),
                        under,
                    );
                }
            }
        }
        self.hits = hits;
        transpose(&columns, w, h, &mut image.data);
        self.columns = columns;
    }

    /// Per-row tables for a frame of `h` rows: the sky's colour and the floor's depth.
    fn prepare_rows(&mut self, h: usize, horizon: f64, focal_height: f64, far: f64) {
        let key = (h, horizon.to_bits(), focal_height.to_bits(), far.to_bits());
        if self.rows_key == Some(key) {
            return;
        }
        self.rows_key = Some(key);
        let sky_top = self.sky.map(|v| v * 0.75);
        self.sky_rows.clear();
        self.depth_rows.clear();
        for row in 0..h {
            let yc = row as f64 + 0.5;
            let t = ((horizon - yc) / horizon.max(1.0)).clamp(0.0, 1.0) as f32;
            let mut px = [0u8; 3];
            for i in 0..3 {
                px[i] = ((self.sky[i] * (1.0 - t) + sky_top[i] * t).clamp(0.0, 1.0) * 255.0).round()
                    as u8;
            }
            self.sky_rows.push(pack(px));
            let below = yc - horizon;
            let depth = if below > 0.0 {
                focal_height / below
            } else {
                f64::INFINITY
            };
            self.depth_rows
                .push(if depth <= far { depth } else { f64::INFINITY });
        }
    }
}

/// An RGB pixel as the little-endian bytes of a `u32` (the fourth byte unused).
fn pack(px: [u8; 3]) -> u32 {
    u32::from_le_bytes([px[0], px[1], px[2], 0])
}

/// Copies the column-major `columns` (`w` columns of `h` pixels) into row-major RGB bytes,
/// in tiles so that both sides stay in cache.
fn transpose(columns: &[u32], w: usize, h: usize, out: &mut [u8]) {
    const TILE: usize = 16;
    for row0 in (0..h).step_by(TILE) {
        for col0 in (0..w).step_by(TILE) {
            for row in row0..(row0 + TILE).min(h) {
                let line = &mut out[row * w * 3..(row + 1) * w * 3];
                for col in col0..(col0 + TILE).min(w) {
                    let px = columns[col * h + row].to_le_bytes();
                    if col + 1 < w {
                        // Four bytes at once; the fourth is the next pixel's red, written next.
                        line[col * 3..col * 3 + 4].copy_from_slice(&px);
                    } else {
                        line[col * 3..col * 3 + 3].copy_from_slice(&px[..3]);
                    }
                }
            }
        }
    }
}

/// Paints the pixels of a column whose centres lie between rows `from` and `to` (any order,
/// fractional).
fn fill(column: &mut [u32], from: f64, to: f64, px: u32) {
    let (lo, hi) = if from <= to { (from, to) } else { (to, from) };
    let h = column.len() as f64;
    let start = (lo - 0.5).ceil().clamp(0.0, h) as usize;
    let end = ((hi - 0.5).floor() + 1.0).clamp(0.0, h) as usize;
    if start < end {
        column[start..end].fill(px);
    }
}

#[cfg(test)]
mod tests;
