//! `mecha10 dev --foxglove` end to end: a simulation session driven by teleop, and a client
//! that speaks Foxglove's WebSocket protocol the way Foxglove does (the `foxglove.sdk.v1`
//! subprotocol, a JSON `subscribe`, binary message data, a client `advertise` and binary
//! client messages).
//! The topics come in Foxglove's shapes, the camera decodes to an image of its stated size, a
//! Teleop panel's Twists drive the rover through teleop's keyboard source, and a page of
//! another origin, a foreign `Host` or a client without the subprotocol is refused.

#[path = "support/running.rs"]
mod running;
mod support;

use std::collections::HashMap;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

use base64::Engine as _;
use futures_util::{SinkExt as _, StreamExt as _};
use running::Running;
use serde_json::{json, Value};
use support::TestProject;
use tokio_tungstenite::tungstenite::client::IntoClientRequest as _;
use tokio_tungstenite::tungstenite::Message;

type Socket = tokio_tungstenite::WebSocketStream<tokio::net::TcpStream>;

/// `mecha10 dev --mode sim-teleop --foxglove 0` in `project` (the simulated rover and
/// teleop), and the port it printed.
fn dev(project: &TestProject) -> (Running, u16) {
    let mut command = support::mecha10(&project.root);
    command.args([
        "dev",
        "--mode",
        "sim-teleop",
        "--headless",
        "--no-web",
        "--foxglove",
        "0",
        "--for",
        "300",
    ]);
    let mut dev = Running::spawn("mecha10 dev", &mut command);
    let start = Instant::now();
    loop {
        let port = dev
            .stderr()
            .lines()
            .find(|l| l.contains("Foxglove at ws://127.0.0.1:"))
            .and_then(|l| l.split("ws://127.0.0.1:").nth(1))
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|port| port.parse().ok());
        if let Some(port) = port {
            return (dev, port);
        }
        if let Some(status) = dev.exited() {
            panic!("mecha10 dev exited ({status}):\n{}", dev.output());
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no `Foxglove at ws://...` within 120 s:\n{}",
            dev.output()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A raw upgrade request's status line.
fn status_of(port: u16, head: &str) -> String {
    let mut stream = std::net::TcpStream::connect(("127.0.0.1", port)).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    stream.write_all(head.as_bytes()).expect("write");
    let mut answer = Vec::new();
    let mut buf = [0u8; 1024];
    while !answer.windows(4).any(|w| w == b"\r\n\r\n") {
        match stream.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => answer.extend_from_slice(&buf[..n]),
        }
    }
    String::from_utf8_lossy(&answer)
        .lines()
        .next()
        .unwrap_or_default()
        .to_owned()
}

fn upgrade_head(port: u16, host: &str, extra: &str) -> String {
    format!(
        "GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n{extra}\r\n"
    )
}

async fn connect(port: u16) -> Socket {
    let mut request = format!("ws://127.0.0.1:{port}/")
        .into_client_request()
        .expect("request");
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.websocket.v1, foxglove.sdk.v1"
            .parse()
            .expect("header"),
    );
    let stream = tokio::net::TcpStream::connect(("127.0.0.1", port))
        .await
        .expect("connect");
    let (socket, response) = tokio_tungstenite::client_async(request, stream)
        .await
        .expect("the WebSocket handshake");
    assert_eq!(
        response
            .headers()
            .get("sec-websocket-protocol")
            .and_then(|v| v.to_str().ok()),
        Some("foxglove.sdk.v1"),
        "the newest subprotocol offered"
    );
    socket
}

/// What the client has seen: channels by topic, and the latest message of each subscription.
#[derive(Default)]
struct Seen {
    channels: HashMap<String, Value>,
    latest: HashMap<u32, (u64, Value)>,
    statuses: Vec<Value>,
    server_info: Option<Value>,
}

impl Seen {
    fn take(&mut self, message: Message) {
        match message {
            Message::Text(text) => {
                let value: Value = serde_json::from_str(&text).expect("JSON from the server");
                match value["op"].as_str() {
                    Some("serverInfo") => self.server_info = Some(value),
                    Some("advertise") => {
                        for channel in value["channels"].as_array().expect("channels") {
                            let topic = channel["topic"].as_str().expect("topic").to_owned();
                            self.channels.insert(topic, channel.clone());
                        }
                    }
                    Some("status") => self.statuses.push(value),
                    other => panic!("an op the server should not send: {other:?}"),
                }
            }
            Message::Binary(frame) => {
                assert_eq!(frame[0], 1, "message data");
                let subscription = u32::from_le_bytes(frame[1..5].try_into().expect("4 bytes"));
                let time = u64::from_le_bytes(frame[5..13].try_into().expect("8 bytes"));
                let value: Value = serde_json::from_slice(&frame[13..]).expect("a JSON message");
                self.latest.insert(subscription, (time, value));
            }
            _ => {}
        }
    }

    fn channel_id(&self, topic: &str) -> u64 {
        self.channels[topic]["id"].as_u64().expect("an id")
    }
}

/// Reads until `done` holds, for at most `within`.
async fn until(
    socket: &mut Socket,
    seen: &mut Seen,
    within: Duration,
    what: &str,
    done: impl Fn(&Seen) -> bool,
) {
    let deadline = tokio::time::Instant::now() + within;
    while !done(seen) {
        match tokio::time::timeout_at(deadline, socket.next()).await {
            Ok(Some(Ok(message))) => seen.take(message),
            Ok(other) => panic!("the connection ended while waiting for {what}: {other:?}"),
            Err(_) => panic!(
                "no {what} within {within:?}; channels {:?}, statuses {:?}",
                seen.channels.keys().collect::<Vec<_>>(),
                seen.statuses
            ),
        }
    }
}

fn twist(linear: f64, angular: f64) -> Vec<u8> {
    json!({
        "linear": {"x": linear, "y": 0.0, "z": 0.0},
        "angular": {"x": 0.0, "y": 0.0, "z": angular},
    })
    .to_string()
    .into_bytes()
}

fn client_message(channel: u32, message: &[u8]) -> Message {
    let mut frame = vec![1u8];
    frame.extend_from_slice(&channel.to_le_bytes());
    frame.extend_from_slice(message);
    Message::binary(frame)
}

#[test]
fn foxglove_sees_the_simulation_in_its_shapes_and_its_teleop_panel_drives() {
    let project = TestProject::init("robot");
    let (dev, port) = dev(&project);

    // Refused before any WebSocket opens.
    let page = status_of(
        port,
        &upgrade_head(
            port,
            "127.0.0.1",
            "Origin: https://evil.example\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n",
        ),
    );
    assert!(page.contains(" 403 "), "another site's page: {page}");
    let rebinding = status_of(
        port,
        &upgrade_head(
            port,
            "evil.example",
            "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n",
        ),
    );
    assert!(rebinding.contains(" 403 "), "a foreign Host: {rebinding}");
    let plain = status_of(port, &upgrade_head(port, "127.0.0.1", ""));
    assert!(plain.contains(" 400 "), "no subprotocol: {plain}");
    let app = status_of(
        port,
        &upgrade_head(
            port,
            "localhost",
            "Origin: https://app.foxglove.dev\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n",
        ),
    );
    assert!(app.contains(" 101 "), "Foxglove's web app: {app}");

    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    runtime.block_on(async {
        let mut socket = connect(port).await;
        let mut seen = Seen::default();
        let topics = [
            "/odom",
            "/tf",
            "/scan",
            "/camera/rgb",
            "/teleop/status",
            "/sim/arena",
        ];
        until(
            &mut socket,
            &mut seen,
            Duration::from_secs(90),
            "the simulation's channels",
            |s| topics.iter().all(|t| s.channels.contains_key(*t)),
        )
        .await;
        let info = seen.server_info.clone().expect("serverInfo comes first");
        assert_eq!(info["capabilities"], json!(["clientPublish"]), "{info}");
        let schema = |topic: &str| seen.channels[topic]["schemaName"].clone();
        assert_eq!(schema("/odom"), "foxglove.PoseInFrame");
        assert_eq!(schema("/tf"), "foxglove.FrameTransform");
        assert_eq!(schema("/scan"), "foxglove.LaserScan");
        assert_eq!(schema("/camera/rgb"), "foxglove.RawImage");
        assert_eq!(schema("/sim/arena"), "foxglove.SceneUpdate");
        for (topic, channel) in &seen.channels {
            assert_eq!(channel["encoding"], "json", "{topic}: {channel}");
            assert_eq!(
                channel["schemaEncoding"], "jsonschema",
                "{topic}: {channel}"
            );
            let schema: Value = serde_json::from_str(channel["schema"].as_str().expect("schema"))
                .unwrap_or_else(|e| panic!("{topic}'s schema is not JSON: {e}"));
            assert!(schema.is_object(), "{topic}: {schema}");
        }

        let subscriptions = [
            (10u32, "/odom"),
            (11, "/camera/rgb"),
            (12, "/teleop/status"),
            (13, "/sim/arena"),
        ];
        let subscribe = json!({
            "op": "subscribe",
            "subscriptions": subscriptions
                .iter()
                .map(|(id, topic)| json!({"id": id, "channelId": seen.channel_id(topic)}))
                .collect::<Vec<_>>(),
        });
        socket
            .send(Message::text(subscribe.to_string()))
            .await
            .expect("subscribe");
        until(
            &mut socket,
            &mut seen,
            Duration::from_secs(30),
            "a message on each subscription",
            |s| {
                subscriptions
                    .iter()
                    .all(|(id, _)| s.latest.contains_key(id))
            },
        )
        .await;
        // The arena, drawn by Foxglove's 3D panel: the floor, the walls, in the odom frame.
        let (_, scene) = &seen.latest[&13];
        let ids: Vec<&str> = scene["entities"]
            .as_array()
            .expect("entities")
            .iter()
            .map(|e| e["id"].as_str().expect("an id"))
            .collect();
        assert_eq!(ids[..2], ["floor", "walls"], "{scene}");
        assert_eq!(
            scene["entities"][1]["cubes"].as_array().map(Vec::len),
            Some(4)
        );
        assert_eq!(scene["entities"][0]["frame_id"], "odom");
        let (_, odom) = &seen.latest[&10];
        assert!(odom["pose"]["position"]["x"].is_number(), "{odom}");
        assert_eq!(odom["frame_id"], "odom", "{odom}");
        let (time, image) = &seen.latest[&11];
        assert!(*time > 0);
        let (width, height, step) = (
            image["width"].as_u64().expect("width"),
            image["height"].as_u64().expect("height"),
            image["step"].as_u64().expect("step"),
        );
        let pixels = base64::engine::general_purpose::STANDARD
            .decode(image["data"].as_str().expect("data"))
            .expect("base64 data");
        assert_eq!(pixels.len() as u64, step * height, "{width}×{height}");
        assert!(width > 0 && step >= width, "{image:.200}");

        // Foxglove's Teleop panel: a client channel of Twists, published at 10 Hz.
        let advertise = json!({
            "op": "advertise",
            "channels": [{"id": 7, "topic": "/cmd_vel", "encoding": "json",
                          "schemaName": "geometry_msgs/Twist"}],
        });
        socket
            .send(Message::text(advertise.to_string()))
            .await
            .expect("advertise");
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut driving = false;
        while Instant::now() < deadline && !driving {
            socket
                .send(client_message(7, &twist(0.0, 0.8)))
                .await
                .expect("a Twist");
            let wait = tokio::time::sleep(Duration::from_millis(100));
            tokio::pin!(wait);
            loop {
                tokio::select! {
                    () = &mut wait => break,
                    message = socket.next() => match message {
                        Some(Ok(message)) => seen.take(message),
                        other => panic!("the connection ended while driving: {other:?}"),
                    },
                }
            }
            let status = &seen.latest[&12].1;
            let odom = &seen.latest[&10].1["mecha10"];
            driving = status["active"] == "keyboard"
                && odom["angular_vel"]
                    .as_f64()
                    .is_some_and(|w| (w - 0.8).abs() < 0.2);
        }
        assert!(
            driving,
            "the panel's Twists did not turn the rover through teleop's keyboard source: \
             teleop {}, odom {}",
            seen.latest[&12].1, seen.latest[&10].1
        );

        // What is not a Twist never reaches the bus, and says why.
        let before = seen.statuses.len();
        socket
            .send(client_message(7, br#"{"data": "hello"}"#))
            .await
            .expect("a non-Twist");
        until(
            &mut socket,
            &mut seen,
            Duration::from_secs(10),
            "a status refusing the non-Twist",
            |s| s.statuses.len() > before,
        )
        .await;
        let refusal = &seen.statuses[before];
        assert_eq!(refusal["level"], 2, "{refusal}");
        assert!(
            refusal["message"]
                .as_str()
                .is_some_and(|m| m.contains("only Twists drive")),
            "{refusal}"
        );
        let _ = socket.close(None).await;
    });
    dev.stop();
}
