//! The listener: each connection's request head is read and judged ([`super::http`]), then
//! answered with one of the page's three files, or taken over as the page's WebSocket.

use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use futures_util::{SinkExt as _, StreamExt as _};
use mecha10_core::messages::{EStop, TeleopCommand};
use mecha10_runtime::SupervisorCommand;
use serde::Deserialize;
use tokio::io::{AsyncReadExt as _, AsyncWriteExt as _};
use tokio::net::{TcpListener, TcpStream};
use tokio_tungstenite::tungstenite::protocol::{Role, WebSocketConfig};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::WebSocketStream;

use super::http::{self, Guard, Parsed, Request};
use super::{Hub, Page, DEFAULT_PORT, PORT_TRIES};

const INDEX: &str = include_str!("page/index.html");
const APP: &str = include_str!("page/app.js");
const STYLE: &str = include_str!("page/style.css");

/// Connections served at once; more wait for the kernel's backlog.
const MAX_CONNECTIONS: usize = 32;

/// The largest message a page may send (its commands are a few dozen bytes).
const MAX_PAGE_MESSAGE: usize = 16 * 1024;

/// A page that has not taken a message in this long is closed.
const SEND_TIMEOUT: Duration = Duration::from_secs(10);

/// The shortest time between two batches to one page.
const PACE: Duration = Duration::from_millis(50);

/// How often a quiet page is pinged, so a vanished one is noticed.
const PING_EVERY: Duration = Duration::from_secs(15);

/// Binds `addr:port`. An asked-for port is that port or an error; the default one moves to
/// the next free one of [`PORT_TRIES`], then to any free port.
pub(super) async fn bind(
    addr: IpAddr,
    port: u16,
    asked: bool,
) -> anyhow::Result<(TcpListener, u16)> {
    let ports: Vec<u16> = if asked || port != DEFAULT_PORT {
        vec![port]
    } else {
        (0..PORT_TRIES)
            .map(|i| port.saturating_add(i))
            .chain([0])
            .collect()
    };
    let mut last = None;
    for p in ports {
        match TcpListener::bind(SocketAddr::new(addr, p)).await {
            Ok(listener) => {
                let bound = listener.local_addr()?.port();
                return Ok((listener, bound));
            }
            Err(e) => last = Some((p, e)),
        }
    }
    let (p, e) = last.expect("at least one port tried");
    anyhow::bail!(
        "cannot listen on {addr}:{p}: {e}; choose another port with --web-port (0 for any free one) or `web.port` in mecha10.json"
    )
}

/// Accepts connections until the session ends (the task is dropped with the runtime).
pub(super) async fn serve(listener: TcpListener, guard: Guard, hub: Arc<Hub>) {
    let guard = Arc::new(guard);
    let open = Arc::new(AtomicUsize::new(0));
    loop {
        let Ok((stream, _peer)) = listener.accept().await else {
            tokio::time::sleep(Duration::from_millis(100)).await;
            continue;
        };
        if open.load(Ordering::Acquire) >= MAX_CONNECTIONS {
            let mut stream = stream;
            let busy = http::response(503, "text/plain", b"too many connections\n", "");
            tokio::spawn(async move {
                let _ = stream.write_all(&busy).await;
            });
            continue;
        }
        open.fetch_add(1, Ordering::AcqRel);
        let (guard, hub, open) = (guard.clone(), hub.clone(), open.clone());
        tokio::spawn(async move {
            connection(stream, &guard, hub).await;
            open.fetch_sub(1, Ordering::AcqRel);
        });
    }
}

/// Reads one request head: `Err` with the answer to send when it is not a request.
pub(crate) async fn read_head(stream: &mut TcpStream) -> Result<(Request, Vec<u8>), Vec<u8>> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 2048];
    let reading = async {
        loop {
            match http::parse(&buf) {
                Parsed::Complete(request, len) => return Ok((request, buf[len..].to_vec())),
                Parsed::Invalid(why) => {
                    return Err(http::response(
                        400,
                        "text/plain",
                        format!("{why}\n").as_bytes(),
                        "",
                    ))
                }
                Parsed::Partial if buf.len() >= http::MAX_HEAD => {
                    return Err(http::response(
                        431,
                        "text/plain",
                        b"request head too large\n",
                        "",
                    ))
                }
                Parsed::Partial => {}
            }
            match stream.read(&mut chunk).await {
                Ok(0) | Err(_) => return Err(Vec::new()),
                Ok(n) => buf.extend_from_slice(&chunk[..n]),
            }
        }
    };
    match tokio::time::timeout(http::HEAD_TIMEOUT, reading).await {
        Ok(result) => result,
        Err(_) => Err(Vec::new()),
    }
}

async fn connection(mut stream: TcpStream, guard: &Guard, hub: Arc<Hub>) {
    let (request, rest) = match read_head(&mut stream).await {
        Ok(r) => r,
        Err(answer) => {
            let _ = stream.write_all(&answer).await;
            return;
        }
    };
    let admitted = match guard.check(&request) {
        Ok(a) => a,
        Err(refusal) => {
            tracing::warn!(
                "web view: refused {} {}: {}",
                request.method,
                request.path,
                refusal.reason
            );
            let body = format!("{}\n", refusal.reason);
            let _ = stream
                .write_all(&http::response(
                    refusal.status,
                    "text/plain; charset=utf-8",
                    body.as_bytes(),
                    "",
                ))
                .await;
            return;
        }
    };
    let cookie = match (&guard.token, admitted.set_cookie) {
        (Some(token), true) => http::token_cookie(token),
        _ => String::new(),
    };
    if request.method != "GET" {
        let _ = stream
            .write_all(&http::response(
                405,
                "text/plain",
                b"GET only\n",
                "Allow: GET\r\n",
            ))
            .await;
        return;
    }
    let answer = match request.path.as_str() {
        "/ws" if request.is_upgrade() => match http::upgrade_response(&request, &cookie) {
            Ok(answer) => {
                if stream.write_all(&answer).await.is_ok() {
                    let config = WebSocketConfig::default()
                        .max_message_size(Some(MAX_PAGE_MESSAGE))
                        .max_frame_size(Some(MAX_PAGE_MESSAGE));
                    let socket = WebSocketStream::from_partially_read(
                        stream,
                        rest,
                        Role::Server,
                        Some(config),
                    )
                    .await;
                    page_socket(socket, hub).await;
                }
                return;
            }
            Err(refusal) => {
                http::response(refusal.status, "text/plain", refusal.reason.as_bytes(), "")
            }
        },
        "/" | "/index.html" => {
            http::response(200, "text/html; charset=utf-8", INDEX.as_bytes(), &cookie)
        }
        "/app.js" => http::response(
            200,
            "text/javascript; charset=utf-8",
            APP.as_bytes(),
            &cookie,
        ),
        "/style.css" => http::response(200, "text/css; charset=utf-8", STYLE.as_bytes(), &cookie),
        "/favicon.ico" => http::response(204, "image/x-icon", b"", ""),
        _ => http::response(404, "text/plain", b"not found\n", ""),
    };
    let _ = stream.write_all(&answer).await;
    let _ = stream.shutdown().await;
}

/// What a page may ask.
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum Command {
    Drive { linear: f64, angular: f64 },
    Estop { engaged: bool },
    Mode { mode: String },
    Restart { node: String },
    Echo { topic: Option<String> },
}

/// The fastest a page may drive: well past teleop's own limits, which clamp again.
const DRIVE_LIMIT: f64 = 10.0;

/// Serves one page until it closes: its outbox out, its commands in.
async fn page_socket(socket: WebSocketStream<TcpStream>, hub: Arc<Hub>) {
    let page = hub.open_page();
    let (mut tx, mut rx) = socket.split();
    let writer = {
        let page = page.clone();
        async move {
            loop {
                // At most one batch per PACE: what comes faster is conflated in the outbox,
                // so a 50 Hz topic costs a page 20 messages a second, the newest each time.
                let batch_at = tokio::time::Instant::now();
                let frames = page.outbox.lock().map(|mut o| o.take()).unwrap_or_default();
                for frame in frames {
                    match tokio::time::timeout(SEND_TIMEOUT, tx.send(Message::text(frame))).await {
                        Ok(Ok(())) => {}
                        _ => return,
                    }
                }
                tokio::time::sleep_until(batch_at + PACE).await;
                if tokio::time::timeout(PING_EVERY, page.ready.notified())
                    .await
                    .is_err()
                    && tokio::time::timeout(SEND_TIMEOUT, tx.send(Message::Ping(Vec::new().into())))
                        .await
                        .map_or(true, |r| r.is_err())
                {
                    return;
                }
            }
        }
    };
    let reader = {
        let (hub, page) = (hub.clone(), page.clone());
        async move {
            let mut teleop: Option<crate::session::Teleop> = None;
            while let Some(Ok(message)) = rx.next().await {
                let text = match message {
                    Message::Text(text) => text,
                    Message::Close(_) => return,
                    _ => continue,
                };
                let command = match serde_json::from_str::<Command>(&text) {
                    Ok(c) => c,
                    Err(e) => {
                        page.put(
                            "note",
                            note(&format!("the server did not understand the page: {e}")),
                        );
                        continue;
                    }
                };
                act(command, &hub, &page, &mut teleop).await;
            }
        }
    };
    tokio::select! {
        _ = writer => {}
        _ = reader => {}
    }
    hub.close_page(&page);
}

fn note(text: &str) -> String {
    serde_json::json!({"type": "note", "text": text}).to_string()
}

async fn act(
    command: Command,
    hub: &Hub,
    page: &Page,
    teleop: &mut Option<crate::session::Teleop>,
) {
    match command {
        Command::Drive { linear, angular } => {
            if !(linear.is_finite() && angular.is_finite()) {
                page.put("note", note("drive: speeds must be finite numbers"));
                return;
            }
            let command = TeleopCommand {
                source: "keyboard".into(),
                linear: linear.clamp(-DRIVE_LIMIT, DRIVE_LIMIT),
                angular: angular.clamp(-DRIVE_LIMIT, DRIVE_LIMIT),
            };
            match super::feed::teleop(hub, teleop).await {
                Some(t) => {
                    if let Err(e) = t.cmd.publish_json(&command).await {
                        page.put("note", note(&format!("teleop: {e}")));
                    }
                }
                None => page.put("note", note("teleop: the bus is not reachable yet")),
            }
        }
        Command::Estop { engaged } => match super::feed::teleop(hub, teleop).await {
            Some(t) => {
                if let Err(e) = t.estop.publish_json(&EStop { engaged }).await {
                    page.put("note", note(&format!("e-stop: {e}")));
                } else {
                    let what = if engaged {
                        "e-stop engaged"
                    } else {
                        "e-stop released"
                    };
                    hub.broadcast("note", &note(what));
                }
            }
            None => page.put("note", note("e-stop: the bus is not reachable yet")),
        },
        Command::Mode { mode } => {
            let mode = if mode == "default" {
                hub.switcher
                    .project
                    .default_mode()
                    .unwrap_or("dev")
                    .to_owned()
            } else {
                mode
            };
            let text = match hub.switcher.switch(&mode) {
                Ok(text) => text,
                Err(text) => text.lines().next().unwrap_or_default().to_owned(),
            };
            hub.broadcast("note", &note(&text));
        }
        Command::Restart { node } => {
            let known = hub.switcher.running.lock().is_ok_and(|r| r.contains(&node));
            if !known {
                page.put(
                    "note",
                    note(&format!("restart: `{node}` is not running in this mode")),
                );
                return;
            }
            let _ = hub
                .switcher
                .commands
                .send(SupervisorCommand::Restart(node.clone()));
            page.put("note", note(&format!("restarting {node}")));
        }
        Command::Echo { topic } => {
            let topic = topic.filter(|t| mecha10_messaging::TopicPath::new(t).is_ok());
            if let Ok(mut echo) = page.echo.lock() {
                *echo = topic;
            }
        }
    }
}
