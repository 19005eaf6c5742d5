//! The Mecha10 headless simulator: a differential-drive robot in a walled arena, with physics
//! on [`rapier2d`], sensors, a CPU camera and batch reports — a library that the
//! `simulation-bridge` node and `mecha10 sim run` drive step by step.
//!
//! - [`RobotModel`] and [`Environment`] are the robot and its world, loaded from the built-in
//!   `rover` and `basic_arena` with a local `model.json` / `environment.json` merged over them
//!   ([`RobotModel::load`], [`Environment::load`]); mistakes are reported by file, line:column
//!   and field.
//! - [`World`] steps them on simulated time at a fixed rate: [`World::step`] takes a
//!   [`Twist`](mecha10_core::messages::Twist) and says which outputs fell [`Due`]; then
//!   [`World::odometry`], [`World::obstacle_distance`], [`World::laser_scan`], [`World::imu`],
//!   [`World::state`] and [`World::render_camera`] read the sensors. Runs are deterministic
//!   for a given seed and rate: nothing reads the wall clock.
//! - [`Recorder`] gathers distance, collisions and coverage into a [`Report`], and draws the
//!   top-down trajectory picture.
//!
//! World coordinates are the floor plane seen from above: x, y in metres, heading
//! counter-clockwise from +x. Files use Godot's y-up axes: file `x` is world `x`, file `-z`
//! is world `y`, and the yaw about file `y` is the heading (see `docs/SIMULATION.md`).
//!
//! ```
//! use mecha10_core::messages::Twist;
//! use mecha10_sim::{Environment, Recorder, RobotModel, World, WorldConfig};
//!
//! let model = RobotModel::builtin("rover")?;
//! let arena = Environment::builtin("basic_arena")?;
//! let mut world = World::new(model, arena, WorldConfig::default())?;
//! let mut recorder = Recorder::new(&world);
//! let forward = Twist { linear: 0.5, angular: 0.0 };
//! for _ in 0..200 {
//!     let step = world.step(forward);
//!     recorder.record(&world);
//!     if step.due.scan {
//!         let scan = world.laser_scan();
//!         assert_eq!(scan.ranges.len(), 360);
//!     }
//! }
//! assert!((world.time() - 2.0).abs() < 1e-9);
//! assert!((world.pose().x - 0.94).abs() < 0.02, "{:?}", world.pose());
//! let report = recorder.report(&world, 0.01);
//! assert_eq!(report.collisions, 0);
//! # Ok::<(), mecha10_sim::SimError>(())
//! ```
#![warn(missing_docs, unreachable_pub)]

mod arena;
mod color;
mod environment;
mod environment_load;
mod error;
mod figure;
mod histogram;
mod loading;
mod model;
mod model_load;
mod randomize;
mod render;
mod report;
mod scene;
mod sensors;
mod settings;
mod trajectory;
mod world;

pub use crate::arena::{Arena, ArenaGoal, ArenaObject, ArenaShape};
pub use crate::color::{Color, ParseColorError};
pub use crate::environment::{
    file_to_world, file_yaw_to_heading, AmbientLight, Appearance, Dimensions, DirectionalLight,
    Environment, Goal, Lighting, ObjectKind, ObjectProperties, SceneObject, SpawnPoint,
};
pub use crate::error::{Result, SimError};
pub use crate::figure::image_to_png;
pub use crate::histogram::{bins, histogram_png};
pub use crate::model::{
    Camera, CameraProperties, ImuProperties, ImuSensor, Lidar, LidarProperties, Locomotion,
    LocomotionKind, ObstacleProperties, ObstacleSensor, PhysicalProperties, RobotModel, Sensors,
};
pub use crate::randomize::{ObjectBounds, Randomize, SpawnJitter, SplitMix64};
pub use crate::report::{Recorder, Report, DEFAULT_COVERAGE_CELL};
pub use crate::settings::{GodotSettings, SimulationSettings};
pub use crate::trajectory::{contact_sheet, trajectory_figure, Trace, CONTACT_SHEET_MAX};
pub use crate::world::{Due, Pose2, SimState, StepInfo, Velocity2, World, WorldConfig};
