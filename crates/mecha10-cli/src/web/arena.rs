//! The arena as the page draws it: walls, objects in their colours and poses, from the
//! project's simulation files read the way the bridge reads them.

use std::path::Path;

use mecha10_core::config::Environment;
use mecha10_sim::{file_to_world, file_yaw_to_heading, ObjectKind};
use serde_json::{json, Value};

/// The running environment's arena, in the world frame (x right, y up, metres).
pub(crate) fn load(root: &Path, environment: Environment) -> anyhow::Result<Value> {
    let setup = mecha10_nodes::simulation_bridge::SimulationSetup::load(root, environment)?;
    let env = &setup.environment;
    let (hx, hy) = env.half_extents();
    let hex = |c: mecha10_sim::Color| {
        let [r, g, b] = c.to_array();
        format!("#{r:02x}{g:02x}{b:02x}")
    };
    let objects: Vec<Value> = env
        .objects
        .iter()
        .map(|o| {
            let (x, y) = file_to_world(o.position);
            let color = hex(o.properties.color);
            match o.kind {
                ObjectKind::Box => json!({
                    "kind": "box", "x": x, "y": y, "w": o.scale[0], "h": o.scale[2],
                    "yaw": file_yaw_to_heading(o.rotation), "color": color, "name": o.name,
                }),
                _ => json!({
                    "kind": "cylinder", "x": x, "y": y,
                    "r": o.scale[0].max(o.scale[2]) / 2.0, "color": color, "name": o.name,
                }),
            }
        })
        .collect();
    let spawns: Vec<Value> = env
        .spawn_points
        .iter()
        .map(|s| {
            let (x, y) = file_to_world(s.position);
            json!({ "x": x, "y": y, "name": s.name })
        })
        .collect();
    Ok(json!({
        "name": env.name,
        "half": [hx, hy],
        "wall_color": hex(env.appearance.wall_color),
        "floor_color": hex(env.appearance.floor_color),
        "objects": objects,
        "spawn_points": spawns,
        "goals": env.goals.iter().map(|g| {
            let (x, y) = file_to_world(g.position);
            json!({ "x": x, "y": y, "r": g.radius, "name": g.name })
        }).collect::<Vec<Value>>(),
    }))
}

/// The arena view's size in CSS pixels: the running environment's `godot.viewport_width`/
/// `viewport_height`, 320×320 when it has none; and whether `godot.headless` is `true`.
pub(crate) fn godot(root: &Path, environment: Environment) -> ((u32, u32), Option<bool>) {
    let settings = mecha10_nodes::simulation_bridge::SimulationSetup::load(root, environment)
        .ok()
        .and_then(|s| s.settings.godot);
    let size = (
        settings
            .as_ref()
            .and_then(|g| g.viewport_width)
            .unwrap_or(320)
            .clamp(64, 4096),
        settings
            .as_ref()
            .and_then(|g| g.viewport_height)
            .unwrap_or(320)
            .clamp(64, 4096),
    );
    (size, settings.and_then(|g| g.headless))
}
