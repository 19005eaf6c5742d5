use mecha10_core::messages::Twist;
use mecha10_jsonc::Document;

use super::*;
use crate::{Environment, RobotModel, WorldConfig};

fn arena_with_objects() -> Environment {
    let text = r##"{"objects": [
        {"type": "box", "position": [3, 0.5, 3], "scale": [2, 2, 2], "properties": {"color": "#FF0000"}},
        {"type": "cylinder", "position": [-2, 0.5, -2], "scale": [1, 1, 1], "properties": {"color": "#0000FF"}}
    ]}"##;
    Environment::with_overrides(
        "basic_arena",
        &Document::parse("environment.json", text).unwrap(),
    )
    .unwrap()
}

/// The built-in rover in `env`, with the default world settings.
fn rover_in(env: Environment) -> World {
    World::new(
        RobotModel::builtin("rover").unwrap(),
        env,
        WorldConfig::default(),
    )
    .unwrap()
}

fn decode(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn distance_coverage_and_report_follow_the_drive() {
    let mut world = rover_in(arena_with_objects());
    let mut recorder = Recorder::new(&world);
    // 1600 cells of 0.25 m, less the 64 under the 2 m box and the 12 whose centres the
    // cylinder of 0.5 m radius covers.
    assert_eq!(recorder.free_cells(), 1600 - 64 - 12);
    let free = recorder.free_cells() as f64;
    // Footprint 0.5 × 0.3 m on 0.25 m cells: two or three cells by two, at the start.
    let at_start = recorder.coverage() * free;
    assert!((4.0..=9.0).contains(&at_start), "{at_start} cells");
    for _ in 0..200 {
        world.step(Twist {
            linear: 0.5,
            angular: 0.0,
        });
        recorder.record(&world);
    }
    assert!(
        (recorder.distance_m() - 0.9375).abs() < 0.01,
        "{}",
        recorder.distance_m()
    );
    // Sweeping ~0.94 m more covers about four more columns of cells.
    let cells = recorder.coverage() * free;
    assert!(
        cells >= at_start + 6.0 && cells <= at_start + 16.0,
        "{cells} cells"
    );
    let report = recorder.report(&world, 0.5);
    // The nearest solid at the end: the box's corner at (2, -2), from the footprint's front
    // right corner at (0.94 + 0.25, -0.15).
    let gap = (2.0 - 0.9375 - 0.25f64).hypot(2.0 - 0.15);
    assert!(
        (report.min_clearance_m - gap).abs() < 0.01,
        "{}",
        report.min_clearance_m
    );
    assert_eq!(report.ticks, 200);
    assert!((report.sim_seconds - 2.0).abs() < 1e-12);
    assert!((report.real_time_factor - 4.0).abs() < 1e-12);
    assert_eq!(report.collisions, 0);
    assert_eq!(report.start_pose, Pose2::default());
    assert!((report.final_pose.x - 0.9375).abs() < 0.01);
    assert!(!report.final_in_contact);
    let json = serde_json::to_value(&report).unwrap();
    for field in [
        "sim_seconds",
        "wall_seconds",
        "real_time_factor",
        "ticks",
        "collisions",
        "distance_m",
        "final_pose",
        "final_in_contact",
        "coverage",
        "seed",
    ] {
        assert!(json.get(field).is_some(), "report has `{field}`");
    }
}

#[test]
fn a_drive_into_the_wall_leaves_no_clearance_and_marks_where_it_hit() {
    let mut world = rover_in(arena_with_objects());
    let mut recorder = Recorder::new(&world);
    // At the start, the cylinder of radius 0.5 at (-2, 2) is nearest, to the rear left corner.
    let gap = (2.0 - 0.25f64).hypot(2.0 - 0.15) - 0.5;
    assert!(
        (recorder.min_clearance_m() - gap).abs() < 1e-6,
        "{}",
        recorder.min_clearance_m()
    );
    for _ in 0..1200 {
        world.step(Twist {
            linear: 0.5,
            angular: 0.0,
        });
        recorder.record(&world);
    }
    assert!(world.collisions() >= 1);
    assert_eq!(recorder.min_clearance_m(), 0.0);
    assert_eq!(recorder.collision_points().len() as u64, world.collisions());
    let (x, y) = recorder.collision_points()[0];
    assert!(
        (x - 4.75).abs() < 0.05 && y.abs() < 0.01,
        "hit at ({x}, {y})"
    );
}

#[test]
fn trajectory_picture_shows_arena_objects_path_and_marks() {
    let mut world = rover_in(arena_with_objects());
    let mut recorder = Recorder::new(&world);
    for _ in 0..1500 {
        world.step(Twist {
            linear: 0.5,
            angular: 0.3,
        });
        recorder.record(&world);
    }
    let bytes = recorder.trajectory_png(&world).unwrap();
    let (w, h, data) = decode(&bytes);
    let view = crate::trajectory::figure_view(world.environment());
    // 10.4 m with walls at 60 px/m, with the margins for the axes and the legend beside.
    assert_eq!(view.scale, 60.0);
    assert!(w > 48 + 624 + 190 && h >= 40 + 624 + 40, "{w} × {h}");
    let at = |x: i64, y: i64| {
        let i = (y as usize * w as usize + x as usize) * 3;
        [data[i], data[i + 1], data[i + 2]]
    };
    let has = |rgb: [u8; 3]| data.chunks_exact(3).any(|p| p == rgb);
    assert!(has([255, 0, 0]), "the red box");
    assert!(has([0, 0, 255]), "the blue cylinder");
    assert!(
        has(world.model().physical_properties.color.to_array()),
        "the path"
    );
    assert!(
        has([0x1E, 0xA0, 0x3C]) && has([0xD6, 0x27, 0x28]),
        "start and end marks"
    );
    assert_eq!(
        has([0xFF, 0x7F, 0x0E]),
        !recorder.collision_points().is_empty(),
        "a collision mark for each collision"
    );
    // The box at file (3, _, 3) is world (3, -3): right of and below the centre.
    let px = |x: f64, y: f64| {
        let (cx, cy) = view.px((x, y));
        at(cx as i64, cy as i64)
    };
    assert_eq!(px(3.0, -3.0), [255, 0, 0]);
    assert_eq!(px(-2.0, 2.0), [0, 0, 255]);
    // Ink below the arena (the x ticks' labels), left of it (the y ticks'), and in the
    // legend right of it.
    let ink = |xs: std::ops::Range<i64>, ys: std::ops::Range<i64>| {
        ys.clone()
            .flat_map(|y| xs.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| at(x, y) == [0x20, 0x20, 0x20])
            .count()
    };
    let (left, top) = view.px((-5.2, 5.2));
    let (right, bottom) = view.px((5.2, -5.2));
    let (left, top, right, bottom) = (left as i64, top as i64, right as i64, bottom as i64);
    assert!(
        ink(left..right, bottom + 7..bottom + 18) > 50,
        "x tick labels"
    );
    assert!(ink(0..left - 6, top..bottom) > 50, "y tick labels");
    assert!(ink(right + 16..w as i64, top..top + 100) > 50, "the legend");
    if let Ok(dir) = std::env::var("MECHA10_SIM_TEST_OUT") {
        std::fs::write(std::path::Path::new(&dir).join("trajectory.png"), &bytes).unwrap();
    }
}

#[test]
fn the_trajectory_hash_repeats_with_the_drive_and_changes_with_one_bit() {
    let drive = |angular: f64| {
        let mut world = rover_in(arena_with_objects());
        let mut recorder = Recorder::new(&world);
        for k in 0..100 {
            world.step(Twist {
                linear: 0.5,
                angular: if k == 50 { angular } else { 0.0 },
            });
            recorder.record(&world);
        }
        recorder.report(&world, 1.0).trajectory_hash
    };
    let hash = drive(0.0);
    assert_eq!(hash.len(), 16);
    assert!(hash.chars().all(|c| c.is_ascii_hexdigit()), "{hash}");
    assert_eq!(drive(0.0), hash);
    // A nanoradian-per-second turn for one step of a hundred.
    assert_ne!(drive(1e-9), hash);
}

#[test]
fn a_goal_reached_without_a_collision_is_a_success_with_its_time() {
    let drive = |goal: &str, seconds: u32| {
        let env = Environment::with_overrides(
            "basic_arena",
            &Document::parse("environment.json", goal).unwrap(),
        )
        .unwrap();
        let mut world = rover_in(env);
        let mut recorder = Recorder::new(&world);
        for _ in 0..seconds * 100 {
            world.step(Twist {
                linear: 0.5,
                angular: 0.0,
            });
            recorder.record(&world);
        }
        recorder.report(&world, 1.0)
    };
    // One metre ahead, 0.2 m across: entered once the centre has gone 0.8 m.
    let ahead = drive(r#"{"goals": [{"position": [1, 0, 0], "radius": 0.2}]}"#, 3);
    assert_eq!(ahead.success, Some(true));
    assert_eq!(ahead.goal, Some(0));
    let t = ahead.time_to_goal_s.unwrap();
    assert!((1.5..2.0).contains(&t), "{t}");
    // Behind the rover: never reached.
    let behind = drive(r#"{"goals": [{"position": [-2, 0, 0], "radius": 0.5}]}"#, 2);
    assert_eq!(
        (behind.success, behind.goal, behind.time_to_goal_s),
        (Some(false), None, None)
    );
    // Past a box the rover hits first.
    let blocked = drive(
        r##"{"goals": [{"position": [3, 0, 0], "radius": 0.5}],
             "objects": [{"type": "box", "position": [1.5, 0.5, 0], "scale": [0.4, 1, 3]}]}"##,
        8,
    );
    assert_eq!(blocked.success, Some(false));
    // No goals, no verdict: the report does not carry one.
    let none = drive("{}", 1);
    assert_eq!(none.success, None);
    let json = serde_json::to_value(&none).unwrap();
    assert!(
        json.get("success").is_none() && json.get("goal").is_none(),
        "{json}"
    );
}
