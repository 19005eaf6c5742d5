//! [`RobotModel`]: the simulated robot's body, drive and sensors, as `model.json` describes it.
//!
//! Lengths are metres, masses kilograms, angles degrees (in files) and rates hertz. Sensor
//! mounts are in the robot frame: x forward, y left, z up, origin at the centre of the
//! footprint on the floor. The schema, field by field, is `docs/simulation/MODEL_SCHEMA.md`.

use mecha10_core::bounded::{ranges, Range};
use serde::{Deserialize, Serialize};

use crate::color::Color;
use crate::loading::{Checked, Fields, Invalid};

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

const DEGREES: &str = "an angle in degrees";
/// A camera's horizontal field of view.
const CAMERA_FOV: Range = Range::new(DEGREES, 1.0, 179.0);
/// A camera's side, pixels: a frame beyond 4096 is a mistake, not a wish.
const RESOLUTION: Range = Range::new("a number of pixels", 1.0, 4096.0);
/// A camera frame's pixels, at most: 2 Mpx, past 1920×1080. At 2 to 4 ns a pixel (320×240
/// in 153–300 µs on a 2-vCPU EPYC), such a frame takes 4–8 ms, and a 10 Hz camera over a
/// 60 s batch 2.5–5 s; 8192×8192 took minutes.
const MAX_CAMERA_PIXELS: u64 = 2_097_152;
/// A camera's downward tilt.
const PITCH: Range = Range::new(DEGREES, -80.0, 80.0);
/// The obstacle sensor's full opening angle.
const CONE: Range = Range::new(DEGREES, 0.0, 179.0);
const OBSTACLE_RAYS: Range = Range::new("a count", 1.0, 64.0);
const LIDAR_RAYS: Range = Range::new("a count", 1.0, 8192.0);
const LIDAR_FOV: Range = Range::new(DEGREES, 1.0, 360.0);

// The rules a model's values keep beyond their types, as `docs/simulation/MODEL_SCHEMA.md`
// lists them; each `check` takes where its object is in the model.
impl RobotModel {
    /// Every value within its documented range.
    pub(crate) fn check(&self) -> Checked {
        self.physical_properties
            .check(&Fields::top("physical_properties"))?;
        self.locomotion.check(&Fields::top("locomotion"))?;
        self.sensors.check(&Fields::top("sensors"))
    }
}

impl PhysicalProperties {
    fn check(&self, at: &Fields) -> Checked {
        at.range("mass", self.mass, &ranges::MASS)?;
        at.each("dimensions", self.dimensions, &ranges::ROBOT_SIZE)?;
        at.range("friction", self.friction, &ranges::COEFFICIENT)
    }
}

impl Locomotion {
    fn check(&self, at: &Fields) -> Checked {
        at.range(
            "max_linear_speed",
            self.max_linear_speed,
            &ranges::SPEED_LIMIT,
        )?;
        at.range(
            "max_angular_speed",
            self.max_angular_speed,
            &ranges::SPEED_LIMIT,
        )?;
        let acceleration = &ranges::ACCELERATION_LIMIT;
        at.range(
            "max_linear_acceleration",
            self.max_linear_acceleration,
            acceleration,
        )?;
        at.range(
            "max_angular_acceleration",
            self.max_angular_acceleration,
            acceleration,
        )?;
        at.range("wheel_radius", self.wheel_radius, &ranges::ROBOT_SIZE)?;
        at.range("wheel_base", self.wheel_base, &ranges::ROBOT_SIZE)
    }
}

impl Sensors {
    fn check(&self, at: &Fields) -> Checked {
        let cameras = at.path("cameras");
        for (i, camera) in self.cameras.iter().enumerate() {
            let at = Fields::at(cameras.clone().index(i));
            camera.properties.check(&at.object("properties"))?;
            if self.cameras[..i].iter().any(|c| c.name == camera.name) {
                return Err(Invalid::new(
                    vec![at.path("name")],
                    format!("a second camera named `{}`", camera.name),
                ));
            }
        }
        self.obstacle
            .properties
            .check(&at.object("obstacle").object("properties"))?;
        self.lidar
            .properties
            .check(&at.object("lidar").object("properties"))?;
        self.imu
            .properties
            .check(&at.object("imu").object("properties"))
    }
}

impl CameraProperties {
    fn check(&self, at: &Fields) -> Checked {
        at.range("fov", self.fov, &CAMERA_FOV)?;
        at.each("resolution", self.resolution.map(f64::from), &RESOLUTION)?;
        let [width, height] = self.resolution;
        let pixels = u64::from(width) * u64::from(height);
        if pixels > MAX_CAMERA_PIXELS {
            return Err(crate::loading::Invalid::new(
                vec![at.path("resolution")],
                format!(
                    "{width}×{height} is {pixels} pixels; the CPU renderer draws at most {MAX_CAMERA_PIXELS} a frame (1920×1080 is 2 073 600), which takes it 4 to 8 ms"
                ),
            ));
        }
        at.range("rate_hz", self.rate_hz, &ranges::RATE)?;
        at.range("far", self.far, &ranges::DISTANCE)?;
        at.range("pitch", self.pitch, &PITCH)
    }
}

impl ObstacleProperties {
    fn check(&self, at: &Fields) -> Checked {
        at.range("range", self.range, &ranges::DISTANCE)?;
        at.range("cone", self.cone, &CONE)?;
        at.range("rays", f64::from(self.rays), &OBSTACLE_RAYS)?;
        at.range("rate_hz", self.rate_hz, &ranges::RATE)?;
        at.range("noise_stddev", self.noise_stddev, &ranges::COEFFICIENT)
    }
}

impl LidarProperties {
    fn check(&self, at: &Fields) -> Checked {
        at.range("rays", f64::from(self.rays), &LIDAR_RAYS)?;
        at.range("fov", self.fov, &LIDAR_FOV)?;
        at.range("range_min", self.range_min, &ranges::DISTANCE.or_zero())?;
        at.range("range_max", self.range_max, &ranges::DISTANCE)?;
        if self.range_min >= self.range_max {
            return Err(Invalid::new(
                vec![at.path("range_min"), at.path("range_max")],
                format!(
                    "range_min ({}) must be less than range_max ({})",
                    self.range_min, self.range_max
                ),
            ));
        }
        at.range("rate_hz", self.rate_hz, &ranges::RATE)?;
        at.range("noise_stddev", self.noise_stddev, &ranges::COEFFICIENT)
    }
}

impl ImuProperties {
    fn check(&self, at: &Fields) -> Checked {
        at.range("rate_hz", self.rate_hz, &ranges::RATE)?;
        at.range(
            "gyro_noise_stddev",
            self.gyro_noise_stddev,
            &ranges::COEFFICIENT,
        )?;
        at.range(
            "accel_noise_stddev",
            self.accel_noise_stddev,
            &ranges::COEFFICIENT,
        )
    }
}
