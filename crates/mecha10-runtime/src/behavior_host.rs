//! The node host's behavior commands: behavior files checked and simulated with the project's
//! own actions.
//!
//! The `mecha10` binary knows only the built-in actions. A project's actions are registered
//! by its crates' `register_custom_behaviors` (see `mecha10_project::action_crates`), which
//! only a binary linking those crates can call: the node host. So when a behavior file does
//! not load with the built-ins alone and the project has such crates, `mecha10 build`,
//! `check`, `behavior validate`, `topology` and `sim run` build the node host and ask it:
//!
//! - `--validate-behaviors <DIR> [NAME|FILE...]`: prints a [`BehaviorCheck`] as JSON, each
//!   file with its mistakes rendered (the actions' own constructors check their configs);
//! - `--list-actions`: prints the names the project's crates register, as a JSON array;
//! - `--sim-run <JSON>`: runs [`SimRun`], as `mecha10 sim run` would with the built-ins.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use mecha10_behavior_runtime::{
    register_builtin_actions, validate_behaviors, NodeRegistry, ValidationReport,
};
use mecha10_core::bounded::Speed as SpeedFactor;
use mecha10_core::config::Environment;
use mecha10_nodes::sim_batch::{self, BatchOptions, Input, RegisterActions, Speed, Tap};
use mecha10_nodes::simulation_bridge::{SimulationBridgeConfig, SimulationSetup};
use serde::{Deserialize, Serialize};

/// The node host's flag that validates behavior files with the project's actions.
pub const VALIDATE_BEHAVIORS_FLAG: &str = "--validate-behaviors";
/// The node host's flag that lists the project's actions.
pub const LIST_ACTIONS_FLAG: &str = "--list-actions";
/// The node host's flag that runs a simulation with the project's actions.
pub const SIM_RUN_FLAG: &str = "--sim-run";

/// Behavior files checked: what `--validate-behaviors` prints, and what the CLI prints
/// whether it checked the files itself or through the node host.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BehaviorCheck {
    /// Every file checked, in the order asked.
    pub files: Vec<CheckedFile>,
}

/// One file of a [`BehaviorCheck`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckedFile {
    /// The file, as the checker was told it.
    pub path: PathBuf,
    /// Its mistakes, each rendered with file, line:column, the line and a caret; empty when
    /// it loads.
    pub errors: Vec<String>,
}

impl BehaviorCheck {
    /// The report of a validation, its errors rendered.
    pub fn of(report: &ValidationReport) -> BehaviorCheck {
        let files = report
            .files
            .iter()
            .map(|f| CheckedFile {
                path: f.path.clone(),
                errors: f.errors.iter().map(|e| e.render()).collect(),
            })
            .collect();
        BehaviorCheck { files }
    }

    /// Whether every file loads.
    pub fn is_ok(&self) -> bool {
        self.files.iter().all(|f| f.errors.is_empty())
    }

    /// How many mistakes there are in all.
    pub fn error_count(&self) -> usize {
        self.files.iter().map(|f| f.errors.len()).sum()
    }

    /// `3 behavior files valid`, or `2 errors in 1 of 3 behavior files`.
    pub fn summary(&self) -> String {
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        let bad = self.files.iter().filter(|f| !f.errors.is_empty()).count();
        let errors = self.error_count();
        match (self.files.len(), bad) {
            (0, _) => "no behavior files to validate".to_string(),
            (n, 0) => format!("{n} behavior file{} valid", plural(n)),
            (n, bad) => format!(
                "{errors} error{} in {bad} of {n} behavior file{}",
                plural(errors),
                plural(n)
            ),
        }
    }
}

/// The names that `actions` registers beyond the built-ins, sorted.
pub fn project_action_names(actions: RegisterActions) -> Vec<String> {
    let mut builtins = NodeRegistry::new();
    register_builtin_actions(&mut builtins);
    let mut registry = NodeRegistry::new();
    actions(&mut registry);
    registry
        .names()
        .filter(|n| !builtins.contains(n))
        .map(str::to_owned)
        .collect()
}

/// What the node host does with its behavior flags; `None` when `args` asks for none of them.
pub(crate) fn behavior_main(actions: RegisterActions, args: &[String]) -> Option<ExitCode> {
    let (flag, rest) = args.split_first()?;
    let code = match flag.as_str() {
        VALIDATE_BEHAVIORS_FLAG => {
            let Some((dir, targets)) = rest.split_first() else {
                eprintln!("mecha10: usage: {VALIDATE_BEHAVIORS_FLAG} <DIR> [NAME|FILE...]");
                return Some(ExitCode::from(2));
            };
            let loader = sim_batch::behavior_loader_with(dir, actions);
            let targets: Vec<&str> = targets.iter().map(String::as_str).collect();
            let check = BehaviorCheck::of(&validate_behaviors(&loader, &targets));
            print_json(&check)
        }
        LIST_ACTIONS_FLAG if rest.is_empty() => print_json(&project_action_names(actions)),
        SIM_RUN_FLAG if rest.len() == 1 => match serde_json::from_str::<SimRun>(&rest[0]) {
            Ok(run) => match run.run(actions) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("mecha10: {e:#}");
                    ExitCode::from(1)
                }
            },
            Err(e) => {
                eprintln!("mecha10: {SIM_RUN_FLAG}: not a simulation request: {e}");
                ExitCode::from(2)
            }
        },
        crate::SIM_EPISODES_FLAG if rest.len() == 1 => {
            match serde_json::from_str::<crate::EpisodePlan>(&rest[0]) {
                Ok(plan) => match plan.run(actions) {
                    Ok(episodes) => {
                        for episode in &episodes {
                            match serde_json::to_string(episode) {
                                Ok(line) => println!("{line}"),
                                Err(e) => {
                                    eprintln!("mecha10: cannot encode an episode: {e}");
                                    return Some(ExitCode::from(1));
                                }
                            }
                        }
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("mecha10: {e:#}");
                        ExitCode::from(1)
                    }
                },
                Err(e) => {
                    eprintln!(
                        "mecha10: {}: not an evaluation's episodes: {e}",
                        crate::SIM_EPISODES_FLAG
                    );
                    ExitCode::from(2)
                }
            }
        }
        LIST_ACTIONS_FLAG | SIM_RUN_FLAG | crate::SIM_EPISODES_FLAG => {
            eprintln!(
                "mecha10: usage: {LIST_ACTIONS_FLAG} | {SIM_RUN_FLAG} <JSON> | {} <JSON>",
                crate::SIM_EPISODES_FLAG
            );
            ExitCode::from(2)
        }
        _ => return None,
    };
    Some(code)
}

fn print_json<T: Serialize>(value: &T) -> ExitCode {
    match serde_json::to_string(value) {
        Ok(text) => {
            println!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("mecha10: cannot encode the answer: {e}");
            ExitCode::from(1)
        }
    }
}

/// One `mecha10 sim run`, everything the command line said, so that the CLI can run it
/// itself or hand it to the node host (`--sim-run`) when the tree needs the project's
/// actions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimRun {
    /// The project directory.
    pub root: PathBuf,
    /// Which config sections apply.
    pub environment: Environment,
    /// The behavior, `<behaviors_dir>/<NAME>.json`.
    pub behavior: String,
    /// A batch on a simulated clock instead of live.
    pub headless: bool,
    /// Simulated seconds to run (live: stop after this long).
    pub duration_secs: Option<f64>,
    /// Headless: simulated seconds per wall-clock second; `None` is as fast as possible.
    pub speed: Option<f64>,
    /// Noise seed of the world and of seedless `wander`s.
    pub seed: Option<u64>,
    /// Headless: write the JSON report here instead of stdout.
    pub report: Option<PathBuf>,
    /// Headless: draw the run here (PNG).
    pub trajectory: Option<PathBuf>,
    /// Render the camera.
    pub camera: bool,
}

/// What `mecha10 sim run` can add to a [`SimRun`] in its own process, which the node host
/// is not handed: a re-simulation's inputs and a recording's tap.
#[derive(Default)]
pub struct SimExtras<'a> {
    /// Recorded commands to feed on the simulated clock instead of ticking a tree
    /// (`--inputs`): the run is then a batch, and no behavior is loaded.
    pub inputs: Option<&'a [Input]>,
    /// Sees every message of the run (`--record`).
    pub tap: Option<&'a mut dyn Tap>,
}

impl SimRun {
    /// Runs it with the built-in actions and those that `actions` registers. A behavior that
    /// does not load is a [`mecha10_behavior_runtime::LoadError`] in the error's chain.
    pub fn run(&self, actions: RegisterActions) -> anyhow::Result<()> {
        self.run_with(actions, SimExtras::default())
    }

    /// [`SimRun::run`], with `extras`.
    pub fn run_with(&self, actions: RegisterActions, extras: SimExtras<'_>) -> anyhow::Result<()> {
        let root = self.root.as_path();
        let setup = SimulationSetup::load(root, self.environment)?;
        let executor = sim_batch::executor_settings(root, self.environment)?;
        let tick_rate_hz = executor.tick_rate_hz;
        let behaviors_dir = root.join(&executor.behaviors_dir);
        // The seed the report gives also seeds the wanders, so a report's run repeats: the
        // simulation's `seed` (0 unless set) when none is given.
        let seed = self.seed.unwrap_or(setup.settings.seed);
        let tree = match extras.inputs {
            Some(_) => None,
            None => Some(sim_batch::load_behavior(
                &behaviors_dir,
                &self.behavior,
                Some(seed),
                actions,
            )?),
        };
        let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
        if !self.headless && extras.inputs.is_none() {
            crate::init_logging();
            let mut setup = setup;
            if let Some(seed) = self.seed {
                setup.settings.seed = seed;
            }
            let bridge = SimulationBridgeConfig {
                real_time_factor: Some(SpeedFactor::literal(1.0)),
                camera: self.camera,
                ..SimulationBridgeConfig::default()
            };
            eprintln!(
                "mecha10: simulating `{}` live at {tick_rate_hz} Hz; Ctrl-C stops",
                self.behavior
            );
            let duration = self.duration_secs.map(std::time::Duration::from_secs_f64);
            return runtime.block_on(sim_batch::run_live(
                setup,
                bridge,
                tree,
                tick_rate_hz,
                executor.on_finish,
                duration,
                extras.tap,
            ));
        }
        let options = BatchOptions {
            duration_secs: self.duration_secs.unwrap_or(0.0),
            speed: self.speed.map_or(Speed::Max, Speed::Factor),
            seed: self.seed,
            tick_rate_hz,
            camera: self.camera,
            on_finish: executor.on_finish,
            ..BatchOptions::default()
        };
        let run = runtime.block_on(sim_batch::run_batch_with(
            &setup,
            tree,
            &options,
            extras.inputs.unwrap_or_default(),
            extras.tap,
        ))?;
        let text = serde_json::to_string_pretty(&run.report_json())?;
        match &self.report {
            Some(file) => write_report(file, &text)?,
            None => println!("{text}"),
        }
        if let Some(file) = &self.trajectory {
            run.write_trajectory_png(file)?;
        }
        Ok(())
    }
}

fn write_report(file: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(file, format!("{text}\n"))
        .with_context(|| format!("cannot write the report to {}", file.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use mecha10_behavior_runtime::{BehaviorNode, BoxedBehavior, NodeStatus};
    use mecha10_core::Context;

    struct Nod;

    #[async_trait::async_trait]
    impl BehaviorNode for Nod {
        async fn tick(&mut self, _ctx: &Context) -> anyhow::Result<NodeStatus> {
            Ok(NodeStatus::Success)
        }
    }

    fn nod_actions(registry: &mut NodeRegistry) {
        registry.register(
            "nod",
            |config: serde_json::Value| -> anyhow::Result<BoxedBehavior> {
                anyhow::ensure!(config.get("times").is_none(), "nod takes no `times`");
                Ok(Box::new(Nod))
            },
        );
    }

    #[test]
    fn the_check_goes_over_the_wire_unchanged() {
        let check = BehaviorCheck {
            files: vec![
                CheckedFile {
                    path: "behaviors/a.json".into(),
                    errors: vec![],
                },
                CheckedFile {
                    path: "behaviors/b.json".into(),
                    errors: vec!["behaviors/b.json:1:2: root: wrong".into()],
                },
            ],
        };
        let wire = serde_json::to_string(&check).unwrap();
        assert_eq!(
            wire,
            r#"{"files":[{"path":"behaviors/a.json","errors":[]},{"path":"behaviors/b.json","errors":["behaviors/b.json:1:2: root: wrong"]}]}"#
        );
        assert_eq!(serde_json::from_str::<BehaviorCheck>(&wire).unwrap(), check);
        assert_eq!(check.summary(), "1 error in 1 of 2 behavior files");
        assert!(!check.is_ok());
    }

    #[test]
    fn the_project_actions_are_listed_without_the_builtins() {
        assert_eq!(project_action_names(nod_actions), ["nod"]);
        assert!(project_action_names(sim_batch::no_project_actions).is_empty());
    }

    #[test]
    fn validation_uses_the_project_actions_and_their_constructors() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("good.json"),
            r#"{"root": {"type": "sequence", "children": [{"type": "node", "node": "nod"}, {"type": "node", "node": "idle"}]}}"#,
        )
        .unwrap();
        std::fs::write(
            dir.path().join("bad.json"),
            "{\"root\": {\"type\": \"sequence\", \"children\": [\n  {\"type\": \"node\", \"node\": \"nod\", \"config\": {\"times\": 2}},\n  {\"type\": \"node\", \"node\": \"nodd\"}\n]}}",
        )
        .unwrap();
        let loader = sim_batch::behavior_loader_with(dir.path(), nod_actions);
        let check = BehaviorCheck::of(&validate_behaviors(&loader, &[]));
        assert_eq!(check.files.len(), 2);
        let bad = &check.files[0];
        assert!(bad.path.ends_with("bad.json"));
        assert_eq!(bad.errors.len(), 2, "{:?}", bad.errors);
        assert!(
            bad.errors[0].contains(":2:45: root.children[0].config: action `nod` rejected its config: nod takes no `times`"),
            "{}",
            bad.errors[0]
        );
        assert!(
            bad.errors[1].contains(
                ":3:28: root.children[1].node: unknown action `nodd`; did you mean `nod`?"
            ),
            "{}",
            bad.errors[1]
        );
        assert!(check.files[1].errors.is_empty(), "{:?}", check.files[1]);
    }
}
