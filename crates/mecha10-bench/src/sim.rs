//! `sim`: how much faster than real time the headless simulator runs, in one run.
//!
//! The world is `basic_arena` with the README's red box and two more obstacles; the rover is
//! driven by a small reactive controller (forward, turning away when the obstacle sensor
//! reads under 0.6 m) so that it sweeps the arena and bumps into things as a behavior would.
//! Physics runs at 100 Hz, the 360-ray lidar at 10 Hz, the obstacle sensor at 20 Hz, the
//! IMU at 100 Hz, odometry at 50 Hz and the state at 10 Hz; every reading that falls due is
//! produced, and a [`Recorder`] tracks distance and coverage as `mecha10 sim run` does.
//!
//! Two configurations: the camera off, and a 320×240 camera at 10 Hz. Each figure is the
//! median of [`RUNS`] runs of [`SIM_SECONDS`] simulated seconds, on one thread. Also
//! reported: the median cost of one physics step, one lidar scan and one camera frame.
//!
//! `with_behavior_tree`: the same two configurations through the batch runner of
//! `mecha10 sim run --headless` (`mecha10_nodes::sim_batch`), with the README's
//! `idle_wander` tree ticking at 10 Hz instead of the controller: every due reading is
//! published on the in-process bus (the camera as raw frames), the tree reads and commands
//! through it, on a simulated clock advanced step by step.
//!
//! `eval`: `mecha10 sim eval`'s episode runner ([`mecha10_runtime::EpisodePlan`]), 100
//! seeds × 120 simulated seconds of the template's `idle_wander` (seeded by each episode)
//! in `basic_arena`, with the camera off and at 10 Hz, on 1 and on 2 jobs: the wall time of
//! the whole evaluation, the median of [`EVAL_RUNS`].

use std::time::Instant;

use anyhow::{Context as _, Result};
use mecha10_core::messages::{Image, Twist};
use mecha10_jsonc::Document;
use mecha10_sim::{Environment, Recorder, RobotModel, World, WorldConfig};
use serde_json::{json, Value};

/// Runs per figure; the median is reported.
pub const RUNS: usize = 5;
/// Simulated seconds per run.
pub const SIM_SECONDS: f64 = 120.0;
/// Targets from the simulation issue: real-time factors with the camera off and on.
pub const TARGET_CAMERA_OFF: f64 = 1000.0;
/// See [`TARGET_CAMERA_OFF`].
pub const TARGET_CAMERA_ON: f64 = 200.0;
/// The evaluation issue's target for the camera on with the tree ticking (issue 22, item 3).
pub const TARGET_TREE_CAMERA_ON: f64 = 500.0;

const ARENA: &str = r##"{
  "objects": [
    {"type": "box", "position": [3, 0.5, 3], "scale": [2, 2, 2], "properties": {"color": "#FF0000"}},
    {"type": "box", "position": [-2.5, 0.5, 1.5], "rotation": [0, 30, 0], "properties": {"color": "#2CA02C"}},
    {"type": "cylinder", "position": [1, 0.5, -3], "scale": [0.8, 1, 0.8], "properties": {"color": "#1F77B4"}}
  ]
}"##;

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

fn world(camera: bool, seed: u64) -> Result<World> {
    let mut model = RobotModel::builtin("rover")?;
    for c in &mut model.sensors.cameras {
        c.enabled = camera;
        c.properties.resolution = [320, 240];
        c.properties.rate_hz = 10.0;
    }
    model.sensors.lidar.properties.rays = 360;
    model.sensors.lidar.properties.rate_hz = 10.0;
    let env = Environment::with_overrides(
        "basic_arena",
        &Document::parse("bench/environment.json", ARENA)?,
    )?;
    let config = WorldConfig {
        physics_hz: 100.0,
        seed,
        ..WorldConfig::default()
    };
    Ok(World::new(model, env, config)?)
}

/// What one run measured.
struct RunResult {
    real_time_factor: f64,
    collisions: u64,
    coverage: f64,
    frames: u64,
    scans: u64,
}

/// One run of [`SIM_SECONDS`] as fast as it goes.
fn run_once(camera: bool, seed: u64) -> Result<RunResult> {
    let mut world = world(camera, seed)?;
    let mut recorder = Recorder::new(&world);
    let mut image = Image::default();
    let ticks = (SIM_SECONDS * world.config().physics_hz).round() as u64;
    let (mut frames, mut scans) = (0u64, 0u64);
    let mut cmd = Twist {
        linear: 0.4,
        angular: 0.0,
    };
    let mut checksum = 0.0f64;
    let start = Instant::now();
    for _ in 0..ticks {
        let step = world.step(cmd);
        recorder.record(&world);
        let due = step.due;
        if due.odometry {
            checksum += world.odometry().x;
        }
        if due.state {
            checksum += world.state().pose.y;
        }
        if due.imu {
            checksum += world.imu().yaw;
        }
        if due.scan {
            checksum += f64::from(world.laser_scan().ranges[0]);
            scans += 1;
        }
        if due.camera && world.render_camera_into(&mut image) {
            checksum += f64::from(image.data[image.data.len() / 2]);
            frames += 1;
        }
        if due.obstacle {
            let ahead = world.obstacle_distance().distance;
            let t = step.time;
            cmd = if ahead < 0.6 {
                Twist {
                    linear: -0.1,
                    angular: 1.2,
                }
            } else {
                Twist {
                    linear: 0.45,
                    angular: 0.4 * (t * 0.3).sin(),
                }
            };
        }
    }
    let wall = start.elapsed().as_secs_f64();
    std::hint::black_box(checksum);
    let report = recorder.report(&world, wall);
    Ok(RunResult {
        real_time_factor: report.real_time_factor,
        collisions: report.collisions,
        coverage: report.coverage,
        frames,
        scans,
    })
}

fn configuration(camera: bool) -> Result<Value> {
    let runs = (0..RUNS)
        .map(|i| run_once(camera, i as u64))
        .collect::<Result<Vec<_>>>()
        .with_context(|| {
            format!(
                "simulating with the camera {}",
                if camera { "on" } else { "off" }
            )
        })?;
    let factors: Vec<f64> = runs.iter().map(|r| r.real_time_factor).collect();
    let first = &runs[0];
    Ok(json!({
        "real_time_factor_median": median(factors.clone()),
        "real_time_factor_runs": factors,
        "sim_seconds_per_run": SIM_SECONDS,
        "camera": if camera { json!({"resolution": [320, 240], "rate_hz": 10.0}) } else { Value::Null },
        "frames_per_run": first.frames,
        "scans_per_run": first.scans,
        "collisions_first_run": first.collisions,
        "coverage_first_run": first.coverage,
        "target": if camera { TARGET_CAMERA_ON } else { TARGET_CAMERA_OFF },
    }))
}

/// Median microseconds per call of `f`, over [`RUNS`] batches of `n` calls.
fn micros(n: u32, mut f: impl FnMut()) -> f64 {
    let runs = (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..n {
                f();
            }
            start.elapsed().as_secs_f64() * 1e6 / f64::from(n)
        })
        .collect();
    median(runs)
}

fn parts() -> Result<Value> {
    let mut w = world(true, 0)?;
    let cmd = Twist {
        linear: 0.3,
        angular: 0.2,
    };
    let step_us = micros(2000, || {
        w.step(cmd);
    });
    let scan_us = micros(200, || {
        std::hint::black_box(w.laser_scan());
    });
    let mut image = Image::default();
    let frame_us = micros(50, || {
        w.render_camera_into(&mut image);
    });
    Ok(json!({
        "physics_step_us": step_us,
        "lidar_scan_360_us": scan_us,
        "camera_frame_320x240_us": frame_us,
    }))
}

/// The README's `idle_wander`, seeded so that runs repeat.
const IDLE_WANDER: &str = r#"{
  "name": "idle_wander",
  "root": {"type": "node", "node": "wander", "config": {
    "topic": "/motor/cmd_vel", "linear_speed": 0.3, "angular_speed": 0.5,
    "change_interval_secs": 3.0, "seed": 1}}
}"#;

/// Real-time factor of [`SIM_SECONDS`] through the batch runner with `idle_wander` ticking.
fn batch_once(camera: bool, seed: u64, runtime: &tokio::runtime::Runtime) -> Result<(f64, u64)> {
    use mecha10_nodes::sim_batch::{behavior_loader, run_batch, BatchOptions, Speed};
    use mecha10_nodes::simulation_bridge::SimulationSetup;
    let w = world(camera, seed)?;
    let setup = SimulationSetup {
        settings: mecha10_sim::SimulationSettings::default(),
        model: w.model().clone(),
        environment: w.environment().clone(),
        root: ".".into(),
    };
    let tree = behavior_loader(".").load_tree_from_str("idle_wander.json", IDLE_WANDER)?;
    let options = BatchOptions {
        duration_secs: SIM_SECONDS,
        speed: Speed::Max,
        seed: Some(seed),
        tick_rate_hz: 10.0,
        camera,
        ..BatchOptions::default()
    };
    let run = runtime.block_on(run_batch(&setup, tree, &options))?;
    Ok((run.report.real_time_factor, run.behavior_ticks))
}

fn with_behavior_tree() -> Result<Value> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut out = serde_json::Map::new();
    for camera in [false, true] {
        let runs = (0..RUNS)
            .map(|i| batch_once(camera, i as u64, &runtime))
            .collect::<Result<Vec<_>>>()
            .context("batch with idle_wander")?;
        let factors: Vec<f64> = runs.iter().map(|r| r.0).collect();
        out.insert(
            if camera { "camera_on" } else { "camera_off" }.into(),
            json!({
                "real_time_factor_median": median(factors.clone()),
                "real_time_factor_runs": factors,
                "behavior_ticks_per_run": runs[0].1,
                "target": if camera { TARGET_TREE_CAMERA_ON } else { TARGET_CAMERA_OFF },
            }),
        );
    }
    out.insert("behavior".into(), json!("idle_wander at 10 Hz"));
    Ok(Value::Object(out))
}

/// Evaluations per `eval` figure; the median is reported.
pub const EVAL_RUNS: usize = 3;
/// Episodes of one evaluation.
pub const EVAL_SEEDS: u64 = 100;
/// The issue's targets for an evaluation's wall time, s: camera off, and on.
pub const EVAL_TARGET_CAMERA_OFF_S: f64 = 15.0;
/// See [`EVAL_TARGET_CAMERA_OFF_S`].
pub const EVAL_TARGET_CAMERA_ON_S: f64 = 60.0;

/// The template's `idle_wander`, with no seed of its own: each episode seeds it.
const TEMPLATE_IDLE_WANDER: &str = r#"{
  "name": "idle_wander",
  "root": {"type": "node", "node": "wander", "config": {
    "topic": "/motor/cmd_vel", "linear_speed": 0.3, "angular_speed": 0.5,
    "change_interval_secs": 3.0}}
}"#;

/// 100 seeds × 120 s through the evaluation's episode runner, camera off and on, 1 and 2
/// jobs, in a project of its own (no config files: the defaults, the tree at 10 Hz).
fn eval() -> Result<Value> {
    let project = tempfile::tempdir()?;
    std::fs::create_dir_all(project.path().join("behaviors"))?;
    std::fs::write(
        project.path().join("behaviors/idle_wander.json"),
        TEMPLATE_IDLE_WANDER,
    )?;
    let mut out = serde_json::Map::new();
    let mut meets = true;
    for camera in [false, true] {
        let mut by_jobs = serde_json::Map::new();
        let mut medians = Vec::new();
        for jobs in [1usize, 2] {
            let plan = mecha10_runtime::EpisodePlan {
                root: project.path().to_owned(),
                environment: mecha10_core::config::Environment::Dev,
                behavior: "idle_wander".into(),
                behaviors_dir: None,
                simulation_config: None,
                start: 0,
                end: EVAL_SEEDS,
                duration_secs: SIM_SECONDS,
                camera,
                jobs,
            };
            let mut walls = Vec::new();
            let mut collisions = 0;
            for _ in 0..EVAL_RUNS {
                let started = Instant::now();
                let episodes = plan.run(mecha10_nodes::sim_batch::no_project_actions)?;
                walls.push(started.elapsed().as_secs_f64());
                collisions = episodes.iter().map(|e| e.collisions).sum::<u64>();
            }
            let wall = median(walls.clone());
            medians.push(wall);
            by_jobs.insert(
                format!("jobs_{jobs}"),
                json!({
                    "wall_s_median": wall,
                    "wall_s_runs": walls,
                    "real_time_factor": SIM_SECONDS * EVAL_SEEDS as f64 / wall,
                    "collisions_total": collisions,
                }),
            );
        }
        let target = if camera {
            EVAL_TARGET_CAMERA_ON_S
        } else {
            EVAL_TARGET_CAMERA_OFF_S
        };
        let best = medians.iter().copied().fold(f64::INFINITY, f64::min);
        meets &= best <= target;
        by_jobs.insert("scaling_1_to_2".into(), json!(medians[0] / medians[1]));
        by_jobs.insert("target_wall_s".into(), json!(target));
        out.insert(
            if camera { "camera_on" } else { "camera_off" }.into(),
            Value::Object(by_jobs),
        );
    }
    out.insert(
        "episodes".into(),
        json!(format!(
            "{EVAL_SEEDS} seeds x {SIM_SECONDS} s, idle_wander at 10 Hz"
        )),
    );
    out.insert("meets_targets".into(), json!(meets));
    Ok(Value::Object(out))
}

/// Runs the benchmark and returns its figures.
pub fn run() -> Result<Value> {
    let parts = parts()?;
    let off = configuration(false)?;
    let on = configuration(true)?;
    let tree = with_behavior_tree()?;
    let eval = eval()?;
    let meets = |v: &Value| {
        let (Some(f), Some(t)) = (v["real_time_factor_median"].as_f64(), v["target"].as_f64())
        else {
            return false;
        };
        f >= t
    };
    Ok(json!({
        "benchmark": "sim",
        "physics_hz": 100.0,
        "lidar": {"rays": 360, "rate_hz": 10.0},
        "runs": RUNS,
        "camera_off": off,
        "camera_on": on,
        "with_behavior_tree": tree,
        "parts": parts,
        "eval": eval,
        "meets_targets": meets(&off) && meets(&on)
            && meets(&tree["camera_off"]) && meets(&tree["camera_on"])
            && eval["meets_targets"] == true,
    }))
}
