//! The CPU camera: a column ray-caster over the planar scene with heights.
//!
//! For each image column one ray is cast across the floor plane; every solid it enters gives
//! a front face (its side), and, when the camera looks down on it, a top face. Faces are
//! painted far to near over a sky and floor background, lit by Lambert's law with the
//! environment's directional light and ambient light. A level camera's horizon is the image's
//! middle row; pitch shifts the horizon (a vertical shear, exact for small angles).

use mecha10_core::messages::{Image, ImageEncoding};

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
    floor: [u8; 3],
    floor_alt: [u8; 3],
    tile: f64,
    hits: Vec<(RayHit, usize)>,
    sky_rows: Vec<[u8; 3]>,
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
            floor: [0; 3],
            floor_alt: [0; 3],
            tile: env.appearance.floor_tile,
            hits: Vec::new(),
            sky_rows: Vec::new(),
            depth_rows: Vec::new(),
            rows_key: None,
        };
        renderer.floor = renderer.shade(env.appearance.floor_color, [0.0, 0.0, 1.0]);
        renderer.floor_alt = renderer.shade(env.appearance.floor_alt_color, [0.0, 0.0, 1.0]);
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
    /// The background (sky rows, then the floor row by row, where the world point under each
    /// pixel moves by a constant step along the row) is drawn row-major; the faces are then
    /// painted column by column.
    pub(crate) fn render(&mut self, solids: &[Solid], view: &CameraView, image: &mut Image) {
        let (w, h) = (view.width as usize, view.height as usize);
        image.width = view.width;
        image.height = view.height;
        image.encoding = ImageEncoding::Rgb8;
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
        // Column `c` looks along `forward + k·right` with `k = k0 + c·dk`: forward component
        // 1, so a ray's parameter is the depth along the optical axis.
        let dk = 2.0 * half_tan / w as f64;
        let k0 = -half_tan + dk / 2.0;

        for row in 0..first_floor_row {
            let px = self.sky_rows[row];
            for chunk in image.data[row * w * 3..(row + 1) * w * 3].chunks_exact_mut(3) {
                chunk.copy_from_slice(&px);
            }
        }
        // Offsetting by a whole number of tiles keeps coordinates positive, so truncation is
        // floor (which, without SSE4.1, is a libm call per pixel).
        let offset = 4096.0;
        for row in first_floor_row..h {
            let depth = self.depth_rows[row];
            let line = &mut image.data[row * w * 3..(row + 1) * w * 3];
            if self.tile <= 0.0 || !depth.is_finite() {
                for chunk in line.chunks_exact_mut(3) {
                    chunk.copy_from_slice(&self.floor);
                }
                continue;
            }
            let inv_tile = 1.0 / self.tile;
            let mut fx = (view.x + (forward.0 + k0 * right.0) * depth) * inv_tile + offset;
            let mut fy = (view.y + (forward.1 + k0 * right.1) * depth) * inv_tile + offset;
            let (dfx, dfy) = (
                dk * right.0 * depth * inv_tile,
                dk * right.1 * depth * inv_tile,
            );
            for chunk in line.chunks_exact_mut(3) {
                let px = if (fx as i64 + fy as i64) & 1 == 0 {
                    &self.floor
                } else {
                    &self.floor_alt
                };
                chunk.copy_from_slice(px);
                fx += dfx;
                fy += dfy;
            }
        }

        let row_of = |z: f64, depth: f64| horizon - focal * (z - view.z) / depth;
        let mut hits = std::mem::take(&mut self.hits);
        for col in 0..w {
            let k = k0 + col as f64 * dk;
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
            for (hit, index) in &hits {
                let solid = &solids[*index];
                let side = self.shade(solid.color, [hit.normal.0, hit.normal.1, 0.0]);
                let (top, bottom) = (
                    row_of(solid.top, hit.enter),
                    row_of(solid.bottom, hit.enter),
                );
                fill_column(image, col, top, bottom, side);
                let far_depth = hit.exit.min(view.far);
                if solid.top < view.z {
                    let lid = self.shade(solid.color, [0.0, 0.0, 1.0]);
                    fill_column(image, col, row_of(solid.top, far_depth), top, lid);
                } else if solid.bottom > view.z {
                    let under = self.shade(solid.color, [0.0, 0.0, -1.0]);
                    fill_column(image, col, bottom, row_of(solid.bottom, far_depth), under);
                }
            }
        }
        self.hits = hits;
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
            self.sky_rows.push(px);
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

/// Paints the pixels of column `col` whose centres lie between rows `from` and `to` (any
/// order, fractional).
fn fill_column(image: &mut Image, col: usize, from: f64, to: f64, px: [u8; 3]) {
    let (lo, hi) = if from <= to { (from, to) } else { (to, from) };
    let (w, h) = (image.width as usize, image.height as f64);
    let start = (lo - 0.5).ceil().clamp(0.0, h) as usize;
    let end = ((hi - 0.5).floor() + 1.0).clamp(0.0, h) as usize;
    for row in start..end {
        let i = (row * w + col) * 3;
        image.data[i..i + 3].copy_from_slice(&px);
    }
}

#[cfg(test)]
mod tests;
