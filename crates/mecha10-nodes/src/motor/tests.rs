use std::time::Duration;

use mecha10_core::messages::{MotorStatus, Odometry, Twist, Watchdog};
use mecha10_core::messaging::Bus;
use mecha10_core::testing::NodeHarness;
use mecha10_core::{Clock, NodeImpl};

use super::control::Controller;
use super::serial::{velocity_line, EncoderLines};
use super::*;
use crate::framework::FrameworkNodeImpl;

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

fn twist(linear: f64, angular: f64) -> Twist {
    Twist { linear, angular }
}

fn controller(config: &MotorConfig) -> Controller {
    Controller::new(config.limits(), config.wheel_base.get())
}

#[test]
fn commands_are_clamped_to_the_speed_limits() {
    let config = MotorConfig {
        max_linear_accel: AccelerationLimit::literal(1e6),
        max_angular_accel: AccelerationLimit::literal(1e6),
        ..Default::default()
    };
    let mut c = controller(&config);
    c.step(ms(0));
    c.command(ms(0), twist(5.0, -9.0));
    assert_eq!(c.step(ms(20)).commanded, twist(1.0, -2.0));
    c.command(ms(20), twist(-0.25, 0.5));
    assert_eq!(c.step(ms(40)).commanded, twist(-0.25, 0.5));
}

#[test]
fn acceleration_is_limited_both_ways() {
    let mut c = controller(&MotorConfig::default());
    c.step(ms(0));
    c.command(ms(0), twist(1.0, 2.0));
    let mut last = Twist::ZERO;
    for i in 1..=25 {
        // Keep commanding so the watchdog stays quiet.
        c.command(ms(i * 20), twist(1.0, 2.0));
        last = c.step(ms(i * 20)).commanded;
    }
    // 0.5 s at 1 m/s² and 4 rad/s².
    assert!((last.linear - 0.5).abs() < 1e-9, "{last:?}");
    assert!((last.angular - 2.0).abs() < 1e-9, "{last:?}");
    c.command(ms(520), twist(-1.0, 0.0));
    // 40 ms since the last step.
    let next = c.step(ms(540)).commanded;
    assert!((next.linear - 0.46).abs() < 1e-9, "{next:?}");
    assert!((next.angular - 1.84).abs() < 1e-9, "{next:?}");
}

#[test]
fn the_watchdog_stops_at_the_timeout_without_a_ramp() {
    let config = MotorConfig::default();
    let mut c = controller(&config);
    c.step(ms(0));
    assert_eq!(c.watchdog_deadline(), None, "not armed before a command");
    c.command(ms(0), twist(0.3, 0.0));
    for i in 1..25 {
        assert!(!c.step(ms(i * 20)).stop);
    }
    assert_eq!(c.watchdog_deadline(), Some(ms(500)));
    let step = c.step(ms(500));
    assert!(step.stop && step.watchdog_changed && step.stopped_motion);
    assert_eq!(step.commanded, Twist::ZERO);
    assert_eq!(c.watchdog_deadline(), None, "fired");
    assert_eq!(c.status(ms(500), "x".into()).watchdog, Watchdog::TimedOut);
    c.command(ms(600), twist(0.3, 0.0));
    // Ramps up again: 1 m/s² over the 0.12 s since the last step.
    let again = c.step(ms(620)).commanded.linear;
    assert!((again - 0.12).abs() < 1e-9, "{again}");
}

#[test]
fn odometry_integrates_wheel_travel() {
    let mut c = controller(&MotorConfig::default());
    c.feedback(ms(0), Some(WheelTravel::default()));
    c.feedback(
        ms(1000),
        Some(WheelTravel {
            left: 0.5,
            right: 0.5,
        }),
    );
    let odom = c.odometry();
    assert!((odom.x - 0.5).abs() < 1e-12 && odom.y.abs() < 1e-12);
    assert!((odom.linear_vel - 0.5).abs() < 1e-12);
    // A quarter turn on the spot: wheels ±(π/2 · 0.3 / 2).
    let arc = std::f64::consts::FRAC_PI_2 * 0.15;
    c.feedback(
        ms(2000),
        Some(WheelTravel {
            left: 0.5 - arc,
            right: 0.5 + arc,
        }),
    );
    let odom = c.odometry();
    assert!((odom.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!((odom.x - 0.5).abs() < 1e-12);
    assert_eq!(odom.timestamp, 2.0);
}

#[test]
fn wheel_speeds_and_body_velocity_convert_both_ways() {
    let wheels = WheelSpeeds::from_twist(twist(0.5, 1.0), 0.3);
    assert_eq!(
        wheels,
        WheelSpeeds {
            left: 0.35,
            right: 0.65
        }
    );
    let back = wheels.to_twist(0.3);
    assert!((back.linear - 0.5).abs() < 1e-12 && (back.angular - 1.0).abs() < 1e-12);
}

#[test]
fn the_line_protocol_is_pinned() {
    let line = velocity_line(WheelSpeeds {
        left: 0.25,
        right: -0.1204,
    });
    assert_eq!(line.as_bytes(), b"V 250 -120\n");
    assert_eq!(velocity_line(WheelSpeeds::default()), "V 0 0\n");
    let mut lines = EncoderLines::default();
    assert_eq!(lines.push(b"E 10"), None);
    assert_eq!(lines.push(b"234 -877\r\nE 1"), Some((10234, -877)));
    assert_eq!(lines.push(b" 2\nE 3 4\n"), Some((3, 4)), "the newest wins");
    for junk in [
        &b"debug: hello\n"[..],
        b"E 1\n",
        b"E 1 2 3\n",
        b"E a b\n",
        b"e 1 2\n",
    ] {
        assert_eq!(lines.push(junk), None, "{junk:?}");
    }
    let mut overlong = vec![b'E'; 100];
    overlong.extend_from_slice(b" 1 2\nE 5 6\n");
    assert_eq!(lines.push(&overlong), Some((5, 6)));
}

/// A pseudo-terminal pair: the master's fd, the slave's device path.
struct Pty {
    master: libc::c_int,
    slave: libc::c_int,
    path: String,
}

impl Pty {
    fn open() -> Pty {
        let (mut master, mut slave) = (0, 0);
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: the out-pointers are valid for writes, `name` is larger than any pty path,
        // and the termios and winsize pointers may be null.
        let rc = unsafe {
            libc::openpty(
                &mut master,
                &mut slave,
                name.as_mut_ptr(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        assert_eq!(rc, 0, "openpty");
        // SAFETY: openpty wrote a NUL-terminated path into `name`.
        let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        Pty {
            master,
            slave,
            path,
        }
    }

    fn write(&self, bytes: &[u8]) {
        // SAFETY: `bytes` is valid for reads of its length; the fd is open.
        let n = unsafe { libc::write(self.master, bytes.as_ptr().cast(), bytes.len()) };
        assert_eq!(n, bytes.len() as isize);
    }

    /// Whether the slave side has bytes to read within 5 s (both fds open the same device).
    fn wait_readable(&self) -> bool {
        let mut poll = libc::pollfd {
            fd: self.slave,
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd.
        unsafe { libc::poll(&mut poll, 1, 5000) > 0 }
    }

    /// Exactly `len` bytes the slave side wrote.
    fn read(&self, len: usize) -> Vec<u8> {
        let mut out = vec![0u8; len];
        let mut got = 0;
        while got < len {
            // SAFETY: the slice from `got` is valid for writes of `len - got` bytes.
            let n = unsafe { libc::read(self.master, out[got..].as_mut_ptr().cast(), len - got) };
            assert!(n > 0, "read from the pty master");
            got += n as usize;
        }
        out
    }
}

impl Drop for Pty {
    fn drop(&mut self) {
        // SAFETY: both fds were opened by openpty and are closed once.
        unsafe {
            libc::close(self.master);
            libc::close(self.slave);
        }
    }
}

#[test]
fn the_serial_driver_speaks_the_protocol_over_a_pty() {
    let pty = Pty::open();
    let config = SerialConfig {
        port: pty.path.clone(),
        baud: 115_200,
        ticks_per_metre: 2000.0,
    };
    let mut driver = SerialDriver::open(&config).unwrap();
    assert_eq!(driver.describe(), format!("serial {}", pty.path));
    assert_eq!(
        driver.read_travel(ms(0)).unwrap(),
        None,
        "nothing reported yet"
    );
    driver
        .set_wheel_speeds(
            ms(0),
            WheelSpeeds {
                left: 0.25,
                right: -0.12,
            },
        )
        .unwrap();
    assert_eq!(pty.read(11), b"V 250 -120\n");
    pty.write(b"E 1000 -50");
    pty.write(b"0\r\nboot ok\n");
    // The kernel moves the bytes to the slave side on its own time: wait until they are there.
    let travel = loop {
        if let Some(travel) = driver.read_travel(ms(20)).unwrap() {
            break travel;
        }
        assert!(pty.wait_readable(), "the E line reached the slave side");
    };
    assert_eq!(
        travel,
        WheelTravel {
            left: 0.5,
            right: -0.25
        }
    );
    driver.stop(ms(40)).unwrap();
    assert_eq!(pty.read(6), b"V 0 0\n");
    drop(driver);
    assert_eq!(pty.read(6), b"V 0 0\n", "a dropped driver stops the board");
}

#[tokio::test]
async fn a_serial_port_that_does_not_exist_fails_init_as_a_config_error_not_preflight() {
    let config: MotorConfig = serde_json::from_value(serde_json::json!({
        "driver": { "serial": { "port": "/dev/ttyMECHA10-none" } }
    }))
    .unwrap();
    Motor::preflight(Path::new("."), Environment::Dev, &config).unwrap();
    let error = Motor::init(config).await.unwrap_err();
    let message = error.to_string();
    assert!(
        message.starts_with("driver.serial.port: cannot open `/dev/ttyMECHA10-none`"),
        "{message}"
    );
    assert!(matches!(
        error.downcast_ref::<mecha10_core::Error>(),
        Some(mecha10_core::Error::InvalidField { .. })
    ));
}

#[test]
fn bad_values_are_located_config_errors() {
    let cases = [
        (
            r#"{"max_linear_vel": -1}"#,
            "max_linear_vel: expected a speed in m/s or rad/s from 0.001 to 100",
        ),
        (
            r#"{"cmd_timeout_secs": 0}"#,
            "cmd_timeout_secs: expected a number of seconds from 0.001",
        ),
        (
            r#"{"max_angular_accel": 0}"#,
            "max_angular_accel: expected an acceleration",
        ),
        (
            r#"{"driver": "stepper"}"#,
            "driver: unknown variant `stepper`",
        ),
        (
            r#"{"driver": {"serial": {"port": "/dev/x", "bauds": 9600}}}"#,
            "driver.serial.bauds: unknown field `bauds`; did you mean `baud`?",
        ),
        (
            r#"{"wheel_base": 0}"#,
            "wheel_base: expected a length in metres",
        ),
    ];
    for (text, wanted) in cases {
        let doc = mecha10_jsonc::Document::parse("motor.json", text).unwrap();
        let error = doc
            .deserialize_at::<MotorConfig>(&mecha10_jsonc::JsonPath::root())
            .unwrap_err()
            .to_string();
        assert!(
            error.starts_with("motor.json:1:") && error.contains(wanted),
            "{text}: {error}"
        );
    }
    let config: MotorConfig = serde_json::from_value(serde_json::json!({
        "driver": { "serial": { "port": "/dev/ttyUSB0", "baud": 12 } }
    }))
    .unwrap();
    let error = Motor::preflight(Path::new("."), Environment::Dev, &config).unwrap_err();
    assert!(error
        .to_string()
        .starts_with("driver.serial.baud: expected a rate"));
}

#[test]
fn status_wire_format_is_pinned() {
    let c = controller(&MotorConfig::default());
    let status = serde_json::to_value(c.status(ms(1500), "simulated".into())).unwrap();
    assert_eq!(
        status,
        serde_json::json!({
            "timestamp": 1.5,
            "driver": "simulated",
            "requested": {"linear": 0.0, "angular": 0.0},
            "commanded": {"linear": 0.0, "angular": 0.0},
            "actual": null,
            "watchdog": "waiting",
            "limits": {
                "max_linear_vel": 1.0, "max_angular_vel": 2.0,
                "max_linear_accel": 1.0, "max_angular_accel": 4.0,
                "cmd_timeout_secs": 0.5
            }
        })
    );
}

/// The motor in its harness on the default simulated drive, past its first step at time 0.
async fn motor(config: MotorConfig) -> NodeHarness<Motor> {
    let motor = Motor::init(config).await.unwrap();
    let mut h = NodeHarness::builder().node(motor).start().await.unwrap();
    h.next::<Odometry>("odom").await.unwrap();
    h
}

/// Moves the clock one 20 ms step and returns that step's odometry.
async fn step(h: &mut NodeHarness<Motor>) -> Odometry {
    h.advance(ms(20)).await.unwrap();
    let at = h.now().as_secs_f64();
    h.next_where::<Odometry>("odom", |o| o.timestamp >= at - 1e-9)
        .await
        .unwrap()
}

async fn command(h: &mut NodeHarness<Motor>, linear: f64) {
    h.input("cmd_vel", &twist(linear, 0.0)).await.unwrap();
}

#[tokio::test]
async fn the_watchdog_brings_the_robot_to_zero_within_the_timeout_on_the_simulated_clock() {
    let config = MotorConfig {
        max_linear_accel: AccelerationLimit::literal(1e6),
        ..Default::default()
    };
    let mut h = motor(config).await;
    // A controller commanding every step for 1 s.
    for _ in 0..50 {
        command(&mut h, 0.5).await;
        let odom = step(&mut h).await;
        assert!(odom.linear_vel <= 0.5 + 1e-9);
    }
    let moving = step(&mut h).await;
    assert!((moving.linear_vel - 0.5).abs() < 1e-9, "{moving:?}");
    // The last command went out at 0.98 s and the node read it then, or at the latest when
    // the clock reached 1.0 s: the wheels must stand still by 1.5 s.
    let mut stopped_at = None;
    let mut last_x = moving.x;
    while h.now() < ms(2000) {
        let odom = step(&mut h).await;
        if odom.linear_vel == 0.0 && stopped_at.is_none() {
            stopped_at = Some(h.now());
            last_x = odom.x;
        }
        if stopped_at.is_some() {
            assert_eq!(odom.x, last_x, "still at {odom:?}");
        }
    }
    // Odometry at a step measures the interval before it, so the stop shows one step later.
    let stopped_at = stopped_at.expect("the robot stopped");
    assert!(
        stopped_at >= ms(1480) && stopped_at <= ms(1520),
        "stopped at {stopped_at:?}"
    );
    let status = h
        .next_where::<MotorStatus>("status", |s| s.watchdog == Watchdog::TimedOut)
        .await
        .unwrap();
    assert!(
        status.timestamp >= 1.48 - 1e-9 && status.timestamp <= 1.5 + 1e-9,
        "{status:?}"
    );
    assert_eq!(status.commanded, Twist::ZERO);
    assert_eq!(status.requested, twist(0.5, 0.0));
    h.stop().await.unwrap();
}

#[tokio::test]
async fn commands_through_the_bus_are_clamped_and_ramped() {
    let mut h = motor(MotorConfig::default()).await;
    let mut odom = Odometry::default();
    for _ in 0..100 {
        command(&mut h, 3.0).await;
        odom = step(&mut h).await;
    }
    // Ramped at 1 m/s² to the 1 m/s limit within the first second, then 1 s at the limit.
    assert!((odom.linear_vel - 1.0).abs() < 1e-9, "{odom:?}");
    assert!((1.4..1.55).contains(&odom.x), "{odom:?}");
    h.stop().await.unwrap();
}

fn resolved(text: &str) -> mecha10_core::config::ResolvedConfig {
    mecha10_core::config::ResolvedConfig {
        file: "configs/nodes/@mecha10/motor/config.json".into(),
        document: std::sync::Arc::new(
            mecha10_jsonc::Document::parse("configs/nodes/@mecha10/motor/config.json", text)
                .unwrap(),
        ),
        section: mecha10_jsonc::JsonPath::root().key("production"),
        environment: Environment::Production,
    }
}

#[test]
fn the_build_check_passes_a_robot_port_it_does_not_have_and_locates_bad_values() {
    let check = crate::framework_node("motor").unwrap().check_config;
    let root = Path::new(".");
    let robot = resolved(
        r#"{"dev": {}, "production": {"driver": {"serial": {"port": "/dev/ttyMECHA10-none"}}}}"#,
    );
    check(root, Environment::Production, Some(&robot)).unwrap();
    let bad = resolved(
        "{\"dev\": {},\n \"production\": {\"driver\": {\"serial\": {\"port\": \"/dev/x\", \"baud\": 7}}}}",
    );
    let error = check(root, Environment::Production, Some(&bad))
        .unwrap_err()
        .to_string();
    assert!(
        error.starts_with(
            "configs/nodes/@mecha10/motor/config.json:2:65: production.driver.serial.baud: expected a rate"
        ),
        "{error}"
    );
    let negative = resolved(r#"{"dev": {}, "production": {"max_angular_vel": -2}}"#);
    let error = check(root, Environment::Production, Some(&negative))
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("production.max_angular_vel: expected a speed"),
        "{error}"
    );
}

#[tokio::test]
async fn a_missing_port_stops_the_node_with_an_error_in_the_file() {
    let source = resolved(
        "{\"dev\": {},\n \"production\": {\"driver\": {\"serial\": {\"port\": \"/dev/ttyMECHA10-none\"}}}}",
    );
    let (_stop, shutdown) = tokio::sync::watch::channel(false);
    let launch = mecha10_core::NodeLaunch {
        config: source.value(),
        config_source: Some(source),
        bus: Bus::in_process(),
        clock: Clock::simulated(),
        shutdown,
        traffic: Default::default(),
    };
    let error = mecha10_core::run_node::<Motor>(launch).await.unwrap_err();
    assert!(mecha10_core::config_error(&error).is_some(), "{error:#}");
    let message = error.to_string();
    assert!(
        message.starts_with(
            "configs/nodes/@mecha10/motor/config.json:2:47: production.driver.serial.port: cannot open `/dev/ttyMECHA10-none`: "
        ),
        "{message}"
    );
}

#[test]
fn the_generated_file_passes_the_build_check_in_both_environments() {
    let text = serde_json::to_string_pretty(&default_config_file()).unwrap();
    let check = crate::framework_node("motor").unwrap().check_config;
    for environment in [Environment::Dev, Environment::Production] {
        let mut config = resolved(&text);
        config.section = mecha10_jsonc::JsonPath::root().key(environment.as_str());
        config.environment = environment;
        check(Path::new("."), environment, Some(&config)).unwrap();
    }
    let production: MotorConfig =
        serde_json::from_value(default_config_file()["production"].clone()).unwrap();
    assert!(matches!(production.driver, DriverConfig::Serial(ref s) if s.port == "/dev/ttyUSB0"));
}
