//! `@mecha10/motor`: a differential-drive controller behind the [`MotorDriver`] trait.
//!
//! It takes [`Twist`]s on `cmd_vel` (`/motor/cmd_vel`), clamps them to `max_linear_vel` and
//! `max_angular_vel`, ramps towards them no faster than `max_linear_accel` and
//! `max_angular_accel`, and hands the result to its driver as wheel speeds every
//! `1 / control_rate_hz`. It publishes [`Odometry`] on `odom` (`/odom`) at that rate,
//! integrated from the driver's wheel travel, and a [`MotorStatus`] on `status`
//! (`/motor/status`) every `1 / status_rate_hz` and whenever the watchdog changes.
//!
//! The **watchdog**: when no command has come for `cmd_timeout_secs`, the wheels are stopped
//! at that instant, without the deceleration ramp, and kept at zero until the next command.
//!
//! Drivers: `"simulated"` ([`SimulatedDrive`], kinematic), `{"serial": {...}}`
//! ([`SerialDriver`], the line protocol of [`serial`]), or a project's own through
//! [`Motor::with_driver`] (see [`MotorDriver`]).

mod control;
mod driver;
pub mod serial;
#[cfg(test)]
mod tests;

use std::path::Path;

use mecha10_core::bounded::{AccelerationLimit, Hz, Interval, RobotSize, SpeedLimit};
use mecha10_core::config::Environment;
use mecha10_core::messages::{topics, MotorLimits, Twist};
use mecha10_core::prelude::*;

use self::control::Controller;
pub use self::driver::{MotorDriver, SimulatedDrive, WheelSpeeds, WheelTravel};
pub use self::serial::SerialDriver;

/// Which driver moves the wheels.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriverConfig {
    /// `"simulated"`: a kinematic base whose wheels do exactly as told.
    #[default]
    Simulated,
    /// `{"serial": {"port": "/dev/ttyUSB0", "baud": 115200, "ticks_per_metre": 1000}}`.
    Serial(SerialConfig),
}

/// The serial driver's port and encoder scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialConfig {
    /// The device, e.g. `/dev/ttyUSB0` or `/dev/ttyACM0`.
    pub port: String,
    /// Bits per second, 300 to 4000000; default 115200.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Encoder counts per metre of wheel travel, 1 to 10000000; default 1000 (one per mm).
    #[serde(default = "default_ticks_per_metre")]
    pub ticks_per_metre: f64,
}

fn default_baud() -> u32 {
    115_200
}

fn default_ticks_per_metre() -> f64 {
    1000.0
}

/// Config of the motor controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotorConfig {
    /// Top forward/backward speed, m/s, 0.001 to 100; default 1.
    pub max_linear_vel: SpeedLimit,
    /// Top turn rate, rad/s, 0.001 to 100; default 2.
    pub max_angular_vel: SpeedLimit,
    /// Top linear acceleration and deceleration, m/s², 0.001 to 1e6; default 1.
    pub max_linear_accel: AccelerationLimit,
    /// Top angular acceleration, rad/s², 0.001 to 1e6; default 4.
    pub max_angular_accel: AccelerationLimit,
    /// Seconds without a command after which the wheels stop, 0.001 to 604800; default 0.5.
    pub cmd_timeout_secs: Interval,
    /// Control steps (driver calls, `/odom` messages) per second, 0.001 to 1000; default 50.
    pub control_rate_hz: Hz,
    /// `/motor/status` messages per second, 0.001 to 1000; default 5.
    pub status_rate_hz: Hz,
    /// Distance between the wheels' contact points, m, 0.005 to 10; default 0.3.
    pub wheel_base: RobotSize,
    /// `"simulated"` (default) or `{"serial": {...}}`.
    pub driver: DriverConfig,
    /// `subscribes: cmd_vel`; `publishes: odom, status`.
    pub topics: TopicsConfig,
}

impl Default for MotorConfig {
    fn default() -> Self {
        MotorConfig {
            max_linear_vel: SpeedLimit::literal(1.0),
            max_angular_vel: SpeedLimit::literal(2.0),
            max_linear_accel: AccelerationLimit::literal(1.0),
            max_angular_accel: AccelerationLimit::literal(4.0),
            cmd_timeout_secs: Interval::literal(0.5),
            control_rate_hz: Hz::literal(50.0),
            status_rate_hz: Hz::literal(5.0),
            wheel_base: RobotSize::literal(0.3),
            driver: DriverConfig::Simulated,
            topics: TopicsConfig::new(
                &[("odom", topics::ODOM), ("status", topics::MOTOR_STATUS)],
                &[("cmd_vel", topics::CMD_VEL)],
            ),
        }
    }
}

impl MotorConfig {
    /// What decoding cannot see. A serial port that does not exist is not checked here: the
    /// machine that checks (a laptop building for a robot) often lacks the robot's device.
    fn check(&self) -> Result<()> {
        if let DriverConfig::Serial(serial) = &self.driver {
            if serial.port.trim().is_empty() {
                return Err(mecha10_core::invalid_field(
                    "driver.serial.port",
                    "is empty; expected a device such as `/dev/ttyUSB0`",
                )
                .into());
            }
            if !(300..=4_000_000).contains(&serial.baud) {
                return Err(mecha10_core::invalid_field(
                    "driver.serial.baud",
                    format!(
                        "expected a rate from 300 to 4000000 bits per second, found {}",
                        serial.baud
                    ),
                )
                .into());
            }
            if !(1.0..=1e7).contains(&serial.ticks_per_metre) {
                return Err(mecha10_core::invalid_field(
                    "driver.serial.ticks_per_metre",
                    format!(
                        "expected a number from 1 to 10000000, found {}",
                        serial.ticks_per_metre
                    ),
                )
                .into());
            }
        }
        Ok(())
    }

    /// The limits as the status reports them.
    pub fn limits(&self) -> MotorLimits {
        MotorLimits {
            max_linear_vel: self.max_linear_vel.get(),
            max_angular_vel: self.max_angular_vel.get(),
            max_linear_accel: self.max_linear_accel.get(),
            max_angular_accel: self.max_angular_accel.get(),
            cmd_timeout_secs: self.cmd_timeout_secs.get(),
        }
    }
}

/// The config file `mecha10 add motor` writes: the simulated drive in `dev`, a board on
/// `/dev/ttyUSB0` in `production` (the robot).
pub fn default_config_file() -> serde_json::Value {
    let production = MotorConfig {
        driver: DriverConfig::Serial(SerialConfig {
            port: "/dev/ttyUSB0".into(),
            baud: default_baud(),
            ticks_per_metre: default_ticks_per_metre(),
        }),
        ..MotorConfig::default()
    };
    json!({
        "dev": serde_json::to_value(MotorConfig::default()).unwrap_or_default(),
        "production": serde_json::to_value(production).unwrap_or_default(),
    })
}

/// Drives a differential base from `/motor/cmd_vel`, with limits and a watchdog.
#[derive(Node)]
#[node(name = "motor")]
pub struct Motor {
    config: MotorConfig,
    driver: Box<dyn MotorDriver>,
}

impl std::fmt::Debug for Motor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Motor")
            .field("config", &self.config)
            .field("driver", &self.driver.describe())
            .finish()
    }
}

impl Motor {
    /// The controller on `driver` instead of the one `config.driver` names (which is then
    /// ignored): how a project's own driver crate plugs in.
    pub fn with_driver(config: MotorConfig, driver: Box<dyn MotorDriver>) -> Result<Motor> {
        config.check()?;
        Ok(Motor { config, driver })
    }

    /// The driver's description, as the status gives it.
    pub fn driver_name(&self) -> String {
        self.driver.describe()
    }
}

impl crate::framework::FrameworkNodeImpl for Motor {
    const DESCRIPTION: &'static str =
        "drives a differential base (simulated or serial) from /motor/cmd_vel, with limits and a watchdog; /odom, /motor/status out";

    fn config_file() -> serde_json::Value {
        default_config_file()
    }

    fn preflight(_root: &Path, _environment: Environment, config: &Self::Config) -> Result<()> {
        config.check()
    }
}

#[async_trait]
impl NodeImpl for Motor {
    type Config = MotorConfig;

    async fn init(config: Self::Config) -> Result<Self> {
        config.check()?;
        let driver: Box<dyn MotorDriver> = match &config.driver {
            DriverConfig::Simulated => Box::new(SimulatedDrive::new()),
            DriverConfig::Serial(serial) => Box::new(SerialDriver::open(serial).map_err(|e| {
                mecha10_core::invalid_field(
                    "driver.serial.port",
                    format!("cannot open `{}`: {e}", serial.port),
                )
            })?),
        };
        Motor::with_driver(config, driver)
    }

    async fn run(mut self, ctx: Context) -> Result<()> {
        let name = self.driver.describe();
        let limits = self.config.limits();
        let wheel_base = self.config.wheel_base.get();
        tracing::info!(
            "driving {name}: at most {} m/s, {} rad/s; watchdog {} s",
            limits.max_linear_vel,
            limits.max_angular_vel,
            limits.cmd_timeout_secs
        );
        let mut controller = Controller::new(limits, wheel_base);
        let clock = ctx.clock().clone();
        let period = self.config.control_rate_hz.period();
        let status_every = self.config.status_rate_hz.period();
        let mut next_step = clock.now();
        let mut next_status = clock.now();
        loop {
            let now = clock.now();
            let watchdog_due = controller.watchdog_deadline().is_some_and(|d| now >= d);
            if now >= next_step || watchdog_due {
                let travel = self.driver.read_travel(now)?;
                controller.feedback(now, travel);
                let step = controller.step(now);
                if step.stop {
                    // Silence after a zero command is a controller at rest, not a fault.
                    if step.stopped_motion {
                        tracing::warn!("no command for {} s: stopping", limits.cmd_timeout_secs);
                    }
                    self.driver.stop(now)?;
                } else {
                    let speeds = WheelSpeeds::from_twist(step.commanded, wheel_base);
                    self.driver.set_wheel_speeds(now, speeds)?;
                }
                ctx.publish("odom", controller.odometry()).await?;
                if step.watchdog_changed || now >= next_status {
                    ctx.publish("status", controller.status(now, name.clone()))
                        .await?;
                    next_status = now + status_every;
                }
                if now >= next_step {
                    next_step += period;
                    if next_step <= now {
                        next_step = now + period;
                    }
                }
            }
            let wake = controller
                .watchdog_deadline()
                .map_or(next_step, |d| d.min(next_step));
            tokio::select! {
                biased;
                message = ctx.recv::<Twist>("cmd_vel") => match message {
                    Ok(Some(twist)) => controller.command(clock.now(), twist),
                    Ok(None) => break,
                    Err(e) => tracing::warn!("ignored a command: {e}"),
                },
                _ = clock.sleep_until(wake) => {}
            }
        }
        self.driver.stop(clock.now())
    }

    fn default_topics() -> TopicsConfig {
        MotorConfig::default().topics
    }
}
