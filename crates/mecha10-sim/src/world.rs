//! [`World`]: the rover in its arena on rapier2d, stepped at a fixed rate on simulated time.

use mecha10_core::messages::{Image, Imu, LaserScan, ObstacleDistance, Odometry, Twist};
use rapier2d::math::Vector;
use rapier2d::prelude::{
    ColliderBuilder, ColliderHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};
use serde::{Deserialize, Serialize};

use crate::environment::{wrap_angle, Environment};
use crate::error::{Result, SimError};
use crate::model::RobotModel;
use crate::render::{CameraView, Renderer};
use crate::scene::{self, Solid};
use crate::sensors::{self, Rate};

/// A pose on the floor plane: metres, and a heading in radians counter-clockwise from `+x`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// Position, m.
    pub x: f64,
    /// Position, m.
    pub y: f64,
    /// Heading, rad, in `(-π, π]`.
    pub theta: f64,
}

impl Pose2 {
    /// Straight-line distance to `other`, m.
    pub fn distance_to(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// The robot-frame point `(forward, left)` in world coordinates.
    pub fn transform(&self, forward: f64, left: f64) -> (f64, f64) {
        let (s, c) = self.theta.sin_cos();
        (
            self.x + c * forward - s * left,
            self.y + s * forward + c * left,
        )
    }
}

/// Speed in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Velocity2 {
    /// Forward speed, m/s.
    pub linear: f64,
    /// Turn rate, rad/s, counter-clockwise.
    pub angular: f64,
}

/// How a [`World`] runs.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    /// Physics steps per simulated second.
    pub physics_hz: f64,
    /// Seed of the sensor noise: the same seed, rate and commands give the same run.
    pub seed: u64,
    /// Index into the environment's `spawn_points`.
    pub spawn_point: usize,
    /// A start pose that overrides the spawn point.
    pub start_pose: Option<Pose2>,
    /// How often [`Due::odometry`] is set, Hz.
    pub odometry_hz: f64,
    /// How often [`Due::state`] is set, Hz.
    pub state_hz: f64,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            physics_hz: 100.0,
            seed: 0,
            spawn_point: 0,
            start_pose: None,
            odometry_hz: 50.0,
            state_hz: 10.0,
        }
    }
}

/// Which outputs fell due in a step, by their configured rates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Due {
    /// `/odom` ([`World::odometry`]).
    pub odometry: bool,
    /// `/sim/state` ([`World::state`]).
    pub state: bool,
    /// `/sensors/obstacle` ([`World::obstacle_distance`]).
    pub obstacle: bool,
    /// `/scan` ([`World::laser_scan`]).
    pub scan: bool,
    /// `/imu` ([`World::imu`]).
    pub imu: bool,
    /// `/camera/rgb` ([`World::render_camera`]).
    pub camera: bool,
}

/// What one [`World::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Steps taken so far, this one included.
    pub tick: u64,
    /// Simulated seconds after this step.
    pub time: f64,
    /// Outputs due now.
    pub due: Due,
    /// Collisions that started in this step.
    pub new_collisions: u32,
}

/// The simulator's state, published on `/sim/state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    /// Simulated seconds.
    pub timestamp: f64,
    /// Physics steps taken.
    pub tick: u64,
    /// Where the robot is.
    pub pose: Pose2,
    /// How it moves (measured, after contacts).
    pub velocity: Velocity2,
    /// The command being followed, after clamping to the limits.
    pub command: Twist,
    /// Collisions so far: starts of contact with a wall or an object.
    pub collisions: u64,
    /// Whether the body touches a wall or object now.
    pub in_contact: bool,
    /// Left and right wheel speeds, rad/s.
    pub wheel_speeds: [f64; 2],
}

/// Two contacts with the same solid closer than this count once: the solver makes and breaks
/// contact for a few steps while the robot scrapes along a wall.
const COLLISION_DEBOUNCE_SECS: f64 = 0.25;

/// The rover in its arena.
///
/// Each [`World::step`] applies one velocity command for one physics step (`1 / physics_hz`
/// simulated seconds) and says which sensors fell due; the sensor methods read the world as
/// it is now and are pure (noise is a function of seed, tick and ray), so calling them more
/// or less often changes nothing else.
pub struct World {
    model: RobotModel,
    environment: Environment,
    config: WorldConfig,
    solids: Vec<Solid>,
    physics: PhysicsWorld,
    rover: RigidBodyHandle,
    rover_collider: ColliderHandle,
    /// Indices of the solids that reach the robot's height: what it collides with and senses.
    obstacles: Vec<usize>,
    tick: u64,
    command: Twist,
    accel_body: (f64, f64),
    last_contact_tick: Vec<Option<u64>>,
    collisions: u64,
    in_contact: bool,
    rates: Rates,
    renderer: Renderer,
}

struct Rates {
    odometry: Rate,
    state: Rate,
    obstacle: Rate,
    scan: Rate,
    imu: Rate,
    camera: Rate,
}

impl World {
    /// Builds the world: walls and objects as fixed colliders, the robot at its spawn point.
    pub fn new(model: RobotModel, environment: Environment, config: WorldConfig) -> Result<World> {
        mecha10_core::bounded::ranges::PHYSICS_RATE
            .check(config.physics_hz)
            .map_err(|why| SimError::InvalidConfig(format!("the physics rate: {why}")))?;
        let start = match config.start_pose {
            Some(pose) => pose,
            None => environment
                .spawn_points
                .get(config.spawn_point)
                .ok_or_else(|| {
                    SimError::InvalidConfig(format!(
                        "spawn point {} does not exist: `{}` has {}",
                        config.spawn_point,
                        environment.name,
                        environment.spawn_points.len()
                    ))
                })?
                .pose(),
        };
        let solids = scene::solids(&environment);
        let mut physics = PhysicsWorld::new();
        let mut obstacles = Vec::new();
        physics.gravity = Vector::ZERO;
        physics.integration_parameters.dt = (1.0 / config.physics_hz) as f32;
        // One robot against fixed walls needs no more to hold it off them.
        physics.integration_parameters.num_solver_iterations = 2;
        for (index, solid) in solids.iter().enumerate() {
            // Only what reaches the robot's height can stop it.
            if solid.bottom >= model.physical_properties.dimensions[2] || solid.top <= 0.0 {
                continue;
            }
            obstacles.push(index);
            let builder = match solid.outline {
                scene::Outline::Rect {
                    center, half, yaw, ..
                } => ColliderBuilder::cuboid(half.0 as f32, half.1 as f32)
                    .translation(Vector::new(center.0 as f32, center.1 as f32))
                    .rotation(yaw as f32),
                scene::Outline::Circle { center, radius } => ColliderBuilder::ball(radius as f32)
                    .translation(Vector::new(center.0 as f32, center.1 as f32)),
            };
            physics.insert_collider(builder.user_data(index as u128).friction(0.3), None);
        }
        let (length, width) = model.footprint();
        let body = RigidBodyBuilder::dynamic()
            .translation(Vector::new(start.x as f32, start.y as f32))
            .rotation(start.theta as f32)
            .can_sleep(false);
        let collider = ColliderBuilder::cuboid((length / 2.0) as f32, (width / 2.0) as f32)
            .mass(model.physical_properties.mass as f32)
            .friction(model.physical_properties.friction as f32)
            .restitution(0.0);
        let (rover, rover_collider) = physics.insert(body, collider);
        // Fill the broad phase so that sensors work before the first step.
        physics.detect_collisions(&(), &());
        let hz = config.physics_hz;
        let s = &model.sensors;
        let enabled_rate =
            |enabled: bool, rate: f64| Rate::new(if enabled { rate } else { 0.0 }, hz);
        let rates = Rates {
            odometry: Rate::new(config.odometry_hz, hz),
            state: Rate::new(config.state_hz, hz),
            obstacle: enabled_rate(s.obstacle.enabled, s.obstacle.properties.rate_hz),
            scan: enabled_rate(s.lidar.enabled, s.lidar.properties.rate_hz),
            imu: enabled_rate(s.imu.enabled, s.imu.properties.rate_hz),
            camera: model
                .primary_camera()
                .map_or(Rate::new(0.0, hz), |c| Rate::new(c.properties.rate_hz, hz)),
        };
        let renderer = Renderer::new(&environment);
        Ok(World {
            last_contact_tick: vec![None; solids.len()],
            model,
            environment,
            config,
            solids,
            physics,
            rover,
            rover_collider,
            obstacles,
            tick: 0,
            command: Twist::ZERO,
            accel_body: (0.0, 0.0),
            collisions: 0,
            in_contact: false,
            rates,
            renderer,
        })
    }

    /// Applies `cmd` (clamped to the model's speed limits, reached within its acceleration
    /// limits) for one physics step.
    pub fn step(&mut self, cmd: Twist) -> StepInfo {
        let dt = self.dt();
        let loco = &self.model.locomotion;
        let clamp = |value: f64, limit: f64| {
            if value.is_finite() {
                value.clamp(-limit, limit)
            } else {
                0.0
            }
        };
        self.command = Twist {
            linear: clamp(cmd.linear, loco.max_linear_speed),
            angular: clamp(cmd.angular, loco.max_angular_speed),
        };
        let before = self.velocity();
        let linear = approach(
            before.linear,
            self.command.linear,
            loco.max_linear_acceleration * dt,
        );
        let angular = approach(
            before.angular,
            self.command.angular,
            loco.max_angular_acceleration * dt,
        );
        let world_vel_before;
        {
            let body = &mut self.physics.bodies[self.rover];
            world_vel_before = body.linvel();
            let (s, c) = (
                f64::from(body.rotation().sin()),
                f64::from(body.rotation().cos()),
            );
            // No sideways slip: whatever the contacts did sideways, the wheels undo.
            body.set_linvel(Vector::new((c * linear) as f32, (s * linear) as f32), true);
            body.set_angvel(angular as f32, true);
        }
        self.physics.step();
        self.tick += 1;

        let body = &self.physics.bodies[self.rover];
        let accel = (body.linvel() - world_vel_before) / (dt as f32);
        let (s, c) = (
            f64::from(body.rotation().sin()),
            f64::from(body.rotation().cos()),
        );
        let (ax, ay) = (f64::from(accel.x), f64::from(accel.y));
        self.accel_body = (c * ax + s * ay, -s * ax + c * ay);

        let new_collisions = self.update_contacts();
        let k = self.tick;
        let due = Due {
            odometry: self.rates.odometry.due(k),
            state: self.rates.state.due(k),
            obstacle: self.rates.obstacle.due(k),
            scan: self.rates.scan.due(k),
            imu: self.rates.imu.due(k),
            camera: self.rates.camera.due(k),
        };
        StepInfo {
            tick: k,
            time: self.time(),
            due,
            new_collisions,
        }
    }

    /// Counts contact starts with walls and objects, debounced per solid.
    fn update_contacts(&mut self) -> u32 {
        let debounce = (COLLISION_DEBOUNCE_SECS * self.config.physics_hz).ceil() as u64;
        let mut new = 0;
        let mut touching = false;
        for pair in self
            .physics
            .narrow_phase
            .contact_pairs_with(self.rover_collider)
        {
            if !pair.has_any_active_contact() {
                continue;
            }
            let other = if pair.collider1 == self.rover_collider {
                pair.collider2
            } else {
                pair.collider1
            };
            let Some(index) = self
                .physics
                .colliders
                .get(other)
                .map(|c| c.user_data as usize)
            else {
                continue;
            };
            let Some(last) = self.last_contact_tick.get_mut(index) else {
                continue;
            };
            touching = true;
            if last.is_none_or(|t| self.tick.saturating_sub(t) > debounce) {
                new += 1;
            }
            *last = Some(self.tick);
        }
        self.in_contact = touching;
        self.collisions += u64::from(new);
        new
    }

    /// Seconds per physics step.
    pub fn dt(&self) -> f64 {
        1.0 / self.config.physics_hz
    }

    /// Physics steps taken.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated seconds since the start.
    pub fn time(&self) -> f64 {
        self.tick as f64 / self.config.physics_hz
    }

    /// The robot model in use.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The environment in use.
    pub fn environment(&self) -> &Environment {
        &self.environment
    }

    /// How the world runs.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Where the robot is.
    pub fn pose(&self) -> Pose2 {
        let body = &self.physics.bodies[self.rover];
        let t = body.translation();
        Pose2 {
            x: f64::from(t.x),
            y: f64::from(t.y),
            theta: wrap_angle(f64::from(body.rotation().angle())),
        }
    }

    /// How the robot moves: measured forward speed and turn rate.
    pub fn velocity(&self) -> Velocity2 {
        let body = &self.physics.bodies[self.rover];
        let rotation = body.rotation();
        let v = body.linvel();
        Velocity2 {
            linear: f64::from(rotation.cos() * v.x + rotation.sin() * v.y),
            angular: f64::from(body.angvel()),
        }
    }

    /// Collisions so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Whether the robot touches a wall or object now.
    pub fn in_contact(&self) -> bool {
        self.in_contact
    }

    /// Odometry (ground truth: the simulator knows where the robot is).
    pub fn odometry(&self) -> Odometry {
        let pose = self.pose();
        let vel = self.velocity();
        Odometry {
            timestamp: self.time(),
            x: pose.x,
            y: pose.y,
            theta: pose.theta,
            linear_vel: vel.linear,
            angular_vel: vel.angular,
        }
    }

    /// The state for `/sim/state`.
    pub fn state(&self) -> SimState {
        let vel = self.velocity();
        let loco = &self.model.locomotion;
        let half_base = loco.wheel_base / 2.0;
        let wheel = |v: f64| v / loco.wheel_radius;
        SimState {
            timestamp: self.time(),
            tick: self.tick,
            pose: self.pose(),
            velocity: vel,
            command: self.command,
            collisions: self.collisions,
            in_contact: self.in_contact,
            wheel_speeds: [
                wheel(vel.linear - vel.angular * half_base),
                wheel(vel.linear + vel.angular * half_base),
            ],
        }
    }

    /// Distance along the ray from a world point at `angle` to the first wall or object
    /// within `max`, else `None`.
    ///
    /// Sensors cast against the same solids the physics collides with, analytically: for
    /// arenas of tens of objects this is several times faster than a query through rapier's
    /// BVH (a 360-ray scan in ~15 µs).
    fn cast(&self, origin: (f64, f64), angle: f64, max: f64) -> Option<f64> {
        self.cast_dir(origin, (angle.cos(), angle.sin()), max)
    }

    /// [`World::cast`] along the unit vector `dir`.
    fn cast_dir(&self, origin: (f64, f64), dir: (f64, f64), max: f64) -> Option<f64> {
        self.obstacles
            .iter()
            .filter_map(|&i| self.solids[i].distance(origin, dir))
            .filter(|&d| d <= max)
            .min_by(f64::total_cmp)
    }

    /// Distance from the obstacle sensor to the nearest thing in its cone, or its range.
    pub fn obstacle_distance(&self) -> ObstacleDistance {
        let sensor = &self.model.sensors.obstacle;
        let p = &sensor.properties;
        let pose = self.pose();
        let origin = pose.transform(sensor.position[0], sensor.position[1]);
        let cone = p.cone.to_radians();
        let rays = p.rays.max(1);
        let nearest = (0..rays)
            .filter_map(|i| {
                let offset = if rays == 1 {
                    0.0
                } else {
                    -cone / 2.0 + cone * f64::from(i) / f64::from(rays - 1)
                };
                self.cast(origin, pose.theta + offset, p.range)
            })
            .fold(p.range, f64::min);
        let noise = p.noise_stddev
            * sensors::gaussian(self.config.seed, self.tick, sensors::STREAM_OBSTACLE, 0);
        ObstacleDistance {
            distance: (nearest + noise).clamp(0.0, p.range),
        }
    }

    /// A lidar scan: rays counter-clockwise from `angle_min`, relative to the heading.
    pub fn laser_scan(&self) -> LaserScan {
        let lidar = &self.model.sensors.lidar;
        let p = &lidar.properties;
        let pose = self.pose();
        let origin = pose.transform(lidar.position[0], lidar.position[1]);
        let (angle_min, increment) = sensors::lidar_angles(p.fov, p.rays);
        // Rays are turned step by step rather than each through sin and cos: over a few
        // thousand rays the rounding stays below 1e-12 rad.
        let first = pose.theta + angle_min;
        let mut dir = (first.cos(), first.sin());
        let (step_sin, step_cos) = increment.sin_cos();
        let mut noise = [0.0; 2];
        let ranges = (0..p.rays)
            .map(|i| {
                if i % 2 == 0 && p.noise_stddev > 0.0 {
                    noise = sensors::gaussian_pair(
                        self.config.seed,
                        self.tick,
                        sensors::STREAM_LIDAR,
                        u64::from(i / 2),
                    );
                }
                let range = match self.cast_dir(origin, dir, p.range_max) {
                    Some(distance) => (distance + p.noise_stddev * noise[(i % 2) as usize])
                        .clamp(p.range_min, p.range_max),
                    None => p.range_max,
                };
                dir = (
                    dir.0 * step_cos - dir.1 * step_sin,
                    dir.0 * step_sin + dir.1 * step_cos,
                );
                range as f32
            })
            .collect();
        LaserScan {
            timestamp: self.time(),
            angle_min,
            angle_max: angle_min + increment * f64::from(p.rays.saturating_sub(1)),
            angle_increment: increment,
            range_min: p.range_min,
            range_max: p.range_max,
            ranges,
        }
    }

    /// An IMU reading in the robot frame.
    pub fn imu(&self) -> Imu {
        let p = &self.model.sensors.imu.properties;
        let noise =
            |index| sensors::gaussian(self.config.seed, self.tick, sensors::STREAM_IMU, index);
        Imu {
            timestamp: self.time(),
            yaw: self.pose().theta,
            angular_velocity_z: self.velocity().angular + p.gyro_noise_stddev * noise(0),
            linear_acceleration_x: self.accel_body.0 + p.accel_noise_stddev * noise(1),
            linear_acceleration_y: self.accel_body.1 + p.accel_noise_stddev * noise(2),
        }
    }

    /// Renders the first enabled camera, or `None` when the model has none.
    pub fn render_camera(&mut self) -> Option<Image> {
        let camera = self.model.primary_camera()?;
        let [width, height] = camera.properties.resolution;
        let mut image = Image::new(width, height);
        self.render_camera_into(&mut image);
        Some(image)
    }

    /// Renders the first enabled camera into `image`, resizing it to the camera's resolution;
    /// returns `false` (leaving `image` alone) when the model has no enabled camera.
    pub fn render_camera_into(&mut self, image: &mut Image) -> bool {
        let Some(camera) = self.model.primary_camera() else {
            return false;
        };
        let pose = self.pose();
        let (x, y) = pose.transform(camera.position[0], camera.position[1]);
        let view = CameraView {
            x,
            y,
            z: camera.position[2],
            heading: pose.theta,
            hfov: camera.properties.fov.to_radians(),
            pitch: camera.properties.pitch.to_radians(),
            width: camera.properties.resolution[0],
            height: camera.properties.resolution[1],
            far: camera.properties.far,
        };
        self.renderer.render(&self.solids, &view, image);
        image.timestamp_ns = (self.time() * 1e9).round() as u64;
        true
    }

    pub(crate) fn solids(&self) -> &[Solid] {
        &self.solids
    }
}

/// `from` moved toward `to` by at most `step`.
fn approach(from: f64, to: f64, step: f64) -> f64 {
    if (to - from).abs() <= step {
        to
    } else {
        from + step.copysign(to - from)
    }
}

#[cfg(test)]
mod tests;
