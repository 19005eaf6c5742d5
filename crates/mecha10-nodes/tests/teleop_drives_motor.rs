//! Teleop and the motor on one bus and one simulated clock, as the `teleop` mode runs them:
//! a keyboard command moves the robot, the e-stop stops it and holds it.

use std::time::Duration;

use mecha10_core::messages::{topics, EStop, Odometry, TeleopCommand, Twist};
use mecha10_core::messaging::Bus;
use mecha10_core::{Clock, Context, NodeImpl};
use mecha10_nodes::motor::{Motor, MotorConfig};
use mecha10_nodes::teleop::{Teleop, TeleopConfig};

async fn context(
    name: &str,
    bus: &Bus,
    clock: &Clock,
    topics: mecha10_core::TopicsConfig,
) -> Context {
    Context::builder(name)
        .bus(bus.clone())
        .clock(clock.clone())
        .topics(topics)
        .build()
        .await
        .unwrap()
}

#[tokio::test]
async fn a_keyboard_command_moves_the_robot_and_the_estop_stops_it() {
    let bus = Bus::in_process();
    let clock = Clock::simulated();
    let ctl = context("keyboard", &bus, &clock, Default::default()).await;
    let mut odom = ctl.subscribe::<Odometry>(topics::ODOM).await.unwrap();
    let mut cmd_vel = ctl.subscribe::<Twist>(topics::CMD_VEL).await.unwrap();
    let motor = Motor::init(MotorConfig::default()).await.unwrap();
    let teleop = Teleop::init(TeleopConfig::default()).await.unwrap();
    let motor_ctx = context("motor", &bus, &clock, Motor::default_topics()).await;
    let teleop_ctx = context("teleop", &bus, &clock, Teleop::default_topics()).await;
    let motor = tokio::spawn(motor.run(motor_ctx));
    let teleop = tokio::spawn(teleop.run(teleop_ctx));

    // Steps the clock by 20 ms and returns the motor's odometry of that step.
    async fn step(clock: &Clock, odom: &mut mecha10_core::Receiver<Odometry>) -> Odometry {
        clock.advance(Duration::from_millis(20));
        let now = clock.now().as_secs_f64();
        loop {
            let o = tokio::time::timeout(Duration::from_secs(10), odom.recv())
                .await
                .expect("the motor answered")
                .unwrap()
                .unwrap();
            if o.timestamp >= now - 1e-9 {
                return o;
            }
        }
    }

    let key = TeleopCommand {
        source: "keyboard".into(),
        linear: 0.4,
        angular: 0.0,
    };
    let mut last = Odometry::default();
    for _ in 0..50 {
        ctl.publish_to(topics::TELEOP_CMD, &key).await.unwrap();
        last = step(&clock, &mut odom).await;
    }
    assert!((last.linear_vel - 0.4).abs() < 1e-9, "{last:?}");
    assert!(last.x > 0.25, "{last:?}");

    ctl.publish_to(topics::TELEOP_ESTOP, &EStop { engaged: true })
        .await
        .unwrap();
    // Wait until teleop has sent the e-stop's zero, then let the motor ramp down.
    loop {
        let twist = tokio::time::timeout(Duration::from_secs(10), cmd_vel.recv())
            .await
            .expect("teleop answered")
            .unwrap()
            .unwrap();
        if twist == Twist::ZERO {
            break;
        }
    }
    for _ in 0..40 {
        ctl.publish_to(topics::TELEOP_CMD, &key).await.unwrap();
        last = step(&clock, &mut odom).await;
    }
    assert_eq!(last.linear_vel, 0.0, "held by the e-stop: {last:?}");
    let held_at = last.x;
    for _ in 0..10 {
        ctl.publish_to(topics::TELEOP_CMD, &key).await.unwrap();
        last = step(&clock, &mut odom).await;
    }
    assert_eq!(last.x, held_at);
    motor.abort();
    teleop.abort();
}
