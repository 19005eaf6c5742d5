//! Loading a [`RobotModel`]: a built-in model, with a local `model.json` merged over it.
//!
//! The local file is read into patch types whose every field is optional and unknown fields
//! are refused, so a misspelt field is reported at its line and column with a "did you mean".
//! Objects merge field by field; `sensors.cameras` merges by camera `name` (a new name adds a
//! camera that starts from the built-in's first camera).

use std::path::Path;

use mecha10_core::bounded::ranges;
use mecha10_jsonc::{Document, Error, JsonPath};
use serde::Deserialize;

use crate::error::{Result, SimError};
use crate::loading::{self, set, Checker};
use crate::model::{Camera, LocomotionKind, RobotModel};

const PREFIX: &str = "@mecha10/simulation-models/";

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelPatch {
    name: Option<String>,
    description: Option<String>,
    physical_properties: Option<PhysicalPatch>,
    locomotion: Option<LocomotionPatch>,
    sensors: Option<SensorsPatch>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PhysicalPatch {
    mass: Option<f64>,
    dimensions: Option<[f64; 3]>,
    friction: Option<f64>,
    color: Option<crate::Color>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LocomotionPatch {
    #[serde(rename = "type")]
    kind: Option<LocomotionKind>,
    max_linear_speed: Option<f64>,
    max_angular_speed: Option<f64>,
    max_linear_acceleration: Option<f64>,
    max_angular_acceleration: Option<f64>,
    wheel_radius: Option<f64>,
    wheel_base: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorsPatch {
    cameras: Option<Vec<CameraPatch>>,
    obstacle: Option<SensorPatch<ObstaclePropsPatch>>,
    lidar: Option<SensorPatch<LidarPropsPatch>>,
    imu: Option<ImuPatch>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraPatch {
    name: Option<String>,
    enabled: Option<bool>,
    position: Option<[f64; 3]>,
    properties: Option<CameraPropsPatch>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraPropsPatch {
    fov: Option<f64>,
    resolution: Option<[u32; 2]>,
    rate_hz: Option<f64>,
    far: Option<f64>,
    pitch: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorPatch<P> {
    name: Option<String>,
    enabled: Option<bool>,
    position: Option<[f64; 3]>,
    properties: Option<P>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstaclePropsPatch {
    range: Option<f64>,
    cone: Option<f64>,
    rays: Option<u32>,
    rate_hz: Option<f64>,
    noise_stddev: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LidarPropsPatch {
    rays: Option<u32>,
    fov: Option<f64>,
    range_min: Option<f64>,
    range_max: Option<f64>,
    rate_hz: Option<f64>,
    noise_stddev: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImuPatch {
    name: Option<String>,
    enabled: Option<bool>,
    properties: Option<ImuPropsPatch>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImuPropsPatch {
    rate_hz: Option<f64>,
    gyro_noise_stddev: Option<f64>,
    accel_noise_stddev: Option<f64>,
}

impl RobotModel {
    /// Names of the built-in models.
    pub fn builtin_names() -> Vec<&'static str> {
        loading::BUILTIN_MODELS.iter().map(|(n, _, _)| *n).collect()
    }

    /// The built-in model `name`: `rover` or `@mecha10/simulation-models/rover`.
    ///
    /// ```
    /// let rover = mecha10_sim::RobotModel::builtin("@mecha10/simulation-models/rover")?;
    /// assert_eq!(rover.physical_properties.dimensions, [0.5, 0.3, 0.2]);
    /// # Ok::<(), mecha10_sim::SimError>(())
    /// ```
    pub fn builtin(name: &str) -> Result<RobotModel> {
        let doc = builtin_doc(name)?;
        build(&doc, None)
    }

    /// The built-in model `builtin` with the local file `local` (when given) merged over it.
    pub fn load(builtin: &str, local: Option<&Path>) -> Result<RobotModel> {
        let base = builtin_doc(builtin)?;
        match local {
            Some(path) => build(&base, Some(&loading::read(path)?)),
            None => build(&base, None),
        }
    }

    /// The built-in model `builtin` with an already parsed local `model.json` merged over it.
    pub fn with_overrides(builtin: &str, local: &Document) -> Result<RobotModel> {
        build(&builtin_doc(builtin)?, Some(local))
    }
}

fn builtin_doc(name: &str) -> Result<Document> {
    loading::builtin(loading::BUILTIN_MODELS, PREFIX, name, |name, suggestion| {
        SimError::UnknownModel { name, suggestion }
    })
}

fn build(base: &Document, local: Option<&Document>) -> Result<RobotModel> {
    let mut model: RobotModel = base.deserialize()?;
    let mut camera_paths: Vec<JsonPath> = (0..model.sensors.cameras.len())
        .map(|i| JsonPath::root().key("sensors").key("cameras").index(i))
        .collect();
    if let Some(doc) = local {
        let patch: ModelPatch = doc.deserialize()?;
        apply(&mut model, patch, doc, &mut camera_paths)?;
    }
    validate(
        &model,
        &Checker {
            builtin: base,
            local,
        },
        &camera_paths,
    )?;
    Ok(model)
}

fn apply(
    model: &mut RobotModel,
    patch: ModelPatch,
    doc: &Document,
    camera_paths: &mut Vec<JsonPath>,
) -> Result<()> {
    set(&mut model.name, patch.name);
    set(&mut model.description, patch.description);
    if let Some(p) = patch.physical_properties {
        let m = &mut model.physical_properties;
        set(&mut m.mass, p.mass);
        set(&mut m.dimensions, p.dimensions);
        set(&mut m.friction, p.friction);
        set(&mut m.color, p.color);
    }
    if let Some(p) = patch.locomotion {
        let l = &mut model.locomotion;
        set(&mut l.kind, p.kind);
        set(&mut l.max_linear_speed, p.max_linear_speed);
        set(&mut l.max_angular_speed, p.max_angular_speed);
        set(&mut l.max_linear_acceleration, p.max_linear_acceleration);
        set(&mut l.max_angular_acceleration, p.max_angular_acceleration);
        set(&mut l.wheel_radius, p.wheel_radius);
        set(&mut l.wheel_base, p.wheel_base);
    }
    let Some(sensors) = patch.sensors else {
        return Ok(());
    };
    let template = model.sensors.cameras.first().cloned();
    for (j, cp) in sensors.cameras.into_iter().flatten().enumerate() {
        let path = JsonPath::root().key("sensors").key("cameras").index(j);
        let index = match &cp.name {
            Some(name) => model.sensors.cameras.iter().position(|c| &c.name == name),
            None if j < model.sensors.cameras.len() => Some(j),
            None => {
                return Err(Error::at(
                    doc,
                    &path,
                    "a new camera needs a `name`",
                    Some(
                        "name an existing camera, such as \"CameraFront\", to change it".to_owned(),
                    ),
                )
                .into())
            }
        };
        let index = match index {
            Some(index) => index,
            None => {
                let Some(mut camera) = template.clone() else {
                    return Err(Error::at(
                        doc,
                        &path,
                        "this model has no camera to start a new one from",
                        None,
                    )
                    .into());
                };
                camera.name = cp.name.clone().unwrap_or_default();
                model.sensors.cameras.push(camera);
                camera_paths.push(path.clone());
                model.sensors.cameras.len() - 1
            }
        };
        camera_paths[index] = path;
        apply_camera(&mut model.sensors.cameras[index], cp);
    }
    if let Some(p) = sensors.obstacle {
        let s = &mut model.sensors.obstacle;
        set(&mut s.name, p.name);
        set(&mut s.enabled, p.enabled);
        set(&mut s.position, p.position);
        if let Some(q) = p.properties {
            let t = &mut s.properties;
            set(&mut t.range, q.range);
            set(&mut t.cone, q.cone);
            set(&mut t.rays, q.rays);
            set(&mut t.rate_hz, q.rate_hz);
            set(&mut t.noise_stddev, q.noise_stddev);
        }
    }
    if let Some(p) = sensors.lidar {
        let s = &mut model.sensors.lidar;
        set(&mut s.name, p.name);
        set(&mut s.enabled, p.enabled);
        set(&mut s.position, p.position);
        if let Some(q) = p.properties {
            let t = &mut s.properties;
            set(&mut t.rays, q.rays);
            set(&mut t.fov, q.fov);
            set(&mut t.range_min, q.range_min);
            set(&mut t.range_max, q.range_max);
            set(&mut t.rate_hz, q.rate_hz);
            set(&mut t.noise_stddev, q.noise_stddev);
        }
    }
    if let Some(p) = sensors.imu {
        let s = &mut model.sensors.imu;
        set(&mut s.name, p.name);
        set(&mut s.enabled, p.enabled);
        if let Some(q) = p.properties {
            let t = &mut s.properties;
            set(&mut t.rate_hz, q.rate_hz);
            set(&mut t.gyro_noise_stddev, q.gyro_noise_stddev);
            set(&mut t.accel_noise_stddev, q.accel_noise_stddev);
        }
    }
    Ok(())
}

fn apply_camera(camera: &mut Camera, patch: CameraPatch) {
    set(&mut camera.name, patch.name);
    set(&mut camera.enabled, patch.enabled);
    set(&mut camera.position, patch.position);
    if let Some(p) = patch.properties {
        let t = &mut camera.properties;
        set(&mut t.fov, p.fov);
        set(&mut t.resolution, p.resolution);
        set(&mut t.rate_hz, p.rate_hz);
        set(&mut t.far, p.far);
        set(&mut t.pitch, p.pitch);
    }
}

/// Largest camera side, pixels: a frame beyond it is a mistake, not a wish.
const MAX_RESOLUTION: u32 = 8192;

fn validate(model: &RobotModel, check: &Checker<'_>, camera_paths: &[JsonPath]) -> Result<()> {
    const DEGREES: &str = "an angle in degrees";
    const COUNT: &str = "a count";
    let root = JsonPath::root();
    let phys = root.clone().key("physical_properties");
    check.range(
        &phys.clone().key("mass"),
        model.physical_properties.mass,
        &ranges::MASS,
    )?;
    for (i, d) in model.physical_properties.dimensions.iter().enumerate() {
        check.range(
            &phys.clone().key("dimensions").index(i),
            *d,
            &ranges::ROBOT_SIZE,
        )?;
    }
    check.range(
        &phys.clone().key("friction"),
        model.physical_properties.friction,
        &ranges::COEFFICIENT,
    )?;
    let loco = root.clone().key("locomotion");
    let l = &model.locomotion;
    for (field, value, range) in [
        ("max_linear_speed", l.max_linear_speed, &ranges::SPEED_LIMIT),
        (
            "max_angular_speed",
            l.max_angular_speed,
            &ranges::SPEED_LIMIT,
        ),
        (
            "max_linear_acceleration",
            l.max_linear_acceleration,
            &ranges::ACCELERATION_LIMIT,
        ),
        (
            "max_angular_acceleration",
            l.max_angular_acceleration,
            &ranges::ACCELERATION_LIMIT,
        ),
        ("wheel_radius", l.wheel_radius, &ranges::ROBOT_SIZE),
        ("wheel_base", l.wheel_base, &ranges::ROBOT_SIZE),
    ] {
        check.range(&loco.clone().key(field), value, range)?;
    }
    let sensors = root.key("sensors");
    for (i, camera) in model.sensors.cameras.iter().enumerate() {
        let path = &camera_paths[i];
        let props = path.clone().key("properties");
        check.within(
            &props.clone().key("fov"),
            camera.properties.fov,
            DEGREES,
            1.0,
            179.0,
        )?;
        for (k, side) in camera.properties.resolution.iter().enumerate() {
            check.within(
                &props.clone().key("resolution").index(k),
                f64::from(*side),
                "a number of pixels",
                1.0,
                f64::from(MAX_RESOLUTION),
            )?;
        }
        check.range(
            &props.clone().key("rate_hz"),
            camera.properties.rate_hz,
            &ranges::RATE,
        )?;
        check.range(
            &props.clone().key("far"),
            camera.properties.far,
            &ranges::DISTANCE,
        )?;
        check.within(
            &props.clone().key("pitch"),
            camera.properties.pitch,
            DEGREES,
            -80.0,
            80.0,
        )?;
        if model.sensors.cameras[..i]
            .iter()
            .any(|c| c.name == camera.name)
        {
            return Err(check.fail(
                &[path.clone().key("name")],
                format!("a second camera named `{}`", camera.name),
            ));
        }
    }
    let obstacle = sensors.clone().key("obstacle").key("properties");
    let o = &model.sensors.obstacle.properties;
    check.range(&obstacle.clone().key("range"), o.range, &ranges::DISTANCE)?;
    check.within(&obstacle.clone().key("cone"), o.cone, DEGREES, 0.0, 179.0)?;
    check.within(
        &obstacle.clone().key("rays"),
        f64::from(o.rays),
        COUNT,
        1.0,
        64.0,
    )?;
    check.range(&obstacle.clone().key("rate_hz"), o.rate_hz, &ranges::RATE)?;
    check.range(
        &obstacle.clone().key("noise_stddev"),
        o.noise_stddev,
        &ranges::COEFFICIENT,
    )?;
    let lidar = sensors.clone().key("lidar").key("properties");
    let p = &model.sensors.lidar.properties;
    check.within(
        &lidar.clone().key("rays"),
        f64::from(p.rays),
        COUNT,
        1.0,
        8192.0,
    )?;
    check.within(&lidar.clone().key("fov"), p.fov, DEGREES, 1.0, 360.0)?;
    check.range(
        &lidar.clone().key("range_min"),
        p.range_min,
        &ranges::DISTANCE.or_zero(),
    )?;
    check.range(
        &lidar.clone().key("range_max"),
        p.range_max,
        &ranges::DISTANCE,
    )?;
    if p.range_min >= p.range_max {
        return Err(check.fail(
            &[
                lidar.clone().key("range_min"),
                lidar.clone().key("range_max"),
            ],
            format!(
                "range_min ({}) must be less than range_max ({})",
                p.range_min, p.range_max
            ),
        ));
    }
    check.range(&lidar.clone().key("rate_hz"), p.rate_hz, &ranges::RATE)?;
    check.range(
        &lidar.clone().key("noise_stddev"),
        p.noise_stddev,
        &ranges::COEFFICIENT,
    )?;
    let imu = sensors.key("imu").key("properties");
    let m = &model.sensors.imu.properties;
    check.range(&imu.clone().key("rate_hz"), m.rate_hz, &ranges::RATE)?;
    check.range(
        &imu.clone().key("gyro_noise_stddev"),
        m.gyro_noise_stddev,
        &ranges::COEFFICIENT,
    )?;
    check.range(
        &imu.key("accel_noise_stddev"),
        m.accel_noise_stddev,
        &ranges::COEFFICIENT,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests;
