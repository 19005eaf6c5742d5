use std::f64::consts::{PI, TAU};

use mecha10_jsonc::Document;

use super::*;

fn arena(local: &str) -> Environment {
    Environment::with_overrides(
        "basic_arena",
        &Document::parse("environment.json", local).unwrap(),
    )
    .unwrap()
}

fn rover(local: &str) -> RobotModel {
    RobotModel::with_overrides("rover", &Document::parse("model.json", local).unwrap()).unwrap()
}

fn world(model: RobotModel, env: Environment) -> World {
    World::new(model, env, WorldConfig::default()).unwrap()
}

fn run(world: &mut World, cmd: Twist, seconds: f64) {
    let steps = (seconds * world.config().physics_hz).round() as u64;
    for _ in 0..steps {
        world.step(cmd);
    }
}

const INSTANT: &str =
    r#"{"locomotion": {"max_linear_acceleration": 1000000, "max_angular_acceleration": 1000000}}"#;

#[test]
fn half_a_metre_per_second_for_two_seconds_travels_about_a_metre() {
    let mut w = world(
        RobotModel::builtin("rover").unwrap(),
        Environment::builtin("basic_arena").unwrap(),
    );
    run(
        &mut w,
        Twist {
            linear: 0.5,
            angular: 0.0,
        },
        2.0,
    );
    let p = w.pose();
    // Accelerating at 2 m/s² to 0.5 m/s costs 0.5²/(2·2) = 0.0625 m against an instant start.
    assert!((p.x - 0.9375).abs() < 0.01, "{p:?}");
    assert!(
        (p.x - 1.0).abs() < 0.1 && p.y.abs() < 1e-4 && p.theta.abs() < 1e-4,
        "{p:?}"
    );
    assert!((w.velocity().linear - 0.5).abs() < 1e-4);

    let mut w = world(rover(INSTANT), Environment::builtin("basic_arena").unwrap());
    run(
        &mut w,
        Twist {
            linear: 0.5,
            angular: 0.0,
        },
        2.0,
    );
    assert!((w.pose().x - 1.0).abs() < 0.005, "{:?}", w.pose());
}

#[test]
fn commands_are_clamped_to_the_limits_and_reached_at_the_acceleration_limit() {
    let mut w = world(
        RobotModel::builtin("rover").unwrap(),
        Environment::builtin("basic_arena").unwrap(),
    );
    run(
        &mut w,
        Twist {
            linear: 3.0,
            angular: 0.0,
        },
        0.1,
    );
    assert!(
        (w.velocity().linear - 0.2).abs() < 1e-4,
        "{:?}",
        w.velocity()
    );
    assert!(
        (w.imu().linear_acceleration_x - 2.0).abs() < 0.01,
        "{:?}",
        w.imu()
    );
    run(
        &mut w,
        Twist {
            linear: 3.0,
            angular: f64::NAN,
        },
        1.0,
    );
    assert!((w.velocity().linear - 0.5).abs() < 1e-4);
    assert_eq!(
        w.state().command,
        Twist {
            linear: 0.5,
            angular: 0.0
        }
    );
}

#[test]
fn a_full_turn_at_the_angular_limit_takes_two_pi_over_the_limit() {
    let model = rover(INSTANT);
    let limit = model.locomotion.max_angular_speed;
    let mut w = world(model, Environment::builtin("basic_arena").unwrap());
    let cmd = Twist {
        linear: 0.0,
        angular: 10.0,
    };
    let mut turned = 0.0;
    let mut last = w.pose().theta;
    let mut ticks = 0;
    while turned < TAU {
        w.step(cmd);
        let now = w.pose().theta;
        turned += wrap_angle(now - last);
        last = now;
        ticks += 1;
    }
    let seconds = ticks as f64 * w.dt();
    assert!(
        (seconds - TAU / limit).abs() <= w.dt(),
        "{seconds} s for a full turn"
    );
    let p = w.pose();
    assert!(
        p.x.abs() < 1e-3 && p.y.abs() < 1e-3,
        "turns on the spot: {p:?}"
    );
}

#[test]
fn obstacle_distance_and_lidar_ranges_match_a_known_box() {
    // A 1 m box centred 3 m ahead of the centre spawn: near face at x = 2.5.
    let env =
        arena(r#"{"objects": [{"type": "box", "position": [3, 0.5, 0], "scale": [1, 1, 1]}]}"#);
    let w = world(RobotModel::builtin("rover").unwrap(), env);
    // The sensor sits on the front edge, 0.25 m ahead of the centre.
    assert!(
        (w.obstacle_distance().distance - 2.25).abs() < 1e-3,
        "{:?}",
        w.obstacle_distance()
    );
    let scan = w.laser_scan();
    assert_eq!(scan.ranges.len(), 360);
    assert!((scan.angle_min + PI).abs() < 1e-12);
    let at = |deg: usize| f64::from(scan.ranges[deg + 180]);
    assert!((at(0) - 2.5).abs() < 0.03, "ahead: {}", at(0));
    assert!((at(90) - 5.0).abs() < 0.03, "left wall: {}", at(90));
    assert!(
        (f64::from(scan.ranges[0]) - 5.0).abs() < 0.03,
        "behind: {}",
        scan.ranges[0]
    );
    // The box's corner (2.5, 0.5) is at atan(0.5/2.5) = 11.3°: 11° still hits the box face.
    assert!(
        (at(11) - 2.5 / 11f64.to_radians().cos()).abs() < 0.03,
        "{}",
        at(11)
    );
    assert!(
        at(12) > 4.9,
        "past the corner the ray reaches the far wall: {}",
        at(12)
    );
}

#[test]
fn lidar_sees_a_cylinder_and_nothing_beyond_range() {
    // A cylinder of diameter 1 at world (0, 3): file z = -3.
    let env = arena(
        r#"{"objects": [{"type": "cylinder", "position": [0, 0.5, -3], "scale": [1, 1, 1]}]}"#,
    );
    let model =
        rover(r#"{"sensors": {"lidar": {"properties": {"range_max": 4, "noise_stddev": 0}}}}"#);
    let w = world(model, env);
    let scan = w.laser_scan();
    assert!(
        (scan.ranges[270] - 2.5).abs() < 1e-3,
        "{}",
        scan.ranges[270]
    );
    assert_eq!(scan.ranges[180], 4.0, "the wall 5 m ahead is out of range");
    assert_eq!(scan.range_max, 4.0);
}

#[test]
fn driving_into_a_wall_counts_one_collision_per_contact() {
    let mut w = world(
        RobotModel::builtin("rover").unwrap(),
        Environment::builtin("basic_arena").unwrap(),
    );
    run(
        &mut w,
        Twist {
            linear: 0.5,
            angular: 0.0,
        },
        12.0,
    );
    let p = w.pose();
    assert!(
        (p.x - 4.75).abs() < 0.02,
        "stopped by the wall at x = 5: {p:?}"
    );
    assert_eq!(
        w.collisions(),
        1,
        "pushing against the wall is one collision"
    );
    assert!(w.in_contact());
    assert!(w.obstacle_distance().distance < 0.02);
    run(
        &mut w,
        Twist {
            linear: -0.5,
            angular: 0.0,
        },
        2.0,
    );
    assert!(!w.in_contact());
    run(
        &mut w,
        Twist {
            linear: 0.5,
            angular: 0.0,
        },
        4.0,
    );
    assert_eq!(w.collisions(), 2);
    assert_eq!(w.state().collisions, 2);
}

#[test]
fn outputs_fall_due_at_their_rates() {
    let mut w = world(
        RobotModel::builtin("rover").unwrap(),
        Environment::builtin("basic_arena").unwrap(),
    );
    let mut counts = [0; 6];
    for _ in 0..100 {
        let due = w.step(Twist::ZERO).due;
        for (count, flag) in counts.iter_mut().zip([
            due.odometry,
            due.state,
            due.obstacle,
            due.scan,
            due.imu,
            due.camera,
        ]) {
            *count += usize::from(flag);
        }
    }
    assert_eq!(counts, [50, 10, 20, 10, 100, 10]);
}

#[test]
fn same_seed_gives_the_same_run_and_another_seed_other_noise() {
    let env =
        arena(r#"{"objects": [{"type": "box", "position": [2, 0.5, 1], "rotation": [0, 30, 0]}]}"#);
    let make = |seed| {
        let config = WorldConfig {
            seed,
            ..WorldConfig::default()
        };
        World::new(RobotModel::builtin("rover").unwrap(), env.clone(), config).unwrap()
    };
    let drive = |w: &mut World| {
        let mut trace = Vec::new();
        for k in 0..3000u32 {
            let t = f64::from(k) / 100.0;
            let cmd = Twist {
                linear: 0.5,
                angular: (t * 0.7).sin() * 1.2,
            };
            let step = w.step(cmd);
            trace.push((w.pose(), w.velocity()));
            if step.due.scan {
                trace.push((
                    Pose2 {
                        x: f64::from(w.laser_scan().ranges[7]),
                        ..Pose2::default()
                    },
                    Velocity2::default(),
                ));
            }
        }
        (trace, w.collisions())
    };
    let (a, hits_a) = drive(&mut make(7));
    let (b, hits_b) = drive(&mut make(7));
    assert_eq!(a, b);
    assert_eq!(hits_a, hits_b);
    assert!(hits_a > 0, "the route meets the walls or the box");
    let (c, _) = drive(&mut make(8));
    assert_ne!(a, c, "lidar noise follows the seed");
}

#[test]
fn a_missing_spawn_point_is_an_error() {
    let config = WorldConfig {
        spawn_point: 9,
        ..WorldConfig::default()
    };
    let e = World::new(
        RobotModel::builtin("rover").unwrap(),
        Environment::builtin("basic_arena").unwrap(),
        config,
    );
    assert!(e
        .err()
        .unwrap()
        .to_string()
        .contains("spawn point 9 does not exist"));
}

#[test]
fn scraping_along_a_wall_is_one_collision() {
    let config = WorldConfig {
        start_pose: Some(Pose2 {
            x: 3.5,
            y: -3.0,
            theta: 0.5,
        }),
        ..WorldConfig::default()
    };
    let mut w = World::new(
        RobotModel::builtin("rover").unwrap(),
        Environment::builtin("basic_arena").unwrap(),
        config,
    )
    .unwrap();
    run(
        &mut w,
        Twist {
            linear: 0.5,
            angular: 0.0,
        },
        15.0,
    );
    let p = w.pose();
    assert!(p.x > 4.6, "pressed against the wall: {p:?}");
    assert_eq!(w.collisions(), 1, "{p:?}");
}

#[test]
fn a_world_can_move_to_another_thread() {
    fn send<T: Send>() {}
    send::<World>();
}

#[test]
fn a_disabled_camera_renders_nothing_and_is_never_due() {
    let model = rover(r#"{"sensors": {"cameras": [{"name": "CameraFront", "enabled": false}]}}"#);
    let mut w = world(model, Environment::builtin("basic_arena").unwrap());
    assert!((0..100).all(|_| !w.step(Twist::ZERO).due.camera));
    assert!(w.render_camera().is_none());
}

#[test]
fn objects_above_the_robot_are_seen_but_not_hit() {
    // A 1 m box floating from 0.5 m to 1.5 m, straight ahead: the 0.2 m rover drives under it.
    let env =
        arena(r#"{"objects": [{"type": "box", "position": [2, 1.0, 0], "scale": [1, 1, 1]}]}"#);
    let mut w = world(RobotModel::builtin("rover").unwrap(), env);
    assert!(w.obstacle_distance().distance > 4.0 - 1e-9);
    run(
        &mut w,
        Twist {
            linear: 0.5,
            angular: 0.0,
        },
        6.0,
    );
    assert_eq!(w.collisions(), 0);
    assert!(w.pose().x > 2.5, "{:?}", w.pose());
}
