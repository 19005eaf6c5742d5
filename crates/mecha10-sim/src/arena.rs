//! The arena as the simulation bridge publishes it on `/sim/arena`: the floor, the walls and
//! the objects, in the world frame, for anything that draws the world (a recording's
//! `foxglove.SceneUpdate`, Foxglove's 3D panel).

use serde::{Deserialize, Serialize};

use crate::environment::{file_to_world, file_yaw_to_heading, Environment, ObjectKind};

/// The arena: world frame (x, y on the floor as seen from above, z up), metres, colours as
/// `[r, g, b]` from 0 to 255.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Arena {
    /// The environment's name.
    pub name: String,
    /// Half the floor's size inside the walls, along x and y.
    pub half_extents: [f64; 2],
    /// The walls' height.
    pub wall_height: f64,
    /// The walls' thickness; they stand outside the floor.
    pub wall_thickness: f64,
    /// The floor's colour.
    pub floor_color: [u8; 3],
    /// The walls' colour.
    pub wall_color: [u8; 3],
    /// The static objects.
    pub objects: Vec<ArenaObject>,
    /// The goal regions, if the environment has any.
    #[serde(default)]
    pub goals: Vec<ArenaGoal>,
}

/// A goal region of the [`Arena`]: a disc on the floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArenaGoal {
    /// Its label, if it has one.
    pub name: Option<String>,
    /// Its centre, world x and y.
    pub center: [f64; 2],
    /// Its radius.
    pub radius: f64,
}

/// One static object of the [`Arena`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArenaObject {
    /// Its label, if it has one.
    pub name: Option<String>,
    /// `box` or `cylinder`.
    pub kind: ArenaShape,
    /// The centre of its bounding box, world frame.
    pub center: [f64; 3],
    /// Its bounding box's size along its own x, y and z (a cylinder: diameter, diameter,
    /// height).
    pub size: [f64; 3],
    /// Its heading about z, rad.
    pub yaw: f64,
    /// Its colour.
    pub color: [u8; 3],
}

/// An [`ArenaObject`]'s shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArenaShape {
    /// A box.
    Box,
    /// An upright cylinder.
    Cylinder,
}

impl Environment {
    /// This environment as `/sim/arena` carries it.
    pub fn arena(&self) -> Arena {
        let (hx, hy) = self.half_extents();
        let objects = self
            .objects
            .iter()
            .map(|o| {
                let (x, y) = file_to_world(o.position);
                let [sx, sy, sz] = o.scale;
                let (kind, size) = match o.kind {
                    ObjectKind::Box => (ArenaShape::Box, [sx, sz, sy]),
                    ObjectKind::Cylinder => {
                        let diameter = sx.max(sz);
                        (ArenaShape::Cylinder, [diameter, diameter, sy])
                    }
                };
                ArenaObject {
                    name: o.name.clone(),
                    kind,
                    center: [x, y, o.position[1]],
                    size,
                    yaw: file_yaw_to_heading(o.rotation),
                    color: o.properties.color.to_array(),
                }
            })
            .collect();
        Arena {
            name: self.name.clone(),
            half_extents: [hx, hy],
            wall_height: self.dimensions.arena_height,
            wall_thickness: self.dimensions.wall_thickness,
            floor_color: self.appearance.floor_color.to_array(),
            wall_color: self.appearance.wall_color.to_array(),
            objects,
            goals: self
                .goals
                .iter()
                .map(|g| {
                    let (x, y) = file_to_world(g.position);
                    ArenaGoal {
                        name: g.name.clone(),
                        center: [x, y],
                        radius: g.radius,
                    }
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arena_is_in_world_axes() {
        let mut env = Environment::builtin("basic_arena").unwrap();
        env.objects = serde_json::from_value(serde_json::json!([
            {"type": "box", "position": [2.0, 0.5, -1.0], "rotation": [0, 90, 0], "scale": [1.5, 1.0, 0.5], "properties": {"color": "#FF0000"}},
            {"type": "cylinder", "name": "post", "position": [-1.0, 0.75, 2.0], "scale": [0.4, 1.5, 0.6]}
        ]))
        .expect("the objects read");
        let arena = env.arena();
        assert_eq!(arena.name, "basic_arena");
        let (hx, hy) = env.half_extents();
        assert_eq!(arena.half_extents, [hx, hy]);
        let [boxed, post] = &arena.objects[..] else {
            panic!("{:?}", arena.objects)
        };
        assert_eq!(boxed.kind, ArenaShape::Box);
        // File -z is world y; file y is the height.
        assert_eq!(boxed.center, [2.0, 1.0, 0.5]);
        assert_eq!(boxed.size, [1.5, 0.5, 1.0]);
        assert!((boxed.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(boxed.color, [255, 0, 0]);
        assert_eq!(post.kind, ArenaShape::Cylinder);
        assert_eq!(post.name.as_deref(), Some("post"));
        assert_eq!(post.center, [-1.0, -2.0, 0.75]);
        assert_eq!(post.size, [0.6, 0.6, 1.5]);
        let json = serde_json::to_value(&arena).unwrap();
        assert_eq!(json["objects"][1]["kind"], "cylinder");
        assert_eq!(serde_json::from_value::<Arena>(json).unwrap(), arena);
    }
}
