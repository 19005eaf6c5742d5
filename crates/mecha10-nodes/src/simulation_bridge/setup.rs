//! [`SimulationSetup`]: the project's simulation as files name it, loaded and checked.

use std::path::{Path, PathBuf};

use mecha10_core::config::{read_document, Environment};
use mecha10_jsonc::{Document, JsonPath};
use mecha10_sim::{RobotModel, SimError, SimulationSettings, World, WorldConfig};
use serde::Deserialize;

/// Where the simulation settings live, relative to the project.
pub const SIMULATION_CONFIG: &str = "configs/simulation/config.json";

/// `mecha10.json`'s `simulation` section, as far as the simulator reads it (the runtime
/// checks the section's shape when it loads the project).
#[derive(Debug, Default, Deserialize)]
struct ProjectSimulation {
    #[serde(default)]
    model: Option<String>,
    #[serde(default)]
    model_config: Option<PathBuf>,
    #[serde(default)]
    environment: Option<String>,
    #[serde(default)]
    environment_config: Option<PathBuf>,
}

/// A project's simulation: the active section of `configs/simulation/config.json`, and the
/// robot model and environment it names with their local overrides merged in.
///
/// Names and override files come from the settings section when it gives them, else from
/// `mecha10.json`'s `simulation` section, else the built-in `rover` in `basic_arena`.
#[derive(Debug, Clone)]
pub struct SimulationSetup {
    /// The active settings section (defaults when the file does not exist).
    pub settings: SimulationSettings,
    /// The robot.
    pub model: RobotModel,
    /// The world.
    pub environment: mecha10_sim::Environment,
    /// The project directory the files were read from.
    pub root: PathBuf,
}

impl SimulationSetup {
    /// Reads the simulation of the project in `root` for `environment`. Mistakes in any file
    /// are [`mecha10_jsonc::Error`]s naming file, line:column and field.
    pub fn load(root: &Path, environment: Environment) -> anyhow::Result<SimulationSetup> {
        let project = read_project_simulation(root)?;
        let (settings, given) = read_settings(root, environment)?;
        let model_name = given
            .model
            .then(|| settings.model.clone())
            .or(project.model)
            .unwrap_or_else(|| settings.model.clone());
        let environment_name = given
            .environment
            .then(|| settings.environment.clone())
            .or(project.environment)
            .unwrap_or_else(|| settings.environment.clone());
        let model_file = settings
            .model_config
            .clone()
            .map(PathBuf::from)
            .or(project.model_config);
        let environment_file = settings
            .environment_config
            .clone()
            .map(PathBuf::from)
            .or(project.environment_config);
        let model = match &model_file {
            Some(file) => RobotModel::with_overrides(&model_name, &read(root, file)?),
            None => RobotModel::builtin(&model_name),
        }
        .map_err(sim_error)?;
        let arena = match &environment_file {
            Some(file) => {
                mecha10_sim::Environment::with_overrides(&environment_name, &read(root, file)?)
            }
            None => mecha10_sim::Environment::builtin(&environment_name),
        }
        .map_err(sim_error)?;
        Ok(SimulationSetup {
            settings,
            model,
            environment: arena,
            root: root.to_path_buf(),
        })
    }

    /// The built-in rover in `basic_arena` with default settings (for tests and benchmarks).
    pub fn builtin() -> anyhow::Result<SimulationSetup> {
        Ok(SimulationSetup {
            settings: SimulationSettings::default(),
            model: RobotModel::builtin("rover").map_err(sim_error)?,
            environment: mecha10_sim::Environment::builtin("basic_arena").map_err(sim_error)?,
            root: PathBuf::from("."),
        })
    }

    /// A fresh world; `seed` overrides the settings' seed.
    pub fn world(&self, seed: Option<u64>) -> anyhow::Result<World> {
        let config = WorldConfig {
            seed: seed.unwrap_or(self.settings.seed),
            ..self.settings.world_config()
        };
        World::new(self.model.clone(), self.environment.clone(), config).map_err(sim_error)
    }
}

/// Which fields the settings section gave explicitly (the others are defaults).
struct Given {
    model: bool,
    environment: bool,
}

fn read_project_simulation(root: &Path) -> anyhow::Result<ProjectSimulation> {
    let file = Path::new("mecha10.json");
    if !root.join(file).is_file() {
        return Ok(ProjectSimulation::default());
    }
    let doc = read(root, file)?;
    let path = JsonPath::root().key("simulation");
    if doc.get(&path).is_none() {
        return Ok(ProjectSimulation::default());
    }
    Ok(doc.deserialize_at(&path)?)
}

fn read_settings(
    root: &Path,
    environment: Environment,
) -> anyhow::Result<(SimulationSettings, Given)> {
    let file = Path::new(SIMULATION_CONFIG);
    if !root.join(file).is_file() {
        let given = Given {
            model: false,
            environment: false,
        };
        return Ok((SimulationSettings::default(), given));
    }
    let doc: Document = read(root, file)?;
    mecha10_core::config::check_environment_sections(&doc).map_err(core_error)?;
    let section = JsonPath::root().key(environment.as_str());
    let settings: SimulationSettings = doc.deserialize_at(&section)?;
    let given = Given {
        model: doc.get(&section.clone().key("model")).is_some(),
        environment: doc.get(&section.key("environment")).is_some(),
    };
    Ok((settings, given))
}

/// Reads `relative` under `root`; a syntax error stays a [`mecha10_jsonc::Error`].
fn read(root: &Path, relative: &Path) -> anyhow::Result<Document> {
    read_document(root, relative).map_err(core_error)
}

fn core_error(e: mecha10_core::Error) -> anyhow::Error {
    match e {
        mecha10_core::Error::Config(file) => file.into(),
        other => other.into(),
    }
}

/// A simulator error as the error it stands for, so that file errors keep their location
/// and render with the offending line.
pub(crate) fn sim_error(e: SimError) -> anyhow::Error {
    match e {
        SimError::Config(file) => file.into(),
        other => other.into(),
    }
}
