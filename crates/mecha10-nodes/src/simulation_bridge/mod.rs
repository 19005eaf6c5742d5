//! `@mecha10/simulation-bridge`: the built-in simulator on the bus.
//!
//! It loads the project's simulation ([`SimulationSetup`]: `configs/simulation/config.json`'s
//! active section, the model and environment named there or in `mecha10.json`, their local
//! overrides), then steps the world at its physics rate (100 Hz by default) paced by the
//! node's clock: real time unless `real_time_factor` says otherwise. Each step applies the
//! latest `/motor/cmd_vel` — or zero once none has come for `command_timeout_secs` (0.5 s),
//! so a stalled controller cannot leave the rover driving — and publishes `/odom`,
//! `/sensors/obstacle`, `/scan`, `/imu`, `/sim/state` and `/camera/rgb` (raw image frames) at
//! their rates. Message timestamps are simulated time. Every `log_pose_secs` it logs
//! `pose x=.. y=.. theta=.. collisions=..`.
//!
//! It honours the e-stop on `/teleop/estop` itself, as a real robot's motor driver does, so
//! that the e-stop holds the simulated rover in a mode without `@mecha10/teleop` too:
//! `{"engaged": true}` makes every step from the next one on apply zero, whatever
//! `/motor/cmd_vel` says (the rover stops within the model's acceleration limits), until
//! `{"engaged": false}`. A release forgets the last command: the rover moves again only on a
//! `/motor/cmd_vel` received after it.

mod bridge;
mod setup;
#[cfg(test)]
mod tests;

use std::path::Path;
use std::time::Duration;

use mecha10_core::bounded::{Seconds, Speed};
use mecha10_core::config::Environment;
use mecha10_core::messages::topics;
use mecha10_core::prelude::*;

pub(crate) use self::bridge::Bridge;
pub use self::setup::{SimulationSetup, SIMULATION_CONFIG};

/// If the node falls this far behind its schedule on the wall clock, it stops trying to
/// catch up (which would run the world in bursts) and carries on from now.
const MAX_LAG: Duration = Duration::from_millis(250);

/// Config of the simulation bridge (`configs/nodes/@mecha10/simulation-bridge/config.json`,
/// optional). What is simulated comes from `configs/simulation/config.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationBridgeConfig {
    /// Simulated seconds per wall-clock second, 0.01 to 1000; `0` runs as fast as it can.
    /// Default: the simulation settings' `speed` (1, real time).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub real_time_factor: Option<Speed>,
    /// Whether to render and publish `/camera/rgb`; default true.
    pub camera: bool,
    /// Simulated seconds without a new `/motor/cmd_vel` after which the rover is stopped;
    /// default 0.5.
    pub command_timeout_secs: Seconds,
    /// Simulated seconds between `pose x=.. y=..` log lines; default 2, `0` for none.
    pub log_pose_secs: Seconds,
    /// Where the outputs go and the commands and the e-stop come from; default
    /// [`SimulationBridge::default_topics`](NodeImpl::default_topics).
    pub topics: TopicsConfig,
}

/// The bridge's topics by name: `publishes` odom, obstacle, scan, imu, state, camera;
/// `subscribes` cmd_vel, estop.
fn bridge_topics() -> TopicsConfig {
    TopicsConfig::new(
        &[
            ("odom", topics::ODOM),
            ("obstacle", topics::OBSTACLE),
            ("scan", topics::SCAN),
            ("imu", topics::IMU),
            ("state", topics::SIM_STATE),
            ("camera", topics::CAMERA_RGB),
            ("arena", topics::SIM_ARENA),
        ],
        &[
            ("cmd_vel", topics::CMD_VEL),
            ("estop", topics::TELEOP_ESTOP),
        ],
    )
}

impl Default for SimulationBridgeConfig {
    fn default() -> Self {
        SimulationBridgeConfig {
            real_time_factor: None,
            camera: true,
            command_timeout_secs: Seconds::literal(0.5),
            log_pose_secs: Seconds::literal(2.0),
            topics: bridge_topics(),
        }
    }
}

/// Runs the simulator and bridges it to the bus.
#[derive(Debug, Node)]
#[node(name = "simulation-bridge")]
pub struct SimulationBridge {
    config: SimulationBridgeConfig,
    setup: SimulationSetup,
}

impl SimulationBridge {
    /// A bridge for an already loaded simulation (`init` loads the project's from the
    /// current directory). Every number was checked against its range when it was read.
    pub fn with_setup(
        config: SimulationBridgeConfig,
        setup: SimulationSetup,
    ) -> anyhow::Result<SimulationBridge> {
        Ok(SimulationBridge { config, setup })
    }

    /// Simulated seconds per wall-clock second; 0 for as fast as possible.
    pub fn real_time_factor(&self) -> f64 {
        self.config
            .real_time_factor
            .unwrap_or(self.setup.settings.speed)
            .get()
    }
}

impl crate::framework::FrameworkNodeImpl for SimulationBridge {
    const DESCRIPTION: &'static str =
        "runs the built-in simulator: /motor/cmd_vel and /teleop/estop in; /odom, /scan, /camera/rgb, ... out";

    fn config_file() -> serde_json::Value {
        crate::framework::both_environments(SimulationBridgeConfig::default())
    }

    fn preflight(root: &Path, environment: Environment, _config: &Self::Config) -> Result<()> {
        SimulationSetup::load(root, environment)?.world(None)?;
        Ok(())
    }
}

#[async_trait]
impl NodeImpl for SimulationBridge {
    type Config = SimulationBridgeConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        let root = crate::project_root();
        let environment = mecha10_core::config::Environment::from_env()?;
        let setup = SimulationSetup::load(&root, environment)?;
        SimulationBridge::with_setup(config, setup)
    }

    fn default_topics() -> TopicsConfig {
        bridge_topics()
    }

    async fn run(self, ctx: Context) -> Result<()> {
        let factor = self.real_time_factor();
        let world = self.setup.world(None)?;
        let dt = world.dt();
        tracing::info!(
            "simulating `{}` in `{}`: physics {} Hz, {}, camera {}",
            world.model().name,
            world.environment().name,
            world.config().physics_hz,
            if factor > 0.0 {
                format!("{factor}x real time")
            } else {
                "as fast as possible".to_owned()
            },
            if self.config.camera { "on" } else { "off" },
        );
        let mut bridge = Bridge::new(
            &ctx,
            world,
            self.config.camera,
            self.config.command_timeout_secs.get(),
        )
        .await?;
        bridge.publish_all().await?;
        let clock = ctx.clock().clone();
        let mut base = clock.now();
        let mut base_steps = 0u64;
        let mut steps = 0u64;
        let mut next_log = 0.0;
        loop {
            let info = bridge.step().await?;
            steps += 1;
            if self.config.log_pose_secs.get() > 0.0 && info.time + 1e-9 >= next_log {
                let pose = bridge.world().pose();
                tracing::info!(
                    "pose x={:.3} y={:.3} theta={:.3} collisions={} t={:.1}",
                    pose.x,
                    pose.y,
                    pose.theta,
                    bridge.world().collisions(),
                    info.time
                );
                next_log += self.config.log_pose_secs.get();
            }
            if factor > 0.0 {
                let deadline =
                    base + Duration::from_secs_f64((steps - base_steps) as f64 * dt / factor);
                let now = clock.now();
                if !clock.is_simulated() && now > deadline + MAX_LAG {
                    tracing::warn!("falling behind real time; carrying on from now");
                    base = now;
                    base_steps = steps;
                } else {
                    clock.sleep_until(deadline).await;
                }
            } else if steps % 1000 == 0 {
                tokio::task::yield_now().await;
            }
        }
    }
}
