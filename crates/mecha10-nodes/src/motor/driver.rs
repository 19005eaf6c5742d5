//! The [`MotorDriver`] trait and the kinematic simulated drive.

use std::time::Duration;

use mecha10_core::messages::Twist;
use mecha10_core::Result;

/// Wheel rim speeds of a differential drive, m/s, positive forward.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelSpeeds {
    /// Left wheel, m/s.
    pub left: f64,
    /// Right wheel, m/s.
    pub right: f64,
}

impl WheelSpeeds {
    /// The wheel speeds that move a base with wheels `wheel_base` metres apart at `twist`.
    pub fn from_twist(twist: Twist, wheel_base: f64) -> WheelSpeeds {
        let half_turn = twist.angular * wheel_base / 2.0;
        WheelSpeeds {
            left: twist.linear - half_turn,
            right: twist.linear + half_turn,
        }
    }

    /// The body velocity these wheel speeds give a base with wheels `wheel_base` metres apart.
    pub fn to_twist(self, wheel_base: f64) -> Twist {
        Twist {
            linear: (self.left + self.right) / 2.0,
            angular: (self.right - self.left) / wheel_base,
        }
    }
}

/// What the wheels have done: the distance each has rolled since the driver started, m
/// (from encoders: ticks over ticks per metre).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelTravel {
    /// Left wheel, m, forward positive.
    pub left: f64,
    /// Right wheel, m, forward positive.
    pub right: f64,
}

/// A differential-drive base as the motor controller sees it.
///
/// The controller calls it from its loop at `control_rate_hz`: first
/// [`read_travel`](MotorDriver::read_travel) (what happened since the last call), then
/// [`set_wheel_speeds`](MotorDriver::set_wheel_speeds) with the clamped, ramped command. Each
/// call should return within a fraction of the control period. `now` is the node's clock
/// (simulated time in a test). An error ends the node, which the supervisor restarts.
///
/// A project's own driver plugs in through [`Motor::with_driver`](super::Motor::with_driver):
///
/// ```
/// use std::time::Duration;
/// use mecha10_core::prelude::*;
/// use mecha10_nodes::motor::{Motor, MotorConfig, MotorDriver, WheelSpeeds, WheelTravel};
///
/// /// A board on a CAN bus, an I2C motor hat, ... (here: one that only remembers).
/// #[derive(Debug, Default)]
/// struct MyBoard {
///     speeds: WheelSpeeds,
/// }
///
/// impl MotorDriver for MyBoard {
///     fn describe(&self) -> String {
///         "my-board".into()
///     }
///     fn set_wheel_speeds(&mut self, _now: Duration, speeds: WheelSpeeds) -> Result<()> {
///         self.speeds = speeds; // send them to the board
///         Ok(())
///     }
///     fn read_travel(&mut self, _now: Duration) -> Result<Option<WheelTravel>> {
///         Ok(None) // or the encoders' distances, if the board has encoders
///     }
///     fn stop(&mut self, now: Duration) -> Result<()> {
///         self.set_wheel_speeds(now, WheelSpeeds::default())
///     }
/// }
///
/// /// `@local/my-motor`: `@mecha10/motor`'s controller, watchdog and topics on my board.
/// #[derive(Debug, Node)]
/// #[node(name = "my-motor")]
/// struct MyMotor(Motor);
///
/// #[async_trait]
/// impl NodeImpl for MyMotor {
///     type Config = MotorConfig;
///     async fn init(config: MotorConfig) -> Result<Self> {
///         Ok(MyMotor(Motor::with_driver(config, Box::new(MyBoard::default()))?))
///     }
///     async fn run(self, ctx: Context) -> Result<()> {
///         self.0.run(ctx).await
///     }
///     fn default_topics() -> TopicsConfig {
///         Motor::default_topics()
///     }
/// }
/// # let node = tokio_test_block_on(MyMotor::init(MotorConfig::default())).unwrap();
/// # assert_eq!(node.0.driver_name(), "my-board");
/// # fn tokio_test_block_on<F: std::future::Future>(f: F) -> F::Output {
/// #     tokio::runtime::Builder::new_current_thread().build().unwrap().block_on(f)
/// # }
/// ```
pub trait MotorDriver: Send + 'static {
    /// What it drives, for the status and the log: `simulated`, `serial /dev/ttyUSB0`.
    fn describe(&self) -> String;

    /// Commands the wheels' rim speeds, m/s.
    fn set_wheel_speeds(&mut self, now: Duration, speeds: WheelSpeeds) -> Result<()>;

    /// The distance each wheel has rolled since the driver started, or `None` when the base
    /// has not reported any (no encoders, or nothing heard yet). Odometry integrates it.
    fn read_travel(&mut self, now: Duration) -> Result<Option<WheelTravel>>;

    /// Stops the wheels at once (the watchdog, shutdown).
    fn stop(&mut self, now: Duration) -> Result<()>;
}

/// A kinematic base: the wheels turn exactly as commanded, and their travel integrates.
#[derive(Debug, Default)]
pub struct SimulatedDrive {
    speeds: WheelSpeeds,
    travel: WheelTravel,
    last: Option<Duration>,
}

impl SimulatedDrive {
    /// A base at rest.
    pub fn new() -> SimulatedDrive {
        SimulatedDrive::default()
    }

    fn integrate(&mut self, now: Duration) {
        if let Some(last) = self.last {
            let dt = now.saturating_sub(last).as_secs_f64();
            self.travel.left += self.speeds.left * dt;
            self.travel.right += self.speeds.right * dt;
        }
        self.last = Some(now);
    }
}

impl MotorDriver for SimulatedDrive {
    fn describe(&self) -> String {
        "simulated".into()
    }

    fn set_wheel_speeds(&mut self, now: Duration, speeds: WheelSpeeds) -> Result<()> {
        self.integrate(now);
        self.speeds = speeds;
        Ok(())
    }

    fn read_travel(&mut self, now: Duration) -> Result<Option<WheelTravel>> {
        self.integrate(now);
        Ok(Some(self.travel))
    }

    fn stop(&mut self, now: Duration) -> Result<()> {
        self.set_wheel_speeds(now, WheelSpeeds::default())
    }
}
