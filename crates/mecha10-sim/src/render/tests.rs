use mecha10_core::messages::Twist;
use mecha10_jsonc::Document;

use crate::{Environment, RobotModel, World, WorldConfig};

/// Flat light: every surface shows exactly its own colour.
const FLAT: &str = r##""lighting": {"ambient": {"energy": 1.0, "color": "#FFFFFF"}, "directional": {"energy": 0.0}},
  "appearance": {"wall_color": "#FF0000", "floor_color": "#00FF00", "floor_alt_color": "#00FF00", "sky_color": "#0000FF"}"##;

fn world_with(env: &str) -> World {
    let env = Environment::with_overrides(
        "basic_arena",
        &Document::parse("environment.json", env).unwrap(),
    )
    .unwrap();
    World::new(
        RobotModel::builtin("rover").unwrap(),
        env,
        WorldConfig::default(),
    )
    .unwrap()
}

/// Rows of the 320×240, 60° camera at 0.15 m where a surface at `depth` spans `bottom..top`.
fn rows(depth: f64, bottom: f64, top: f64) -> (usize, usize) {
    let focal = 160.0 / 30f64.to_radians().tan();
    let row = |z: f64| 120.0 - focal * (z - 0.15) / depth;
    (
        (row(top) - 0.5).ceil() as usize,
        (row(bottom) - 0.5).floor() as usize,
    )
}

#[test]
fn a_wall_of_a_colour_fills_the_expected_rows_with_sky_above_and_floor_below() {
    let mut w = world_with(&format!("{{{FLAT}}}"));
    let image = w.render_camera().unwrap();
    assert_eq!(
        (image.width, image.height, image.data.len()),
        (320, 240, 320 * 240 * 3)
    );
    // The camera is 0.25 m ahead of the centre: the wall at x = 5 is 4.75 m away, 2 m high.
    let (top, bottom) = rows(4.75, 0.0, 2.0);
    assert_eq!((top, bottom), (12, 128));
    for col in [0, 100, 160, 319] {
        for row in 0..240 {
            let expected = if row < top {
                [0, 0, 255]
            } else if row <= bottom {
                [255, 0, 0]
            } else {
                [0, 255, 0]
            };
            let px = image
                .pixel(col, row as u32)
                .expect("a pixel of the raw image");
            // The sky darkens toward the top of the image.
            if row < top {
                assert!(
                    px[0] == 0 && px[1] == 0 && px[2] >= 190,
                    "sky at ({col}, {row}): {px:?}"
                );
            } else {
                assert_eq!(px, expected, "pixel ({col}, {row})");
            }
        }
    }
}

#[test]
fn a_box_ahead_covers_its_columns_and_rows_and_hides_the_wall() {
    let env = format!(
        r##"{{{FLAT}, "objects": [{{"type": "box", "position": [3, 0.5, 0], "properties": {{"color": "#FFFFFF"}}}}]}}"##
    );
    let mut w = world_with(&env);
    let image = w.render_camera().unwrap();
    // Near face 2.25 m from the camera, 1 m wide: |x| < 0.5 m where x = k · depth.
    let (top, bottom) = rows(2.25, 0.0, 1.0);
    for col in [99, 160, 220] {
        assert_eq!(
            image
                .pixel(col, top as u32)
                .expect("a pixel of the raw image"),
            [255, 255, 255],
            "top of column {col}"
        );
        assert_eq!(
            image
                .pixel(col, bottom as u32)
                .expect("a pixel of the raw image"),
            [255, 255, 255],
            "bottom of column {col}"
        );
        assert_eq!(
            image
                .pixel(col, top as u32 - 1)
                .expect("a pixel of the raw image"),
            [255, 0, 0],
            "the wall shows above the box"
        );
        assert_eq!(
            image
                .pixel(col, bottom as u32 + 1)
                .expect("a pixel of the raw image"),
            [0, 255, 0],
            "floor below the box"
        );
    }
    for col in [97, 222] {
        assert_eq!(
            image.pixel(col, 120).expect("a pixel of the raw image"),
            [255, 0, 0],
            "beside the box is the wall, column {col}"
        );
    }
}

#[test]
fn default_lighting_renders_a_plausible_view() {
    let env = r##"{"objects": [
        {"type": "box", "position": [2.5, 0.5, 0.8], "rotation": [0, 30, 0], "properties": {"color": "#D62728"}},
        {"type": "cylinder", "position": [3.5, 0.25, -1.2], "scale": [0.6, 0.5, 0.6], "properties": {"color": "#1F77B4"}}
    ]}"##;
    let mut w = world_with(env);
    let image = w.render_camera().unwrap();
    let distinct: std::collections::BTreeSet<[u8; 3]> = (0..240)
        .map(|r| image.pixel(100, r).expect("a pixel of the raw image"))
        .collect();
    assert!(
        distinct.len() >= 4,
        "sky, wall, object and floor: {distinct:?}"
    );
    if let Ok(dir) = std::env::var("MECHA10_SIM_TEST_OUT") {
        let png = crate::image_to_png(&image).unwrap();
        std::fs::write(std::path::Path::new(&dir).join("camera.png"), png).unwrap();
    }
}

#[test]
fn lambert_light_brightens_faces_that_face_the_light() {
    // Light travelling along +x lights the face looking back at -x (toward the camera) fully.
    let env = r##"{"lighting": {"ambient": {"energy": 0.0}, "directional": {"energy": 1.0, "direction": [1, 0, 0]}},
        "appearance": {"wall_color": "#808080"}}"##;
    let mut w = world_with(env);
    let ahead = w
        .render_camera()
        .unwrap()
        .pixel(160, 100)
        .expect("a pixel of the raw image");
    assert_eq!(ahead, [128, 128, 128]);
    // Turned around, the camera sees the wall at x = -5, whose face looks along +x: unlit.
    for _ in 0..300 {
        w.step(Twist {
            linear: 0.0,
            angular: 1.5,
        });
    }
    while w.pose().theta.abs() < 3.1 {
        w.step(Twist {
            linear: 0.0,
            angular: 0.2,
        });
    }
    let behind = w
        .render_camera()
        .unwrap()
        .pixel(160, 100)
        .expect("a pixel of the raw image");
    assert_eq!(behind, [0, 0, 0], "heading {}", w.pose().theta);
}

#[test]
fn a_low_box_shows_its_top_and_the_resolution_follows_the_model() {
    let model = RobotModel::with_overrides(
        "rover",
        &Document::parse("model.json", r#"{"sensors": {"cameras": [{"name": "CameraFront", "position": [0.25, 0, 0.5], "properties": {"resolution": [64, 48]}}]}}"#)
            .unwrap(),
    )
    .unwrap();
    let env = format!(
        r##"{{{FLAT}, "objects": [{{"type": "box", "position": [2, 0.1, 0], "scale": [1, 0.2, 1], "properties": {{"color": "#FFFFFF"}}}}]}}"##
    );
    let env = Environment::with_overrides(
        "basic_arena",
        &Document::parse("environment.json", env).unwrap(),
    )
    .unwrap();
    let mut w = World::new(model, env, WorldConfig::default()).unwrap();
    let image = w.render_camera().unwrap();
    assert_eq!((image.width, image.height), (64, 48));
    // Looking down from 0.5 m on a 0.2 m box 1.25–2.25 m ahead: white from the back edge of
    // its top (2.25 m) to the bottom of its front face (1.25 m).
    let focal = 32.0 / 30f64.to_radians().tan();
    let row = |z: f64, d: f64| 24.0 - focal * (z - 0.5) / d;
    let (from, to) = (row(0.2, 2.25), row(0.0, 1.25));
    for r in (from.ceil() as u32)..(to.floor() as u32) {
        assert_eq!(
            image.pixel(32, r).expect("a pixel of the raw image"),
            [255, 255, 255],
            "row {r}"
        );
    }
}
