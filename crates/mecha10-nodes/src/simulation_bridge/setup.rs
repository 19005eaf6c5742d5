//! [`SimulationSetup`]: the project's simulation as files name it, loaded and checked.

use std::path::{Path, PathBuf};

use mecha10_core::config::{file_exists, read_document, Environment};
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
    /// are [`mecha10_jsonc::Error`]s naming file, line:column and field; a model, environment
    /// or override file that cannot be had is blamed on the field that names it.
    pub fn load(root: &Path, environment: Environment) -> anyhow::Result<SimulationSetup> {
        SimulationSetup::load_with(root, environment, None)
    }

    /// [`SimulationSetup::load`] with `settings_file` (relative to `root`, or absolute) read
    /// in place of `configs/simulation/config.json`: another configuration of the same
    /// project, as `mecha10 sim eval --compare-configs` compares. It must exist.
    pub fn load_with(
        root: &Path,
        environment: Environment,
        settings_file: Option<&Path>,
    ) -> anyhow::Result<SimulationSetup> {
        let files = SimulationFiles::read(root, environment, settings_file)?;
        let (settings, project) = (&files.settings, &files.project);
        // A name in `mecha10.json` that the settings override is not used here, but `build`
        // checks it, and a robot built from the project would meet it: refused here too,
        // rather than run silently with the settings' model.
        if let Some(name) = project.model.as_deref().filter(|_| files.given("model")) {
            RobotModel::builtin(name).map_err(|e| files.blame_project("model", sim_error(e)))?;
        }
        if let Some(name) = project
            .environment
            .as_deref()
            .filter(|_| files.given("environment"))
        {
            mecha10_sim::Environment::builtin(name)
                .map_err(|e| files.blame_project("environment", sim_error(e)))?;
        }
        let model_name = files
            .given("model")
            .then(|| settings.model.clone())
            .or(project.model.clone())
            .unwrap_or_else(|| settings.model.clone());
        let environment_name = files
            .given("environment")
            .then(|| settings.environment.clone())
            .or(project.environment.clone())
            .unwrap_or_else(|| settings.environment.clone());
        let model_file = settings
            .model_config
            .clone()
            .map(PathBuf::from)
            .or(project.model_config.clone());
        let environment_file = settings
            .environment_config
            .clone()
            .map(PathBuf::from)
            .or(project.environment_config.clone());
        let model = match &model_file {
            Some(file) => {
                let local = read(root, file).map_err(|e| files.blame("model_config", e))?;
                RobotModel::with_overrides(&model_name, &local)
            }
            None => RobotModel::builtin(&model_name),
        }
        .map_err(|e| files.blame("model", sim_error(e)))?;
        let arena = match &environment_file {
            Some(file) => {
                let local = read(root, file).map_err(|e| files.blame("environment_config", e))?;
                mecha10_sim::Environment::with_overrides(&environment_name, &local)
            }
            None => mecha10_sim::Environment::builtin(&environment_name),
        }
        .map_err(|e| files.blame("environment", sim_error(e)))?;
        Ok(SimulationSetup {
            settings: files.settings,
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

    /// A fresh world; `seed` overrides the settings' seed. The seed also varies what the
    /// environment's `randomize` section names (the spawn point, objects within bounds).
    pub fn world(&self, seed: Option<u64>) -> anyhow::Result<World> {
        let seed = seed.unwrap_or(self.settings.seed);
        let (environment, spawn) = self.environment.randomized(seed);
        let mut config = WorldConfig {
            seed,
            ..self.settings.world_config()
        };
        if let Some(spawn) = spawn {
            config.spawn_point = spawn;
        }
        World::new(self.model.clone(), environment, config).map_err(sim_error)
    }
}

/// The two files that say what is simulated, as read: `configs/simulation/config.json`'s
/// section and `mecha10.json`'s `simulation`, each kept for errors that point into it.
struct SimulationFiles {
    settings: SimulationSettings,
    settings_doc: Option<(Document, JsonPath)>,
    project: ProjectSimulation,
    project_doc: Option<(Document, JsonPath)>,
}

impl SimulationFiles {
    fn read(
        root: &Path,
        environment: Environment,
        settings_file: Option<&Path>,
    ) -> anyhow::Result<SimulationFiles> {
        let mut files = SimulationFiles {
            settings: SimulationSettings::default(),
            settings_doc: None,
            project: ProjectSimulation::default(),
            project_doc: None,
        };
        let project_file = Path::new("mecha10.json");
        if file_exists(root, project_file).map_err(core_error)? {
            let doc = read(root, project_file)?;
            let path = JsonPath::root().key("simulation");
            if doc.get(&path).is_some() {
                files.project = doc.deserialize_at(&path)?;
                files.project_doc = Some((doc, path));
            }
        }
        let given = settings_file.is_some();
        let settings_file = settings_file.unwrap_or(Path::new(SIMULATION_CONFIG));
        let exists = file_exists(root, settings_file).map_err(core_error)?;
        if given && !exists {
            anyhow::bail!("there is no simulation config {}", settings_file.display());
        }
        if exists {
            let doc = read(root, settings_file)?;
            mecha10_core::config::check_environment_sections(&doc).map_err(core_error)?;
            let section = JsonPath::root().key(environment.as_str());
            files.settings = doc.deserialize_at(&section)?;
            files.settings_doc = Some((doc, section));
        }
        Ok(files)
    }

    /// Whether the settings section sets `field` (else its default, or `mecha10.json`'s).
    fn given(&self, field: &str) -> bool {
        self.settings_doc
            .as_ref()
            .is_some_and(|(doc, section)| doc.get(&section.clone().key(field)).is_some())
    }

    /// `error` placed at `mecha10.json`'s `simulation.<field>`, unless it is located already.
    fn blame_project(&self, field: &str, error: anyhow::Error) -> anyhow::Error {
        match &self.project_doc {
            Some((doc, section)) if mecha10_core::config_error(&error).is_none() => {
                let path = section.clone().key(field);
                mecha10_jsonc::Error::at(doc, &path, format!("{error:#}"), None).into()
            }
            _ => error,
        }
    }

    /// `error` placed at the `field` that led to it, in whichever file set it, unless it is
    /// located already (a mistake inside the model's own file).
    fn blame(&self, field: &str, error: anyhow::Error) -> anyhow::Error {
        if mecha10_core::config_error(&error).is_some() {
            return error;
        }
        let origin = [&self.settings_doc, &self.project_doc]
            .into_iter()
            .flatten()
            .map(|(doc, section)| (doc, section.clone().key(field)))
            .find(|(doc, path)| doc.get(path).is_some());
        match origin {
            Some((doc, path)) => {
                mecha10_jsonc::Error::at(doc, &path, format!("{error:#}"), None).into()
            }
            None => error,
        }
    }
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
