use super::*;
use crate::model::LocomotionKind;

/// The README's `simulation/models/rover/model.json`, comments and all.
const SPEC_MODEL: &str = r#"{
"name": "rover",
"locomotion": {
"max_linear_speed": 1.0, // Faster robot
"max_angular_speed": 2.0
},
"sensors": {
"cameras": [
{
"name": "CameraFront",
"properties": {
"fov": 90.0, // Wider field of view
"resolution": [1280, 720] // Higher resolution
}
}
]
}
}
"#;

fn local(text: &str) -> Document {
    Document::parse("simulation/models/rover/model.json", text).unwrap()
}

fn error(text: &str) -> String {
    RobotModel::with_overrides("rover", &local(text))
        .unwrap_err()
        .to_string()
}

#[test]
fn builtin_rover_is_the_readme_rover() {
    let rover = RobotModel::builtin("rover").unwrap();
    assert_eq!(rover.name, "rover");
    assert_eq!(rover.physical_properties.dimensions, [0.5, 0.3, 0.2]);
    assert_eq!(rover.locomotion.kind, LocomotionKind::DifferentialDrive);
    assert_eq!(rover.sensors.cameras[0].name, "CameraFront");
    assert_eq!(rover.sensors.lidar.properties.rays, 360);
    assert_eq!(
        RobotModel::builtin("@mecha10/simulation-models/rover").unwrap(),
        rover
    );
}

#[test]
fn spec_model_json_overrides_only_what_it_names() {
    let builtin = RobotModel::builtin("rover").unwrap();
    let merged =
        RobotModel::with_overrides("@mecha10/simulation-models/rover", &local(SPEC_MODEL)).unwrap();
    let mut expected = builtin.clone();
    expected.locomotion.max_linear_speed = 1.0;
    expected.locomotion.max_angular_speed = 2.0;
    expected.sensors.cameras[0].properties.fov = 90.0;
    expected.sensors.cameras[0].properties.resolution = [1280, 720];
    assert_eq!(merged, expected);
}

#[test]
fn a_camera_with_a_new_name_is_added_from_the_front_camera() {
    let merged = RobotModel::with_overrides(
        "rover",
        &local(
            r#"{"sensors": {"cameras": [{"name": "CameraRear", "position": [-0.25, 0, 0.15]}]}}"#,
        ),
    )
    .unwrap();
    let cameras = &merged.sensors.cameras;
    assert_eq!(cameras.len(), 2);
    assert_eq!(cameras[1].name, "CameraRear");
    assert_eq!(cameras[1].position, [-0.25, 0.0, 0.15]);
    assert_eq!(cameras[1].properties, cameras[0].properties);
    assert_eq!(
        merged.primary_camera().map(|c| c.name.as_str()),
        Some("CameraFront")
    );
}

#[test]
fn unknown_field_is_named_with_line_column_and_a_suggestion() {
    let text = "{\n  \"locomotion\": {\n    \"max_linear_sped\": 1.0\n  }\n}\n";
    assert_eq!(
        error(text),
        "simulation/models/rover/model.json:3:5: locomotion.max_linear_sped: unknown field \
         `max_linear_sped`; did you mean `max_linear_speed`?"
    );
}

#[test]
fn wrong_type_is_named_with_its_path() {
    let text = "{\n  \"sensors\": {\"cameras\": [{\"name\": \"CameraFront\",\n    \"properties\": {\"fov\": \"wide\"}}]}\n}";
    let message = error(text);
    assert!(
        message.starts_with(
            "simulation/models/rover/model.json:3:27: sensors.cameras[0].properties.fov: expected"
        ),
        "{message}"
    );
}

#[test]
fn out_of_range_value_points_at_the_local_file() {
    let text = "{\n  \"sensors\": {\n    \"lidar\": {\"properties\": {\"range_min\": 20}}\n  }\n}";
    assert_eq!(
        error(text),
        "simulation/models/rover/model.json:3:43: sensors.lidar.properties.range_min: \
         range_min (20) must be less than range_max (12)"
    );
    let text = "{\"physical_properties\": {\"mass\": -5}}";
    assert_eq!(
        error(text),
        "simulation/models/rover/model.json:1:34: physical_properties.mass: expected a mass in kg from 0.01 to 10000, found the number -5"
    );
}

#[test]
fn bad_colour_and_unknown_drive_are_located() {
    let message = error(r#"{"physical_properties": {"color": "blue"}}"#);
    assert!(
        message.contains("1:35: physical_properties.color"),
        "{message}"
    );
    assert!(message.contains("#FF8800"), "{message}");
    let message = error(r#"{"locomotion": {"type": "diferential_drive"}}"#);
    assert!(message.contains("locomotion.type"), "{message}");
    assert!(
        message.contains("did you mean `differential_drive`"),
        "{message}"
    );
}

#[test]
fn unknown_builtin_model_suggests_the_closest() {
    let e = RobotModel::builtin("@mecha10/simulation-models/rovr").unwrap_err();
    assert_eq!(
        e.to_string(),
        "unknown simulation model `@mecha10/simulation-models/rovr`; did you mean `rover`?"
    );
}

#[test]
fn load_reads_the_local_file_and_names_it_in_errors() {
    let dir = std::env::temp_dir().join(format!("mecha10-sim-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.json");
    std::fs::write(&path, SPEC_MODEL).unwrap();
    let model = RobotModel::load("rover", Some(&path)).unwrap();
    assert_eq!(model.locomotion.max_linear_speed, 1.0);
    std::fs::write(&path, "{\"sensors\": {\"imu\": {\"rate\": 5}}}").unwrap();
    let message = RobotModel::load("rover", Some(&path))
        .unwrap_err()
        .to_string();
    assert!(
        message.starts_with(&format!(
            "{}:1:22: sensors.imu.rate: unknown field",
            path.display()
        )),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_camera_entry_is_blamed_where_it_is_written_not_where_it_lands() {
    // The rear camera is the model's second camera and the file's first entry.
    let text = "{\"sensors\": {\"cameras\": [\n  {\"name\": \"CameraRear\", \"properties\": {\"fov\": 200}}\n]}}";
    assert_eq!(
        error(text),
        "simulation/models/rover/model.json:2:48: sensors.cameras[0].properties.fov: \
         expected an angle in degrees from 1 to 179, found the number 200"
    );
    let message = error(r#"{"sensors": {"cameras": [{"name": "CameraRear", "fov": 90}]}}"#);
    assert!(
        message.starts_with(
            "simulation/models/rover/model.json:1:49: sensors.cameras[0].fov: unknown field `fov`"
        ),
        "{message}"
    );
}

#[test]
fn a_camera_without_a_name_changes_the_one_at_its_place_and_cannot_be_new() {
    let merged = RobotModel::with_overrides(
        "rover",
        &local(r#"{"sensors": {"cameras": [{"enabled": false}]}}"#),
    )
    .unwrap();
    assert!(!merged.sensors.cameras[0].enabled);
    assert_eq!(merged.sensors.cameras.len(), 1);
    let e = RobotModel::with_overrides(
        "rover",
        &local(r#"{"sensors": {"cameras": [{}, {"enabled": false}]}}"#),
    )
    .unwrap_err();
    let SimError::Config(e) = e else {
        panic!("{e}")
    };
    assert_eq!(
        e.to_string(),
        "simulation/models/rover/model.json:1:30: sensors.cameras[1]: a new camera needs a `name`"
    );
    assert_eq!(
        e.hint(),
        Some("name an existing camera, such as \"CameraFront\", to change it")
    );
}

#[test]
fn null_is_refused_rather_than_read_as_keep_the_builtin() {
    let message = error(r#"{"locomotion": {"max_linear_speed": null}}"#);
    assert!(
        message.starts_with(
            "simulation/models/rover/model.json:1:37: locomotion.max_linear_speed: expected"
        ),
        "{message}"
    );
}

#[test]
fn a_camera_the_renderer_cannot_draw_in_time_is_refused_and_two_of_one_name_too() {
    let message = error(
        r#"{"sensors": {"cameras": [{"name": "CameraFront", "properties": {"resolution": [4096, 4096]}}]}}"#,
    );
    assert!(
        message.contains("sensors.cameras[0].properties.resolution: 4096×4096 is 16777216 pixels; the CPU renderer draws at most 2097152"),
        "{message}"
    );
    let message = error(
        r#"{"sensors": {"cameras": [{"name": "CameraFront", "properties": {"resolution": [8192, 8192]}}]}}"#,
    );
    assert!(message.contains("resolution[0]"), "{message}");
    let full_hd = r#"{"sensors": {"cameras": [{"name": "CameraFront", "properties": {"resolution": [1920, 1080]}}]}}"#;
    assert!(RobotModel::with_overrides("rover", &local(full_hd)).is_ok());
    let message = error(r#"{"sensors": {"cameras": [{"name": "Side"}, {"name": "Side"}]}}"#);
    assert!(
        message.contains(
            "sensors.cameras[1].name: a second camera named `Side` in this file (the first is [0])"
        ),
        "{message}"
    );
}
