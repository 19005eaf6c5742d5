use super::*;
use crate::color::Color;
use crate::environment::ObjectKind;

/// The README's `simulation/environments/basic_arena/environment.json`, comments and all.
const SPEC_ENVIRONMENT: &str = r##"{
"name": "basic_arena",
"dimensions": {
"arena_size": [15.0, 15.0], // Larger arena
"arena_height": 4.0
},
"lighting": {
"directional": {
"energy": 1.5 // Brighter
}
},
"spawn_points": [
{"position": [0, 0.5, 0], "rotation": [0, 0, 0]},
{"position": [5, 0.5, 5], "rotation": [0, 180, 0]}
],
"objects": [
{
"type": "box",
"position": [3, 0.5, 3],
"scale": [2, 2, 2], // Large obstacle
"properties": {"color": "#FF0000"}
}
]
}
"##;

fn local(text: &str) -> Document {
    Document::parse("simulation/environments/basic_arena/environment.json", text).unwrap()
}

fn error(text: &str) -> String {
    Environment::with_overrides("basic_arena", &local(text))
        .unwrap_err()
        .to_string()
}

#[test]
fn builtin_basic_arena_is_ten_by_ten_with_spawn_points() {
    let arena = Environment::builtin("@mecha10/simulation-environments/basic_arena").unwrap();
    assert_eq!(arena.dimensions.arena_size, [10.0, 10.0]);
    assert!(arena.spawn_points.len() >= 2);
    assert!(arena.objects.is_empty());
}

#[test]
fn spec_environment_json_overrides_only_what_it_names() {
    let builtin = Environment::builtin("basic_arena").unwrap();
    let merged = Environment::with_overrides("basic_arena", &local(SPEC_ENVIRONMENT)).unwrap();
    assert_eq!(merged.dimensions.arena_size, [15.0, 15.0]);
    assert_eq!(merged.dimensions.arena_height, 4.0);
    assert_eq!(
        merged.dimensions.wall_thickness,
        builtin.dimensions.wall_thickness
    );
    assert_eq!(merged.lighting.directional.energy, 1.5);
    assert_eq!(
        merged.lighting.directional.direction,
        builtin.lighting.directional.direction
    );
    assert_eq!(merged.lighting.ambient, builtin.lighting.ambient);
    assert_eq!(merged.appearance, builtin.appearance);
    assert_eq!(merged.spawn_points.len(), 2);
    let second = merged.spawn_points[1].pose();
    assert_eq!((second.x, second.y), (5.0, -5.0));
    assert!((second.theta - std::f64::consts::PI).abs() < 1e-12);
    let object = &merged.objects[0];
    assert_eq!(object.kind, ObjectKind::Box);
    assert_eq!(object.scale, [2.0, 2.0, 2.0]);
    assert_eq!(object.properties.color, Color::rgb(255, 0, 0));
    assert_eq!(object.rotation, [0.0, 0.0, 0.0]);
}

#[test]
fn unknown_field_in_an_object_is_located_with_a_suggestion() {
    let text = "{\n  \"objects\": [\n    {\"type\": \"box\", \"position\": [1, 0.5, 1], \"scael\": [1, 1, 1]}\n  ]\n}";
    assert_eq!(
        error(text),
        "simulation/environments/basic_arena/environment.json:3:46: objects[0].scael: unknown field \
         `scael`; did you mean `scale`?"
    );
}

#[test]
fn unknown_object_type_and_missing_position_are_located() {
    let message = error(r#"{"objects": [{"type": "sphere", "position": [0, 0, 0]}]}"#);
    assert!(
        message.contains(":1:23: objects[0].type: unknown variant `sphere`"),
        "{message}"
    );
    let message = error(r#"{"spawn_points": [{"rotation": [0, 90, 0]}]}"#);
    assert!(message.contains("spawn_points[0]"), "{message}");
    assert!(message.contains("missing field `position`"), "{message}");
}

#[test]
fn spawn_point_outside_the_arena_is_refused_where_it_is_written() {
    let text = "{\n  \"spawn_points\": [\n    {\"position\": [0, 0, 0]},\n    {\"position\": [7, 0.5, 0]}\n  ]\n}";
    let message = error(text);
    assert!(
        message.starts_with(
            "simulation/environments/basic_arena/environment.json:4:18: spawn_points[1].position: spawn point (7, 0) lies outside the arena"
        ),
        "{message}"
    );
    let message = error(r#"{"dimensions": {"arena_size": [10, -1]}}"#);
    assert!(
        message.contains("dimensions.arena_size[1]: expected a length in metres from 0.5 to 1000, found the number -1"),
        "{message}"
    );
    let message = error(r#"{"spawn_points": []}"#);
    assert!(
        message.contains("spawn_points: there must be at least one spawn point"),
        "{message}"
    );
}

#[test]
fn goals_load_and_one_reaching_into_the_walls_is_refused_where_it_is_written() {
    let env = Environment::with_overrides(
        "basic_arena",
        &local(r#"{"goals": [{"name": "dock", "position": [3, 0, -2], "radius": 0.5}]}"#),
    )
    .unwrap();
    assert_eq!(env.goals.len(), 1);
    assert!(env.goals[0].contains(3.2, 2.3), "file -z is world y");
    assert!(!env.goals[0].contains(3.0, -2.0));
    let text = "{\n  \"goals\": [\n    {\"position\": [0, 0, 0], \"radius\": 1},\n    {\"position\": [4.8, 0, 0], \"radius\": 0.5}\n  ]\n}";
    let message = error(text);
    assert!(
        message.starts_with(
            "simulation/environments/basic_arena/environment.json:4:18: goals[1].position: goal (4.8, 0) of radius 0.5 reaches into the walls"
        ),
        "{message}"
    );
    let message = error(r#"{"goals": [{"position": [0, 0, 0], "radius": 0}]}"#);
    assert!(message.contains("goals[0].radius: expected"), "{message}");
    let message = error(r#"{"goals": [{"position": [0, 0, 0]}]}"#);
    assert!(message.contains("radius"), "{message}");
}

#[test]
fn a_randomize_section_loads_and_its_mistakes_are_refused_where_they_are_written() {
    let objects = r#""objects": [{"type": "box", "position": [2, 0.5, 0]}]"#;
    let env = Environment::with_overrides(
        "basic_arena",
        &local(&format!(
            r#"{{{objects}, "randomize": {{"spawn_point": true, "objects": [{{"object": 0, "x": [-4, 4], "yaw": [0, 180]}}]}}}}"#
        )),
    )
    .unwrap();
    assert!(env.randomize.as_ref().unwrap().spawn_point);
    let text = format!(
        "{{{objects},\n  \"randomize\": {{\"objects\": [{{\"object\": 0, \"z\": [-1, 6]}}]}}\n}}"
    );
    let message = error(&text);
    assert!(
        message.contains("randomize.objects[0].z: [-1, 6] is not a range inside the arena"),
        "{message}"
    );
    let message = error(&format!(
        r#"{{{objects}, "randomize": {{"objects": [{{"object": 3}}]}}}}"#
    ));
    assert!(
        message.contains("randomize.objects[0].object: there is no object 3 to move"),
        "{message}"
    );
    let message = error(&format!(
        r#"{{{objects}, "randomize": {{"objects": [{{"object": 0, "x": [2, 1]}}]}}}}"#
    ));
    assert!(
        message.contains("randomize.objects[0].x: [2, 1] is not a range"),
        "{message}"
    );
    let message = error(r#"{"randomize": {"spawn": true}}"#);
    assert!(message.contains("unknown field `spawn`"), "{message}");
}

#[test]
fn a_spawn_jitter_that_reaches_past_the_walls_is_refused_where_it_is_written() {
    let env = Environment::with_overrides(
        "basic_arena",
        &local(r#"{"randomize": {"spawn_jitter": {"position": 0.5, "yaw": 30}}}"#),
    )
    .unwrap();
    let jitter = env.randomize.as_ref().and_then(|r| r.spawn_jitter).unwrap();
    assert_eq!((jitter.position, jitter.yaw), (0.5, 30.0));
    let text = "{\n  \"randomize\": {\"spawn_jitter\": {\"position\": 1.6}}\n}";
    assert_eq!(
        error(text),
        "simulation/environments/basic_arena/environment.json:2:46: randomize.spawn_jitter.position: a jitter of 1.6 m takes spawn point 1 at (-3.5, 3.5) outside the arena, which spans x and z within ±5 and ±5"
    );
    let message = error(r#"{"randomize": {"spawn_jitter": {"yaw": -5}}}"#);
    assert!(
        message.contains("randomize.spawn_jitter.yaw: -5 is not a reach"),
        "{message}"
    );
}
