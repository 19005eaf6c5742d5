//! The episodes of `mecha10 sim eval`: one headless batch per seed, run in parallel, each
//! `sim run --headless --seed S` of the same behavior and duration. Here, beside [`SimRun`],
//! so that the CLI runs them itself with the built-in actions and the node host
//! ([`SIM_EPISODES_FLAG`]) runs them with the project's own; the CLI sums them up.
//!
//! [`SimRun`]: crate::SimRun

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::Context as _;
use mecha10_core::config::Environment;
use mecha10_nodes::sim_batch::{self, BatchOptions, ExecutorSettings, RegisterActions, Speed};
use mecha10_nodes::simulation_bridge::SimulationSetup;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The node host's flag for [`EpisodePlan::run`]: it prints the episodes as JSON lines.
pub const SIM_EPISODES_FLAG: &str = "--sim-episodes";

/// What an evaluation's episodes are, as the CLI hands them to the node host.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodePlan {
    /// The project directory.
    pub root: PathBuf,
    /// Which config sections apply.
    pub environment: Environment,
    /// The behavior, `<behaviors_dir>/<NAME>.json`.
    pub behavior: String,
    /// Where the behavior is, instead of the executor's `behaviors_dir`: a file given by its
    /// path (another revision of a tree, say) is `<its directory>/<NAME>.json`.
    #[serde(default)]
    pub behaviors_dir: Option<PathBuf>,
    /// A file read instead of `configs/simulation/config.json` (absolute, or relative to
    /// `root`): another simulation configuration of the project.
    #[serde(default)]
    pub simulation_config: Option<PathBuf>,
    /// The first seed.
    pub start: u64,
    /// The seed after the last.
    pub end: u64,
    /// Simulated seconds per episode.
    pub duration_secs: f64,
    /// Render the camera.
    pub camera: bool,
    /// Episodes at once.
    pub jobs: usize,
}

/// One episode, as a line of `episodes.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Its seed.
    pub seed: u64,
    /// `null` without goals in the environment.
    pub success: Option<bool>,
    /// The first goal reached.
    pub goal: Option<usize>,
    /// Simulated seconds to it.
    pub time_to_goal_s: Option<f64>,
    /// Starts of contact.
    pub collisions: u64,
    /// Straight-line distance from the start to the end, m.
    pub displacement_m: f64,
    /// Path length driven, m.
    pub path_length_m: f64,
    /// Share of the arena's free cells covered.
    pub coverage: f64,
    /// The least gap between the footprint and a wall or object, m (0 once it touched).
    pub min_clearance_m: f64,
    /// Whether it ended touching something.
    pub final_in_contact: bool,
    /// Where it started.
    pub start_pose: mecha10_sim::Pose2,
    /// Where it ended.
    pub end_pose: mecha10_sim::Pose2,
    /// Physics steps.
    pub ticks: u64,
    /// Tree ticks.
    pub behavior_ticks: u64,
    /// The tree's completions.
    pub completions: Value,
    /// The report's trajectory hash.
    pub trajectory_hash: String,
    /// Wall-clock seconds it took.
    pub wall_s: f64,
    /// The path for the contact sheet: world `[x, y]` at least 10 cm apart, to the millimetre.
    pub path: Vec<[f64; 2]>,
    /// Where each collision began, world `[x, y]`, to the millimetre.
    pub collision_points: Vec<[f64; 2]>,
}

/// Path points kept for an episode's line at least this far apart, m.
const EPISODE_PATH_SPACING: f64 = 0.1;

fn millimetres((x, y): (f64, f64)) -> [f64; 2] {
    [(x * 1000.0).round() / 1000.0, (y * 1000.0).round() / 1000.0]
}

/// `path` with points at least [`EPISODE_PATH_SPACING`] apart, and its last, to the mm.
fn thin(path: &[(f64, f64)]) -> Vec<[f64; 2]> {
    let mut kept: Vec<(f64, f64)> = Vec::new();
    for &p in path {
        match kept.last() {
            Some(&(x, y)) if (p.0 - x).hypot(p.1 - y) < EPISODE_PATH_SPACING => {}
            _ => kept.push(p),
        }
    }
    if let (Some(&last), Some(&end)) = (kept.last(), path.last()) {
        if last != end {
            kept.push(end);
        }
    }
    kept.into_iter().map(millimetres).collect()
}

impl Episode {
    /// This episode as the contact sheet draws it, labelled `seed S`.
    pub fn trace(&self) -> mecha10_sim::Trace {
        mecha10_sim::Trace {
            path: self.path.iter().map(|&[x, y]| (x, y)).collect(),
            start: self.start_pose,
            end: self.end_pose,
            collisions: self.collision_points.iter().map(|&[x, y]| (x, y)).collect(),
            success: self.success,
            label: format!("seed {}", self.seed),
            notes: Vec::new(),
        }
    }
}

impl EpisodePlan {
    /// Runs every seed's episode, `jobs` at a time, each on a thread with a runtime of its
    /// own, with the built-in actions and those `actions` registers; the episodes in seed
    /// order, or the first error (with its seed).
    pub fn run(&self, actions: RegisterActions) -> anyhow::Result<Vec<Episode>> {
        let setup = SimulationSetup::load_with(
            &self.root,
            self.environment,
            self.simulation_config.as_deref(),
        )?;
        let executor = sim_batch::executor_settings(&self.root, self.environment)?;
        let count = self.end.saturating_sub(self.start) as usize;
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<anyhow::Result<Episode>>>> =
            Mutex::new((0..count).map(|_| None).collect());
        std::thread::scope(|scope| {
            for _ in 0..self.jobs.clamp(1, count.max(1)) {
                scope.spawn(|| loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    if index >= count {
                        break;
                    }
                    let seed = self.start + index as u64;
                    let episode = self.episode(&setup, &executor, actions, seed);
                    let failed = episode.is_err();
                    if let Ok(mut results) = results.lock() {
                        results[index] = Some(episode);
                    }
                    if failed {
                        // The others stop at their next episode.
                        next.store(count, Ordering::Relaxed);
                    }
                });
            }
        });
        let results = results
            .into_inner()
            .map_err(|_| anyhow::anyhow!("an episode's thread panicked"))?;
        let mut episodes = Vec::with_capacity(count);
        for (index, result) in results.into_iter().enumerate() {
            match result {
                Some(Ok(episode)) => episodes.push(episode),
                Some(Err(e)) => {
                    return Err(e.context(format!("episode {}", self.start + index as u64)))
                }
                // Not run: an error stopped the evaluation, and is reported above.
                None => {}
            }
        }
        anyhow::ensure!(
            episodes.len() == count,
            "the evaluation stopped before its last episode"
        );
        Ok(episodes)
    }

    fn episode(
        &self,
        setup: &SimulationSetup,
        executor: &ExecutorSettings,
        actions: RegisterActions,
        seed: u64,
    ) -> anyhow::Result<Episode> {
        let dir = self
            .behaviors_dir
            .clone()
            .unwrap_or_else(|| self.root.join(&executor.behaviors_dir));
        let tree = sim_batch::load_behavior(&dir, &self.behavior, Some(seed), actions)?;
        let options = BatchOptions {
            duration_secs: self.duration_secs,
            speed: Speed::Max,
            seed: Some(seed),
            tick_rate_hz: executor.tick_rate_hz,
            camera: self.camera,
            on_finish: executor.on_finish,
            ..BatchOptions::default()
        };
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .context("cannot start an episode's runtime")?;
        let run = runtime.block_on(sim_batch::run_batch(setup, tree, &options))?;
        let r = &run.report;
        let trace = run.trace();
        Ok(Episode {
            seed,
            success: r.success,
            goal: r.goal,
            time_to_goal_s: r.time_to_goal_s,
            collisions: r.collisions,
            displacement_m: r.start_pose.distance_to(&r.final_pose),
            path_length_m: r.distance_m,
            coverage: r.coverage,
            min_clearance_m: r.min_clearance_m,
            final_in_contact: r.final_in_contact,
            start_pose: r.start_pose,
            end_pose: r.final_pose,
            ticks: r.ticks,
            behavior_ticks: run.behavior_ticks,
            completions: serde_json::to_value(run.completions)?,
            trajectory_hash: r.trajectory_hash.clone(),
            wall_s: r.wall_seconds,
            path: thin(&trace.path),
            collision_points: trace.collisions.iter().copied().map(millimetres).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_episode_keeps_its_path_thinned_to_a_point_a_tenth_of_a_metre_and_its_end() {
        let path: Vec<(f64, f64)> = (0..=50).map(|i| (f64::from(i) * 0.02, 0.0)).collect();
        let kept = thin(&path);
        assert_eq!(kept.first(), Some(&[0.0, 0.0]));
        assert_eq!(kept.last(), Some(&[1.0, 0.0]));
        assert!(kept.len() <= 12, "{kept:?}");
        assert!(kept.windows(2).all(|w| w[1][0] - w[0][0] >= 0.0999));
        assert_eq!(millimetres((1.23456, -0.0004)), [1.235, -0.0]);
    }
}
