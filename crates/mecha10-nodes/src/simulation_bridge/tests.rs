use std::time::Duration;

use mecha10_core::messages::{topics, Image, Odometry, Twist};
use mecha10_core::messaging::{Bus, TopicPath};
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
