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
    /// Path length, m.
    pub distance_m: f64,
    /// Share of the arena's cells covered.
    pub coverage: f64,
    /// Whether it ended touching something.
    pub final_in_contact: bool,
    /// Where it started.
    pub start_pose: Value,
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
}

impl EpisodePlan {
    /// Runs every seed's episode, `jobs` at a time, each on a thread with a runtime of its
    /// own, with the built-in actions and those `actions` registers; the episodes in seed
    /// order, or the first error (with its seed).
    pub fn run(&self, actions: RegisterActions) -> anyhow::Result<Vec<Episode>> {
        let setup = SimulationSetup::load(&self.root, self.environment)?;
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
        let dir = self.root.join(&executor.behaviors_dir);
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
        Ok(Episode {
            seed,
            success: r.success,
            goal: r.goal,
            time_to_goal_s: r.time_to_goal_s,
            collisions: r.collisions,
            distance_m: r.distance_m,
            coverage: r.coverage,
            final_in_contact: r.final_in_contact,
            start_pose: serde_json::to_value(r.start_pose)?,
            ticks: r.ticks,
            behavior_ticks: run.behavior_ticks,
            completions: serde_json::to_value(run.completions)?,
            trajectory_hash: r.trajectory_hash.clone(),
            wall_s: r.wall_seconds,
        })
    }
}
