//! [`SimulationSettings`]: one environment's section of `configs/simulation/config.json`.

use mecha10_core::bounded::{PhysicsHz, Speed};
use serde::{Deserialize, Serialize};

use crate::world::WorldConfig;

/// One section (`dev` or `production`) of `configs/simulation/config.json`.
///
/// ```
/// let settings: mecha10_sim::SimulationSettings = serde_json::from_str(r#"{
///     "model": "@mecha10/simulation-models/rover",
///     "environment": "@mecha10/simulation-environments/basic_arena",
///     "godot": { "headless": false, "viewport_width": 320, "viewport_height": 320 }
/// }"#)?;
/// assert_eq!(settings.world_config().physics_hz, 100.0);
/// # Ok::<(), serde_json::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSettings {
    /// Built-in model, such as `@mecha10/simulation-models/rover`.
    #[serde(default = "default_model")]
    pub model: String,
    /// Built-in environment, such as `@mecha10/simulation-environments/basic_arena`.
    #[serde(default = "default_environment")]
    pub environment: String,
    /// A local `model.json` merged over the model, relative to the project; when absent the
    /// `simulation.model_config` of `mecha10.json` applies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_config: Option<String>,
    /// A local `environment.json` merged over the environment, relative to the project.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment_config: Option<String>,
    /// Physics steps per simulated second, 10 to 10 000; default 100.
    #[serde(default = "default_physics_hz")]
    pub physics_rate_hz: PhysicsHz,
    /// Noise seed.
    #[serde(default)]
    pub seed: u64,
    /// Index of the spawn point to start at.
    #[serde(default)]
    pub spawn_point: usize,
    /// Simulated seconds per wall-clock second when running live, 0.01 to 1000; 0 runs as
    /// fast as it can.
    #[serde(default = "default_speed")]
    pub speed: Speed,
    /// The README's Godot settings, which are about the view of the simulation (the
    /// simulator itself is built in and always headless): `mecha10 dev`'s web view reads them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub godot: Option<GodotSettings>,
}

/// The README's `godot` block; see [`SimulationSettings::godot`].
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GodotSettings {
    /// `false` opens `mecha10 dev`'s web view in a browser on a desktop; `true` serves no
    /// view unless one is asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub headless: Option<bool>,
    /// The web view's arena width, CSS pixels (the camera's resolution comes from the model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viewport_width: Option<u32>,
    /// The web view's arena height, CSS pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viewport_height: Option<u32>,
}

fn default_model() -> String {
    "@mecha10/simulation-models/rover".to_owned()
}

fn default_environment() -> String {
    "@mecha10/simulation-environments/basic_arena".to_owned()
}

fn default_physics_hz() -> PhysicsHz {
    PhysicsHz::literal(100.0)
}

fn default_speed() -> Speed {
    Speed::literal(1.0)
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings {
            model: default_model(),
            environment: default_environment(),
            model_config: None,
            environment_config: None,
            physics_rate_hz: default_physics_hz(),
            seed: 0,
            spawn_point: 0,
            speed: default_speed(),
            godot: None,
        }
    }
}

impl SimulationSettings {
    /// The world settings these name.
    pub fn world_config(&self) -> WorldConfig {
        WorldConfig {
            physics_hz: self.physics_rate_hz.get(),
            seed: self.seed,
            spawn_point: self.spawn_point,
            ..WorldConfig::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use mecha10_jsonc::{Document, JsonPath};

    use super::*;

    /// The README's `configs/simulation/config.json`.
    const SPEC_CONFIG: &str = r#"{
"dev": {
"model": "@mecha10/simulation-models/rover",
"environment": "@mecha10/simulation-environments/basic_arena",
"godot": {
"headless": false,
"viewport_width": 320,
"viewport_height": 320
}
},
"production": {
"godot": {
"headless": true
}
}
}"#;

    #[test]
    fn spec_config_sections_load_and_godot_is_accepted() {
        let doc = Document::parse("configs/simulation/config.json", SPEC_CONFIG).unwrap();
        let dev: SimulationSettings = doc.deserialize_at(&JsonPath::root().key("dev")).unwrap();
        assert_eq!(dev.model, "@mecha10/simulation-models/rover");
        assert_eq!(dev.godot.as_ref().and_then(|g| g.viewport_width), Some(320));
        let production: SimulationSettings = doc
            .deserialize_at(&JsonPath::root().key("production"))
            .unwrap();
        assert_eq!(
            production.environment,
            "@mecha10/simulation-environments/basic_arena"
        );
        assert_eq!(
            production.godot.as_ref().and_then(|g| g.headless),
            Some(true)
        );
        assert_eq!(production.world_config(), WorldConfig::default());
    }

    #[test]
    fn unknown_setting_is_located_with_a_suggestion() {
        let doc = Document::parse("config.json", r#"{"dev": {"physics_rate": 50}}"#).unwrap();
        let error = doc
            .deserialize_at::<SimulationSettings>(&JsonPath::root().key("dev"))
            .unwrap_err();
        assert_eq!(
            error.to_string(),
            "config.json:1:10: dev.physics_rate: unknown field `physics_rate`; did you mean `physics_rate_hz`?"
        );
    }
}
