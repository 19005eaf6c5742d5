//! [`RobotModel`]: the simulated robot's body, drive and sensors, as `model.json` describes it.
//!
//! Lengths are metres, masses kilograms, angles degrees (in files) and rates hertz. Sensor
//! mounts are in the robot frame: x forward, y left, z up, origin at the centre of the
//! footprint on the floor. The schema, field by field, is `docs/simulation/MODEL_SCHEMA.md`.

use serde::{Deserialize, Serialize};

use crate::color::Color;

/// A simulated robot: what `simulation/models/<name>/model.json` describes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotModel {
    /// The model's name, such as `rover`.
    pub name: String,
    /// One line about the model.
    #[serde(default)]
    pub description: String,
    /// Mass, size and surface.
    pub physical_properties: PhysicalProperties,
    /// How it moves and how fast.
    pub locomotion: Locomotion,
    /// What it senses.
    pub sensors: Sensors,
}

/// Mass, size and surface of the robot's body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicalProperties {
    /// Kilograms.
    pub mass: f64,
    /// `[length, width, height]`, metres: length along the robot's x (forward), width along y.
    pub dimensions: [f64; 3],
    /// Coulomb friction coefficient of the body against walls and objects.
    pub friction: f64,
    /// Colour of the body in trajectory pictures.
    pub color: Color,
}

/// The drive: a differential drive with speed and acceleration limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Locomotion {
    /// The kind of drive; only `differential_drive` is simulated.
    #[serde(rename = "type")]
    pub kind: LocomotionKind,
    /// Fastest forward or backward speed, m/s; commands beyond it are clamped.
    pub max_linear_speed: f64,
    /// Fastest turn rate, rad/s; commands beyond it are clamped.
    pub max_angular_speed: f64,
    /// Largest change of forward speed, m/s².
    pub max_linear_acceleration: f64,
    /// Largest change of turn rate, rad/s².
    pub max_angular_acceleration: f64,
    /// Wheel radius, m (for the wheel speeds in the simulator state).
    pub wheel_radius: f64,
    /// Distance between the left and right wheels, m.
    pub wheel_base: f64,
}

/// The kinds of drive a model can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum LocomotionKind {
    /// Two driven wheels on one axle: forward speed and turn rate, no sideways motion.
    DifferentialDrive,
}

/// The robot's sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensors {
    /// RGB cameras; the first enabled one is published on `/camera/rgb`.
    pub cameras: Vec<Camera>,
    /// The front obstacle-distance sensor (`/sensors/obstacle`).
    pub obstacle: ObstacleSensor,
    /// The planar lidar (`/scan`).
    pub lidar: Lidar,
    /// The inertial measurement unit (`/imu`).
    pub imu: ImuSensor,
}

/// An RGB camera rendered on the CPU.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Name, such as `CameraFront`; local files override a camera by naming it.
    pub name: String,
    /// Whether frames are rendered.
    pub enabled: bool,
    /// Mount `[x, y, z]` in the robot frame, m.
    pub position: [f64; 3],
    /// Optics and rate.
    pub properties: CameraProperties,
}

/// Optics and rate of a [`Camera`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraProperties {
    /// Horizontal field of view, degrees (pixels are square, so the vertical one follows).
    pub fov: f64,
    /// `[width, height]`, pixels.
    pub resolution: [u32; 2],
    /// Frames per simulated second.
    pub rate_hz: f64,
    /// Farthest distance drawn, m; beyond it is sky or floor.
    pub far: f64,
    /// Downward tilt, degrees (0 looks level).
    pub pitch: f64,
}

/// Distance to the nearest thing ahead, over a narrow cone of rays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSensor {
    /// Name, such as `ObstacleFront`.
    pub name: String,
    /// Whether readings are produced.
    pub enabled: bool,
    /// Mount `[x, y, z]` in the robot frame, m.
    pub position: [f64; 3],
    /// Range and cone.
    pub properties: ObstacleProperties,
}

/// Range, cone and rate of an [`ObstacleSensor`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleProperties {
    /// Longest distance measured, m; read when nothing is nearer.
    pub range: f64,
    /// Full opening angle of the cone, degrees, centred on the heading.
    pub cone: f64,
    /// Rays spread evenly across the cone (1 casts only straight ahead).
    pub rays: u32,
    /// Readings per simulated second.
    pub rate_hz: f64,
    /// Standard deviation of Gaussian noise added to each reading, m.
    pub noise_stddev: f64,
}

/// A planar lidar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lidar {
    /// Name, such as `Lidar`.
    pub name: String,
    /// Whether scans are produced.
    pub enabled: bool,
    /// Mount `[x, y, z]` in the robot frame, m.
    pub position: [f64; 3],
    /// Rays, range and rate.
    pub properties: LidarProperties,
}

/// Rays, range and rate of a [`Lidar`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarProperties {
    /// Rays per scan.
    pub rays: u32,
    /// Angle swept, degrees, centred on the heading; 360 is a full circle.
    pub fov: f64,
    /// Shortest range reported, m.
    pub range_min: f64,
    /// Longest range reported, m; rays that hit nothing read this.
    pub range_max: f64,
    /// Scans per simulated second.
    pub rate_hz: f64,
    /// Standard deviation of Gaussian noise added to each range, m.
    pub noise_stddev: f64,
}

/// An inertial measurement unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuSensor {
    /// Name, such as `IMU`.
    pub name: String,
    /// Whether readings are produced.
    pub enabled: bool,
    /// Rate and noise.
    pub properties: ImuProperties,
}

/// Rate and noise of an [`ImuSensor`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuProperties {
    /// Readings per simulated second.
    pub rate_hz: f64,
    /// Standard deviation of the turn-rate noise, rad/s.
    pub gyro_noise_stddev: f64,
    /// Standard deviation of the acceleration noise, m/s².
    pub accel_noise_stddev: f64,
}

impl RobotModel {
    /// Length (x) and width (y) of the footprint, m.
    pub fn footprint(&self) -> (f64, f64) {
        let [length, width, _] = self.physical_properties.dimensions;
        (length, width)
    }

    /// The first enabled camera, the one published on `/camera/rgb`.
    pub fn primary_camera(&self) -> Option<&Camera> {
        self.sensors.cameras.iter().find(|c| c.enabled)
    }
}
