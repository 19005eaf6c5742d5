//! [`Environment`]: the arena the robot drives in, as `environment.json` describes it.
//!
//! Files use Godot's convention: y is up, positions are `[x, y, z]` metres, rotations are
//! `[x, y, z]` degrees and only the yaw about y matters to a planar world. The simulator's
//! world is the floor plane seen from above, right-handed with z up (ROS-style):
//!
//! | file (y up)        | world (floor plane) |
//! |--------------------|---------------------|
//! | `x`                | `x`                 |
//! | `-z`               | `y`                 |
//! | `y`                | height above floor  |
//! | yaw about `+y`, °  | heading, rad, counter-clockwise from `+x` |
//!
//! so a robot spawned with rotation `[0, 0, 0]` faces `+x`, and one with `[0, 90, 0]` faces
//! world `+y` (file `-z`). The arena is centred on the origin. See
//! `docs/simulation/ENVIRONMENT_SCHEMA.md`.

use mecha10_core::bounded::ranges;
use mecha10_jsonc::JsonPath;
use serde::{Deserialize, Serialize};

use crate::color::Color;
use crate::loading::{Checked, Fields, Invalid};
use crate::world::Pose2;

/// A simulated world: what `simulation/environments/<name>/environment.json` describes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// The environment's name, such as `basic_arena`.
    pub name: String,
    /// One line about it.
    #[serde(default)]
    pub description: String,
    /// Arena size and wall height.
    pub dimensions: Dimensions,
    /// Colours of the floor, walls and sky.
    pub appearance: Appearance,
    /// Light for the camera.
    pub lighting: Lighting,
    /// Where robots may start; the first is the default.
    pub spawn_points: Vec<SpawnPoint>,
    /// Static obstacles.
    #[serde(default)]
    pub objects: Vec<SceneObject>,
    /// Regions the robot should reach: an episode of `mecha10 sim eval` succeeds when the
    /// robot's centre enters one before the end, without a collision before it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub goals: Vec<Goal>,
    /// What each seed varies: the spawn point, objects within bounds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub randomize: Option<crate::randomize::Randomize>,
}

/// A goal region: a disc on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Goal {
    /// Optional label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Centre `[x, y, z]`, m, file axes; `y` (height) is ignored.
    pub position: [f64; 3],
    /// Radius, m.
    pub radius: f64,
}

impl Goal {
    /// Whether the world point `(x, y)` lies in this goal.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (gx, gy) = file_to_world(self.position);
        (x - gx).hypot(y - gy) <= self.radius
    }
}

/// Arena size and walls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dimensions {
    /// `[size_x, size_z]` of the walled floor inside the walls, m (file axes).
    pub arena_size: [f64; 2],
    /// Wall height, m.
    pub arena_height: f64,
    /// Wall thickness, m; walls stand outside `arena_size`.
    pub wall_thickness: f64,
}

/// Colours of the parts that are not objects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Appearance {
    /// Floor colour.
    pub floor_color: Color,
    /// Second floor colour, for a checkerboard of `floor_tile` tiles.
    pub floor_alt_color: Color,
    /// Side of a floor tile, m; 0 draws a plain floor.
    pub floor_tile: f64,
    /// Wall colour.
    pub wall_color: Color,
    /// Sky colour at the horizon.
    pub sky_color: Color,
}

/// Lighting: one directional light (the sun) and ambient light.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// The sun.
    pub directional: DirectionalLight,
    /// Light from everywhere.
    pub ambient: AmbientLight,
}

/// A light from far away shining in one direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectionalLight {
    /// Brightness multiplier (Godot's `light_energy`), 1 is plain.
    pub energy: f64,
    /// The direction the light travels, `[x, y, z]` in file axes (need not be unit length);
    /// `y` negative shines down.
    pub direction: [f64; 3],
    /// Light colour.
    pub color: Color,
}

/// Uniform light from every direction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmbientLight {
    /// Brightness multiplier.
    pub energy: f64,
    /// Light colour.
    pub color: Color,
}

/// A place a robot may start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpawnPoint {
    /// Optional label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `[x, y, z]`, m, file axes; `y` (height) is ignored.
    pub position: [f64; 3],
    /// `[x, y, z]` degrees; the yaw `y` is the heading, the others are ignored.
    #[serde(default)]
    pub rotation: [f64; 3],
}

/// A static obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneObject {
    /// Optional label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Its shape.
    #[serde(rename = "type")]
    pub kind: ObjectKind,
    /// Centre `[x, y, z]`, m, file axes.
    pub position: [f64; 3],
    /// `[x, y, z]` degrees; only the yaw `y` is used.
    #[serde(default)]
    pub rotation: [f64; 3],
    /// Size `[x, y, z]`, m: a unit box or a unit cylinder (diameter 1, height 1) scaled.
    #[serde(default = "unit_scale")]
    pub scale: [f64; 3],
    /// Appearance.
    #[serde(default)]
    pub properties: ObjectProperties,
}

fn unit_scale() -> [f64; 3] {
    [1.0, 1.0, 1.0]
}

/// The shapes an object can have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ObjectKind {
    /// A box `scale` metres on each side.
    Box,
    /// An upright cylinder of diameter `scale[0]` (the larger of `scale[0]`, `scale[2]`) and
    /// height `scale[1]`.
    Cylinder,
}

/// An object's appearance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectProperties {
    /// Its colour.
    #[serde(default = "default_object_color")]
    pub color: Color,
}

impl Default for ObjectProperties {
    fn default() -> Self {
        ObjectProperties {
            color: default_object_color(),
        }
    }
}

fn default_object_color() -> Color {
    Color::rgb(0x80, 0x80, 0x80)
}

/// A file position `[x, y, z]` (y up) on the world floor plane.
pub fn file_to_world(position: [f64; 3]) -> (f64, f64) {
    (position[0], -position[2])
}

/// A file rotation `[x, y, z]` in degrees as a world heading in radians.
pub fn file_yaw_to_heading(rotation: [f64; 3]) -> f64 {
    wrap_angle(rotation[1].to_radians())
}

/// An angle wrapped into `(-π, π]`.
pub(crate) fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle.rem_euclid(std::f64::consts::TAU);
    if wrapped > std::f64::consts::PI {
        wrapped - std::f64::consts::TAU
    } else {
        wrapped
    }
}

impl SpawnPoint {
    /// The pose on the world floor plane.
    pub fn pose(&self) -> Pose2 {
        let (x, y) = file_to_world(self.position);
        Pose2 {
            x,
            y,
            theta: file_yaw_to_heading(self.rotation),
        }
    }
}

impl Environment {
    /// Half the arena's extent along world x and y, m.
    pub fn half_extents(&self) -> (f64, f64) {
        let [sx, sz] = self.dimensions.arena_size;
        (sx / 2.0, sz / 2.0)
    }
}

// The rules an environment's values keep beyond their types, as
// `docs/simulation/ENVIRONMENT_SCHEMA.md` lists them.
impl Environment {
    /// Every value within its documented range, and every spawn point inside the arena.
    pub(crate) fn check(&self) -> Checked {
        let dimensions = Fields::top("dimensions");
        let d = &self.dimensions;
        dimensions.each("arena_size", d.arena_size, &ranges::ARENA_SIZE)?;
        dimensions.range("arena_height", d.arena_height, &ranges::DISTANCE)?;
        dimensions.range("wall_thickness", d.wall_thickness, &ranges::DISTANCE)?;
        let floor_tile = &ranges::DISTANCE.or_zero();
        Fields::top("appearance").range("floor_tile", self.appearance.floor_tile, floor_tile)?;
        let lighting = Fields::top("lighting");
        let energy = &ranges::COEFFICIENT;
        let l = &self.lighting;
        lighting
            .object("directional")
            .range("energy", l.directional.energy, energy)?;
        lighting
            .object("ambient")
            .range("energy", l.ambient.energy, energy)?;
        let spawns = JsonPath::root().key("spawn_points");
        if self.spawn_points.is_empty() {
            return Err(Invalid::new(
                vec![spawns],
                "there must be at least one spawn point",
            ));
        }
        let (hx, hz) = self.half_extents();
        for (i, spawn) in self.spawn_points.iter().enumerate() {
            let [x, _, z] = spawn.position;
            if !(x.abs() < hx && z.abs() < hz) {
                return Err(Invalid::new(
                    vec![spawns.clone().index(i).key("position")],
                    format!(
                        "spawn point ({x}, {z}) lies outside the arena, which spans x and z within ±{hx} and ±{hz}"
                    ),
                ));
            }
        }
        let objects = JsonPath::root().key("objects");
        for (i, object) in self.objects.iter().enumerate() {
            let at = Fields::at(objects.clone().index(i));
            at.each("scale", object.scale, &ranges::DISTANCE)?;
        }
        if let Some(jitter) = self.randomize.as_ref().and_then(|r| r.spawn_jitter) {
            let at = JsonPath::root().key("randomize").key("spawn_jitter");
            for (field, value) in [("position", jitter.position), ("yaw", jitter.yaw)] {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(Invalid::new(
                        vec![at.clone().key(field)],
                        format!("{value} is not a reach: it must be 0 or more"),
                    ));
                }
            }
            let d = jitter.position;
            for (i, spawn) in self.spawn_points.iter().enumerate() {
                let [x, _, z] = spawn.position;
                if !(x.abs() + d < hx && z.abs() + d < hz) {
                    return Err(Invalid::new(
                        vec![at.key("position")],
                        format!(
                            "a jitter of {d} m takes spawn point {i} at ({x}, {z}) outside the arena, which spans x and z within ±{hx} and ±{hz}"
                        ),
                    ));
                }
            }
        }
        if let Some(randomize) = &self.randomize {
            let at = JsonPath::root().key("randomize").key("objects");
            for (i, bounds) in randomize.objects.iter().enumerate() {
                let at = at.clone().index(i);
                if bounds.object >= self.objects.len() {
                    return Err(Invalid::new(
                        vec![at.key("object")],
                        format!(
                            "there is no object {} to move: `objects` has {} (from 0)",
                            bounds.object,
                            self.objects.len()
                        ),
                    ));
                }
                for (axis, range, half) in [("x", bounds.x, hx), ("z", bounds.z, hz)] {
                    let Some([min, max]) = range else { continue };
                    if !(min <= max && min.abs() < half && max.abs() < half) {
                        return Err(Invalid::new(
                            vec![at.clone().key(axis)],
                            format!(
                                "[{min}, {max}] is not a range inside the arena: it must run from min to max within ±{half}"
                            ),
                        ));
                    }
                }
                if let Some([min, max]) = bounds.yaw {
                    if !(min <= max && min.is_finite() && max.is_finite()) {
                        return Err(Invalid::new(
                            vec![at.key("yaw")],
                            format!("[{min}, {max}] is not a range of degrees from min to max"),
                        ));
                    }
                }
            }
        }
        let goals = JsonPath::root().key("goals");
        for (i, goal) in self.goals.iter().enumerate() {
            let at = goals.clone().index(i);
            Fields::at(at.clone()).range("radius", goal.radius, &ranges::DISTANCE)?;
            let [x, _, z] = goal.position;
            let r = goal.radius;
            if !(x.abs() + r <= hx && z.abs() + r <= hz) {
                return Err(Invalid::new(
                    vec![at.key("position")],
                    format!(
                        "goal ({x}, {z}) of radius {r} reaches into the walls: the floor spans x and z within ±{hx} and ±{hz}"
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_axes_map_to_the_floor_plane() {
        assert_eq!(file_to_world([5.0, 0.5, 5.0]), (5.0, -5.0));
        let facing = file_yaw_to_heading([0.0, 90.0, 0.0]);
        assert!((facing - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let back = file_yaw_to_heading([0.0, 180.0, 0.0]);
        assert!((back - std::f64::consts::PI).abs() < 1e-12);
        assert!(
            (file_yaw_to_heading([0.0, 270.0, 0.0]) + std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
    }
}
