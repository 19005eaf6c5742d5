//! The controller without the bus or a driver: clamping, acceleration limits, the watchdog
//! and odometry, each a function of the time it is given.

use std::time::Duration;

use mecha10_core::messages::{MotorLimits, MotorStatus, Odometry, Twist, Watchdog};

use super::driver::WheelTravel;

/// The controller's state between two steps.
#[derive(Debug)]
pub(crate) struct Controller {
    limits: MotorLimits,
    wheel_base: f64,
    requested: Twist,
    last_command: Option<Duration>,
    commanded: Twist,
    watchdog: Watchdog,
    last_step: Option<Duration>,
    odom: Odometry,
    travel: Option<(Duration, WheelTravel)>,
    actual: Option<Twist>,
}

/// What a step decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Step {
    /// The velocity for the driver.
    pub(crate) commanded: Twist,
    /// The watchdog fired at this step: stop the wheels at once.
    pub(crate) stop: bool,
    /// The watchdog's state changed at this step.
    pub(crate) watchdog_changed: bool,
    /// The watchdog fired while the wheels were commanded to move.
    pub(crate) stopped_motion: bool,
}

impl Controller {
    pub(crate) fn new(limits: MotorLimits, wheel_base: f64) -> Controller {
        Controller {
            limits,
            wheel_base,
            requested: Twist::ZERO,
            last_command: None,
            commanded: Twist::ZERO,
            watchdog: Watchdog::Waiting,
            last_step: None,
            odom: Odometry::default(),
            travel: None,
            actual: None,
        }
    }

    /// A command arrived at `now`.
    pub(crate) fn command(&mut self, now: Duration, twist: Twist) {
        self.requested = twist;
        self.last_command = Some(now);
    }

    fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.limits.cmd_timeout_secs)
    }

    /// When the watchdog fires if no command comes first; `None` when it is not armed or a
    /// step at or after that time has already stopped the wheels.
    pub(crate) fn watchdog_deadline(&self) -> Option<Duration> {
        let deadline = self.last_command? + self.timeout();
        match self.last_step {
            Some(step) if step >= deadline => None,
            _ => Some(deadline),
        }
    }

    /// The request within the speed limits.
    pub(crate) fn clamp(&self, twist: Twist) -> Twist {
        let clamp = |v: f64, max: f64| {
            if v.is_finite() {
                v.clamp(-max, max)
            } else {
                0.0
            }
        };
        Twist {
            linear: clamp(twist.linear, self.limits.max_linear_vel),
            angular: clamp(twist.angular, self.limits.max_angular_vel),
        }
    }

    /// Moves the command towards the clamped request, no faster than the acceleration limits
    /// allow since the last step; or to zero at once when the watchdog fires.
    pub(crate) fn step(&mut self, now: Duration) -> Step {
        let dt = self
            .last_step
            .map_or(0.0, |last| now.saturating_sub(last).as_secs_f64());
        self.last_step = Some(now);
        let watchdog = match self.last_command {
            None => Watchdog::Waiting,
            Some(at) if now.saturating_sub(at) >= self.timeout() => Watchdog::TimedOut,
            Some(_) => Watchdog::Ok,
        };
        let watchdog_changed = watchdog != self.watchdog;
        self.watchdog = watchdog;
        let stop = watchdog_changed && watchdog == Watchdog::TimedOut;
        let stopped_motion = stop && self.commanded != Twist::ZERO;
        if watchdog == Watchdog::Ok {
            let target = self.clamp(self.requested);
            let ramp = |from: f64, to: f64, accel: f64| {
                let most = accel * dt;
                from + (to - from).clamp(-most, most)
            };
            self.commanded = Twist {
                linear: ramp(
                    self.commanded.linear,
                    target.linear,
                    self.limits.max_linear_accel,
                ),
                angular: ramp(
                    self.commanded.angular,
                    target.angular,
                    self.limits.max_angular_accel,
                ),
            };
        } else {
            self.commanded = Twist::ZERO;
        }
        Step {
            commanded: self.commanded,
            stop,
            watchdog_changed,
            stopped_motion,
        }
    }

    /// Integrates the wheels' travel reported at `now` into the odometry.
    pub(crate) fn feedback(&mut self, now: Duration, travel: Option<WheelTravel>) {
        self.odom.timestamp = now.as_secs_f64();
        let Some(travel) = travel else {
            return;
        };
        if let Some((then, before)) = self.travel {
            let left = travel.left - before.left;
            let right = travel.right - before.right;
            let distance = (left + right) / 2.0;
            let turn = (right - left) / self.wheel_base;
            let heading = self.odom.theta + turn / 2.0;
            self.odom.x += distance * heading.cos();
            self.odom.y += distance * heading.sin();
            self.odom.theta = wrap_angle(self.odom.theta + turn);
            let dt = now.saturating_sub(then).as_secs_f64();
            // Two reports at one instant keep the last velocity rather than divide by 0.
            if dt > 0.0 {
                let actual = Twist {
                    linear: distance / dt,
                    angular: turn / dt,
                };
                self.odom.linear_vel = actual.linear;
                self.odom.angular_vel = actual.angular;
                self.actual = Some(actual);
            }
        }
        self.travel = Some((now, travel));
    }

    pub(crate) fn odometry(&self) -> Odometry {
        self.odom
    }

    pub(crate) fn status(&self, now: Duration, driver: String) -> MotorStatus {
        MotorStatus {
            timestamp: now.as_secs_f64(),
            driver,
            requested: self.requested,
            commanded: self.commanded,
            actual: self.actual,
            watchdog: self.watchdog,
            limits: self.limits,
        }
    }
}

/// `angle` in `(-π, π]`.
fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle.rem_euclid(std::f64::consts::TAU);
    if wrapped > std::f64::consts::PI {
        wrapped - std::f64::consts::TAU
    } else {
        wrapped
    }
}
