use std::time::Duration;

use mecha10_core::messages::{topics, EStop, Image, Odometry, Twist};
use mecha10_core::messaging::{Bus, TopicPath};
use mecha10_core::testing::NodeHarness;
use mecha10_core::{Clock, Context, NodeImpl};

use super::*;

async fn bridge_on(bus: &Bus, camera: bool) -> Bridge {
    bridge_with(bus, camera, SimulationBridge::default_topics()).await
}

async fn bridge_with(bus: &Bus, camera: bool, topics: TopicsConfig) -> Bridge {
    let ctx = Context::builder("simulation-bridge")
        .bus(bus.clone())
        .clock(Clock::simulated())
        .topics(topics)
        .build()
        .await
        .unwrap();
    let world = SimulationSetup::builtin().unwrap().world(Some(1)).unwrap();
    Bridge::new(&ctx, world, camera, 0.5).await.unwrap()
}

async fn controller(bus: &Bus) -> Context {
    Context::builder("controller")
        .bus(bus.clone())
        .build()
        .await
        .unwrap()
}

#[tokio::test]
async fn odometry_follows_a_command() {
    let bus = Bus::in_process();
    let mut bridge = bridge_on(&bus, false).await;
    let ctl = controller(&bus).await;
    let mut odom = ctl.subscribe::<Odometry>(topics::ODOM).await.unwrap();
    for _ in 0..50 {
        bridge.step().await.unwrap();
    }
    let still = bridge.world().pose();
    ctl.publish_to(
        topics::CMD_VEL,
        &Twist {
            linear: 0.4,
            angular: 0.0,
        },
    )
    .await
    .unwrap();
    // Keep commanding, as a controller does, for 2 s.
    for i in 0..200 {
        if i % 10 == 0 {
            ctl.publish_to(
                topics::CMD_VEL,
                &Twist {
                    linear: 0.4,
                    angular: 0.0,
                },
            )
            .await
            .unwrap();
        }
        bridge.step().await.unwrap();
    }
    let mut last = None;
    while let Some(message) = odom.try_recv() {
        last = Some(message.unwrap());
    }
    let last = last.expect("odometry was published");
    assert!(
        (last.timestamp - 2.5).abs() < 1e-9,
        "simulated timestamp, got {}",
        last.timestamp
    );
    let moved = last.x - still.x;
    assert!(
        (0.6..0.85).contains(&moved),
        "moved {moved} m at 0.4 m/s for 2 s"
    );
    assert!((last.linear_vel - 0.4).abs() < 0.02, "{last:?}");
}

#[tokio::test]
async fn rover_stops_when_commands_stop_coming() {
    let bus = Bus::in_process();
    let mut bridge = bridge_on(&bus, false).await;
    let ctl = controller(&bus).await;
    ctl.publish_to(
        topics::CMD_VEL,
        &Twist {
            linear: 0.5,
            angular: 0.0,
        },
    )
    .await
    .unwrap();
    // One command, then silence: driven for the 0.5 s timeout, then stopped.
    for _ in 0..40 {
        bridge.step().await.unwrap();
    }
    assert!(
        bridge.world().velocity().linear > 0.3,
        "still driving within the timeout"
    );
    for _ in 0..160 {
        bridge.step().await.unwrap();
    }
    assert!(
        bridge.world().velocity().linear.abs() < 1e-6,
        "{:?}",
        bridge.world().velocity()
    );
    let x = bridge.world().pose().x;
    for _ in 0..100 {
        bridge.step().await.unwrap();
    }
    assert!(
        (bridge.world().pose().x - x).abs() < 1e-6,
        "moved after the safety stop"
    );
    // A fresh command drives it again.
    ctl.publish_to(
        topics::CMD_VEL,
        &Twist {
            linear: 0.5,
            angular: 0.0,
        },
    )
    .await
    .unwrap();
    for _ in 0..30 {
        bridge.step().await.unwrap();
    }
    assert!(bridge.world().velocity().linear > 0.3);
}

#[tokio::test]
async fn node_steps_on_its_clock_and_publishes_raw_camera_frames() {
    let bus = Bus::in_process();
    let clock = Clock::simulated();
    let ctl = controller(&bus).await;
    let mut odom = ctl.subscribe::<Odometry>(topics::ODOM).await.unwrap();
    let camera = ctl
        .bus()
        .subscribe(
            mecha10_core::messaging::TopicPath::new(topics::CAMERA_RGB).unwrap(),
            mecha10_core::messaging::QueueOptions::default(),
        )
        .await
        .unwrap();
    let ctx = Context::builder_for::<SimulationBridge>()
        .bus(bus.clone())
        .clock(clock.clone())
        .build()
        .await
        .unwrap();
    let node = SimulationBridge::with_setup(
        SimulationBridgeConfig::default(),
        SimulationSetup::builtin().unwrap(),
    )
    .unwrap();
    let task = tokio::spawn(node.run(ctx));
    // Nothing moves until the clock does.
    for _ in 0..20 {
        tokio::task::yield_now().await;
    }
    let mut latest = 0.0;
    while let Some(m) = odom.try_recv() {
        latest = m.unwrap().timestamp;
    }
    assert!(latest <= 0.011, "stepped ahead of its clock: {latest}");
    ctl.publish_to(
        topics::CMD_VEL,
        &Twist {
            linear: 0.0,
            angular: 1.0,
        },
    )
    .await
    .unwrap();
    clock.advance(Duration::from_secs(1));
    for _ in 0..2000 {
        tokio::task::yield_now().await;
    }
    let mut last = None;
    while let Some(m) = odom.try_recv() {
        last = Some(m.unwrap());
    }
    let last = last.expect("odometry");
    assert!((last.timestamp - 1.0).abs() < 0.011, "{}", last.timestamp);
    assert!(last.theta > 0.3, "turned: {last:?}");
    let frame = camera.latest().expect("a camera frame");
    assert_eq!(frame.encoding, mecha10_core::messaging::Encoding::Raw);
    let image = Image::from_bytes(&frame.payload.bytes()).expect("an M10I frame");
    assert_eq!((image.width, image.height), (320, 240));
    assert!(image.timestamp_ns > 0 && image.timestamp_ns <= 1_000_000_000);
    task.abort();
}

#[tokio::test]
async fn its_topics_table_moves_the_command_and_the_outputs() {
    let bus = Bus::in_process();
    let mut table = SimulationBridge::default_topics();
    let remap = |list: &mut Vec<(String, TopicPath)>, name: &str, to: &str| {
        for (n, path) in list.iter_mut() {
            if n == name {
                *path = TopicPath::new(to).unwrap();
            }
        }
    };
    remap(&mut table.subscribes, "cmd_vel", "/robot2/cmd_vel");
    remap(&mut table.publishes, "odom", "/robot2/odom");
    let mut bridge = bridge_with(&bus, false, table).await;
    let ctl = controller(&bus).await;
    let mut odom = ctl.subscribe::<Odometry>("/robot2/odom").await.unwrap();
    let mut default_odom = ctl.subscribe::<Odometry>(topics::ODOM).await.unwrap();
    let forward = Twist {
        linear: 0.4,
        angular: 0.0,
    };
    ctl.publish_to(topics::CMD_VEL, &forward).await.unwrap();
    bridge.step().await.unwrap();
    assert_eq!(bridge.command(), Twist::ZERO, "/motor/cmd_vel is not read");
    ctl.publish_to("/robot2/cmd_vel", &forward).await.unwrap();
    assert_eq!(bridge.command(), forward);
    for _ in 0..20 {
        bridge.step().await.unwrap();
    }
    assert!(odom.try_recv().is_some(), "odometry on /robot2/odom");
    assert!(default_odom.try_recv().is_none(), "none on /odom");
}

fn forward(linear: f64) -> Twist {
    Twist {
        linear,
        angular: 0.0,
    }
}

async fn estop(ctl: &Context, engaged: bool) {
    ctl.publish_to(topics::TELEOP_ESTOP, &EStop { engaged })
        .await
        .unwrap();
}

/// `steps` physics steps, commanding `twist` before every tenth as a 10 Hz controller does.
async fn drive(bridge: &mut Bridge, ctl: &Context, twist: Twist, steps: usize) {
    for i in 0..steps {
        if i % 10 == 0 {
            ctl.publish_to(topics::CMD_VEL, &twist).await.unwrap();
        }
        bridge.step().await.unwrap();
    }
}

#[tokio::test]
async fn an_estop_stops_the_rover_from_full_speed_and_holds_it_while_cmd_vel_keeps_coming() {
    let bus = Bus::in_process();
    let mut bridge = bridge_on(&bus, false).await;
    let ctl = controller(&bus).await;
    let loco = bridge.world().model().locomotion.clone();
    let dt = bridge.world().dt();
    let full = forward(loco.max_linear_speed);
    drive(&mut bridge, &ctl, full, 100).await;
    assert!((bridge.world().velocity().linear - full.linear).abs() < 1e-3);
    estop(&ctl, true).await;
    // The very next step applies zero, whatever cmd_vel said a moment ago.
    ctl.publish_to(topics::CMD_VEL, &full).await.unwrap();
    bridge.step().await.unwrap();
    assert_eq!(bridge.world().state().command, Twist::ZERO);
    let mut steps = 1;
    while bridge.world().velocity().linear.abs() > 1e-9 {
        assert!(steps < 100, "still moving 1 s after the e-stop");
        drive(&mut bridge, &ctl, full, 1).await;
        steps += 1;
    }
    // As fast as the model's deceleration allows: v / a, to a step.
    let stopped_after = steps as f64 * dt;
    let fastest = loco.max_linear_speed / loco.max_linear_acceleration;
    assert!(
        stopped_after <= fastest + dt + 1e-9 && stopped_after <= 0.3,
        "stopped {stopped_after} s after the e-stop; {fastest} s is as fast as it brakes"
    );
    let x = bridge.world().pose().x;
    for _ in 0..200 {
        drive(&mut bridge, &ctl, full, 1).await;
        assert!(bridge.world().velocity().linear.abs() < 1e-9);
    }
    assert!(
        (bridge.world().pose().x - x).abs() < 1e-6,
        "moved while the e-stop was engaged"
    );
}

#[tokio::test]
async fn a_release_leaves_the_rover_still_until_a_cmd_vel_received_after_it() {
    let bus = Bus::in_process();
    let mut bridge = bridge_on(&bus, false).await;
    let ctl = controller(&bus).await;
    let go = forward(0.4);
    drive(&mut bridge, &ctl, go, 50).await;
    estop(&ctl, true).await;
    drive(&mut bridge, &ctl, go, 50).await;
    assert!(bridge.world().velocity().linear.abs() < 1e-9);
    // A command that came before the release, even in the same step, is forgotten: still
    // for 0.3 s, within the command timeout, so it is the release that holds the rover.
    ctl.publish_to(topics::CMD_VEL, &go).await.unwrap();
    estop(&ctl, false).await;
    let x = bridge.world().pose().x;
    for _ in 0..30 {
        bridge.step().await.unwrap();
        assert!(bridge.world().velocity().linear.abs() < 1e-9);
    }
    assert!((bridge.world().pose().x - x).abs() < 1e-6);
    // A command received after the release drives.
    drive(&mut bridge, &ctl, go, 30).await;
    assert!(bridge.world().velocity().linear > 0.3);
}

#[tokio::test]
async fn a_topics_block_without_estop_keeps_the_estop_on_its_default_topic() {
    // A file's `topics` block naming every default but `estop`, with the command moved.
    let mut old = SimulationBridge::default_topics();
    old.subscribes = vec![(
        "cmd_vel".to_owned(),
        TopicPath::new("/robot2/cmd_vel").unwrap(),
    )];
    let config = serde_json::json!({ "topics": old });
    assert!(config.to_string().contains("/robot2/cmd_vel"), "{config}");
    assert!(!config.to_string().contains("estop"), "{config}");
    let bridge = SimulationBridge::with_setup(
        SimulationBridgeConfig {
            camera: false,
            ..SimulationBridgeConfig::default()
        },
        SimulationSetup::builtin().unwrap(),
    )
    .unwrap();
    let mut h = NodeHarness::builder()
        .config(config)
        .node(bridge)
        .start()
        .await
        .unwrap();
    assert_eq!(
        h.topics().subscribe_path("estop").map(TopicPath::as_str),
        Some(topics::TELEOP_ESTOP)
    );
    let speed = |h: &mut NodeHarness<SimulationBridge>| {
        let odom = h.take::<Odometry>("odom").unwrap();
        odom.last().expect("odometry").linear_vel
    };
    h.input("cmd_vel", &forward(0.4)).await.unwrap();
    h.advance(Duration::from_millis(300)).await.unwrap();
    assert!(speed(&mut h) > 0.3, "drives on /robot2/cmd_vel");
    h.input("estop", &EStop { engaged: true }).await.unwrap();
    h.input("cmd_vel", &forward(0.4)).await.unwrap();
    h.advance(Duration::from_millis(300)).await.unwrap();
    assert_eq!(speed(&mut h), 0.0, "held by the e-stop on /teleop/estop");
    assert!(h.is_running());
    h.stop().await.unwrap();
}

#[tokio::test]
async fn a_table_without_one_of_its_names_is_an_error_naming_it() {
    let bus = Bus::in_process();
    let ctx = Context::builder("simulation-bridge")
        .bus(bus.clone())
        .build()
        .await
        .unwrap();
    let world = SimulationSetup::builtin().unwrap().world(Some(1)).unwrap();
    let err = match Bridge::new(&ctx, world, false, 0.5).await {
        Ok(_) => panic!("a bridge without topics"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("`odom`"), "{err}");
}

#[test]
fn config_rejects_unknown_fields_and_bad_numbers() {
    let err = serde_json::from_str::<SimulationBridgeConfig>(r#"{"rate": 5}"#).unwrap_err();
    assert!(err.to_string().contains("unknown field `rate`"), "{err}");
    for (field, bad) in [
        ("real_time_factor", "-1"),
        ("real_time_factor", "1e-300"),
        ("command_timeout_secs", "1e20"),
        ("log_pose_secs", "-0.5"),
    ] {
        let text = format!(r#"{{"{field}": {bad}}}"#);
        let doc = mecha10_jsonc::Document::parse("bridge.json", text).unwrap();
        let err = doc
            .deserialize_at::<SimulationBridgeConfig>(&mecha10_jsonc::JsonPath::root())
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("{field}: expected")), "{err}");
    }
}

#[test]
fn a_model_mecha10_json_names_is_checked_even_where_the_settings_override_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("configs/simulation")).unwrap();
    std::fs::write(
        dir.path().join("mecha10.json"),
        r#"{"simulation": {"model": "@mecha10/simulation-models/tank"}}"#,
    )
    .unwrap();
    std::fs::write(
        dir.path().join("configs/simulation/config.json"),
        r#"{"dev": {"model": "@mecha10/simulation-models/rover"}, "production": {}}"#,
    )
    .unwrap();
    let error =
        SimulationSetup::load(dir.path(), mecha10_core::config::Environment::Dev).unwrap_err();
    let text = format!("{error:#}");
    assert!(
        text.starts_with("mecha10.json:1:26: simulation.model: unknown simulation model `@mecha10/simulation-models/tank`; the built-in ones are rover"),
        "{text}"
    );
    assert!(text.contains("tank"), "{text}");
    // Without the wrong name, the settings' model loads.
    std::fs::write(dir.path().join("mecha10.json"), r#"{"simulation": {}}"#).unwrap();
    assert!(SimulationSetup::load(dir.path(), mecha10_core::config::Environment::Dev).is_ok());
}
