//! Loading an [`Environment`]: a built-in arena, with a local `environment.json` merged over it.
//!
//! Objects merge field by field; `spawn_points` and `objects`, when given, replace the
//! built-in lists whole (a list names every spawn point or object there is).

use std::path::Path;

use mecha10_core::bounded::ranges;
use mecha10_jsonc::{Document, JsonPath};
use serde::Deserialize;

use crate::color::Color;
use crate::environment::{Environment, SceneObject, SpawnPoint};
use crate::error::{Result, SimError};
use crate::loading::{self, set, Checker};

const PREFIX: &str = "@mecha10/simulation-environments/";

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvironmentPatch {
    name: Option<String>,
    description: Option<String>,
    dimensions: Option<DimensionsPatch>,
    appearance: Option<AppearancePatch>,
    lighting: Option<LightingPatch>,
    spawn_points: Option<Vec<SpawnPoint>>,
    objects: Option<Vec<SceneObject>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct DimensionsPatch {
    arena_size: Option<[f64; 2]>,
    arena_height: Option<f64>,
    wall_thickness: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct AppearancePatch {
    floor_color: Option<Color>,
    floor_alt_color: Option<Color>,
    floor_tile: Option<f64>,
    wall_color: Option<Color>,
    sky_color: Option<Color>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LightingPatch {
    directional: Option<DirectionalPatch>,
    ambient: Option<AmbientPatch>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct DirectionalPatch {
    energy: Option<f64>,
    direction: Option<[f64; 3]>,
    color: Option<Color>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct AmbientPatch {
    energy: Option<f64>,
    color: Option<Color>,
}

impl Environment {
    /// Names of the built-in environments.
    pub fn builtin_names() -> Vec<&'static str> {
        loading::BUILTIN_ENVIRONMENTS
            .iter()
            .map(|(n, _, _)| *n)
            .collect()
    }

    /// The built-in environment `name`: `basic_arena` or
    /// `@mecha10/simulation-environments/basic_arena`.
    pub fn builtin(name: &str) -> Result<Environment> {
        build(&builtin_doc(name)?, None)
    }

    /// The built-in environment `builtin` with the local file `local` (when given) merged
    /// over it.
    pub fn load(builtin: &str, local: Option<&Path>) -> Result<Environment> {
        let base = builtin_doc(builtin)?;
        match local {
            Some(path) => build(&base, Some(&loading::read(path)?)),
            None => build(&base, None),
        }
    }

    /// The built-in environment `builtin` with an already parsed local `environment.json`
    /// merged over it.
    pub fn with_overrides(builtin: &str, local: &Document) -> Result<Environment> {
        build(&builtin_doc(builtin)?, Some(local))
    }
}

fn builtin_doc(name: &str) -> Result<Document> {
    loading::builtin(
        loading::BUILTIN_ENVIRONMENTS,
        PREFIX,
        name,
        |name, suggestion| SimError::UnknownEnvironment { name, suggestion },
    )
}

fn build(base: &Document, local: Option<&Document>) -> Result<Environment> {
    let mut env: Environment = base.deserialize()?;
    if let Some(doc) = local {
        let patch: EnvironmentPatch = doc.deserialize()?;
        apply(&mut env, patch);
    }
    validate(
        &env,
        &Checker {
            builtin: base,
            local,
        },
    )?;
    Ok(env)
}

fn apply(env: &mut Environment, patch: EnvironmentPatch) {
    set(&mut env.name, patch.name);
    set(&mut env.description, patch.description);
    if let Some(p) = patch.dimensions {
        let d = &mut env.dimensions;
        set(&mut d.arena_size, p.arena_size);
        set(&mut d.arena_height, p.arena_height);
        set(&mut d.wall_thickness, p.wall_thickness);
    }
    if let Some(p) = patch.appearance {
        let a = &mut env.appearance;
        set(&mut a.floor_color, p.floor_color);
        set(&mut a.floor_alt_color, p.floor_alt_color);
        set(&mut a.floor_tile, p.floor_tile);
        set(&mut a.wall_color, p.wall_color);
        set(&mut a.sky_color, p.sky_color);
    }
    if let Some(p) = patch.lighting {
        if let Some(q) = p.directional {
            let d = &mut env.lighting.directional;
            set(&mut d.energy, q.energy);
            set(&mut d.direction, q.direction);
            set(&mut d.color, q.color);
        }
        if let Some(q) = p.ambient {
            let a = &mut env.lighting.ambient;
            set(&mut a.energy, q.energy);
            set(&mut a.color, q.color);
        }
    }
    set(&mut env.spawn_points, patch.spawn_points);
    set(&mut env.objects, patch.objects);
}

fn validate(env: &Environment, check: &Checker<'_>) -> Result<()> {
    let dims = JsonPath::root().key("dimensions");
    for (i, side) in env.dimensions.arena_size.iter().enumerate() {
        check.range(
            &dims.clone().key("arena_size").index(i),
            *side,
            &ranges::ARENA_SIZE,
        )?;
    }
    check.range(
        &dims.clone().key("arena_height"),
        env.dimensions.arena_height,
        &ranges::DISTANCE,
    )?;
    check.range(
        &dims.key("wall_thickness"),
        env.dimensions.wall_thickness,
        &ranges::DISTANCE,
    )?;
    check.range(
        &JsonPath::root().key("appearance").key("floor_tile"),
        env.appearance.floor_tile,
        &ranges::DISTANCE.or_zero(),
    )?;
    let light = JsonPath::root().key("lighting");
    check.range(
        &light.clone().key("directional").key("energy"),
        env.lighting.directional.energy,
        &ranges::COEFFICIENT,
    )?;
    check.range(
        &light.key("ambient").key("energy"),
        env.lighting.ambient.energy,
        &ranges::COEFFICIENT,
    )?;
    let spawns = JsonPath::root().key("spawn_points");
    if env.spawn_points.is_empty() {
        return Err(check.fail(&[spawns], "there must be at least one spawn point"));
    }
    let (hx, hz) = env.half_extents();
    for (i, spawn) in env.spawn_points.iter().enumerate() {
        let [x, _, z] = spawn.position;
        if !(x.abs() < hx && z.abs() < hz) {
            return Err(check.fail(
                &[spawns.clone().index(i).key("position")],
                format!(
                    "spawn point ({x}, {z}) lies outside the arena, which spans x and z within ±{hx} and ±{hz}"
                ),
            ));
        }
    }
    let objects = JsonPath::root().key("objects");
    for (i, object) in env.objects.iter().enumerate() {
        for (k, s) in object.scale.iter().enumerate() {
            check.range(
                &objects.clone().index(i).key("scale").index(k),
                *s,
                &ranges::DISTANCE,
            )?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
