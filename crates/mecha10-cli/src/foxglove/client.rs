//! One Foxglove client: the checks before the WebSocket opens, then its subscriptions and the
//! channels it publishes on.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use futures_util::{SinkExt as _, StreamExt as _};
use tokio::io::AsyncWriteExt as _;
use tokio::net::{TcpListener, TcpStream};
use tokio_tungstenite::tungstenite::protocol::{Role, WebSocketConfig};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::WebSocketStream;

use super::protocol::{self, ClientChannel, ClientOp};
use super::Server;
use crate::web::http;

/// The largest message a client may send: a Twist is tens of bytes.
const MAX_CLIENT_MESSAGE: usize = 64 * 1024;

/// How often a client is told that its queue overflowed, at most.
const DROP_REPORT: Duration = Duration::from_secs(2);

pub(super) async fn serve(listener: TcpListener, server: Arc<Server>) {
    loop {
        let Ok((stream, _peer)) = listener.accept().await else {
            tokio::time::sleep(Duration::from_millis(100)).await;
            continue;
        };
        tokio::spawn(connection(stream, server.clone()));
    }
}

/// Why a connection is refused, as the HTTP answer says it.
fn refusal(status: u16, reason: &str) -> Vec<u8> {
    tracing::warn!("foxglove: refused a connection: {reason}");
    http::response(
        status,
        "text/plain; charset=utf-8",
        format!("{reason}\n").as_bytes(),
        "",
    )
}

/// The answer to a request head: the subprotocol to speak, or the refusal to send.
fn admit(request: &http::Request, server: &Server) -> Result<&'static str, Vec<u8>> {
    server
        .guard
        .check_host(request)
        .map_err(|r| refusal(r.status, &r.reason))?;
    let origin = request.header("origin");
    if !protocol::origin_allowed(origin, &server.origins) {
        return Err(refusal(
            403,
            &format!(
                "Origin `{}` is not Foxglove's; `--foxglove-origin {0}` accepts it",
                origin.unwrap_or_default()
            ),
        ));
    }
    if request.method != "GET" || !request.is_upgrade() {
        return Err(refusal(
            400,
            "this is a Foxglove WebSocket server: connect with Foxglove's \"Open connection\"",
        ));
    }
    protocol::choose_subprotocol(request.header("sec-websocket-protocol")).ok_or_else(|| {
        refusal(
            400,
            &format!(
                "offer one of the subprotocols {} (Sec-WebSocket-Protocol)",
                protocol::SUBPROTOCOLS.join(", ")
            ),
        )
    })
}

async fn connection(mut stream: TcpStream, server: Arc<Server>) {
    let (request, rest) = match crate::web::server::read_head(&mut stream).await {
        Ok(r) => r,
        Err(answer) => {
            let _ = stream.write_all(&answer).await;
            return;
        }
    };
    let subprotocol = match admit(&request, &server) {
        Ok(s) => s,
        Err(answer) => {
            let _ = stream.write_all(&answer).await;
            return;
        }
    };
    let extra = format!("Sec-WebSocket-Protocol: {subprotocol}\r\n");
    let answer = match http::upgrade_response(&request, &extra) {
        Ok(answer) => answer,
        Err(r) => {
            let _ = stream.write_all(&refusal(r.status, &r.reason)).await;
            return;
        }
    };
    let Some(joined) = server.join() else {
        let _ = stream
            .write_all(&refusal(503, "too many Foxglove clients"))
            .await;
        return;
    };
    if stream.write_all(&answer).await.is_ok() {
        let config = WebSocketConfig::default()
            .max_message_size(Some(MAX_CLIENT_MESSAGE))
            .max_frame_size(Some(MAX_CLIENT_MESSAGE));
        let socket =
            WebSocketStream::from_partially_read(stream, rest, Role::Server, Some(config)).await;
        let id = joined.id;
        run(socket, &server, joined).await;
        server.leave(id);
    } else {
        server.leave(joined.id);
    }
}

async fn run(mut socket: WebSocketStream<TcpStream>, server: &Server, joined: super::Joined) {
    let super::Joined {
        id,
        mut queue,
        queued,
        channels,
    } = joined;
    let info = protocol::ServerInfo {
        name: "mecha10",
        capabilities: &["clientPublish"],
        supported_encodings: &["json"],
        session_id: format!("{}-{id}", std::process::id()),
    };
    let hello = serde_json::to_string(&info).unwrap_or_default();
    if socket.send(Message::text(hello)).await.is_err() {
        return;
    }
    if !channels.is_empty()
        && socket
            .send(Message::text(super::advertise_text(&channels)))
            .await
            .is_err()
    {
        return;
    }
    let mut published: HashMap<u32, ClientChannel> = HashMap::new();
    let mut report = tokio::time::interval(DROP_REPORT);
    loop {
        tokio::select! {
            frame = queue.recv() => {
                let Some(frame) = frame else { return };
                let len = frame.len();
                let sent = socket.send(frame).await;
                queued.fetch_sub(len, std::sync::atomic::Ordering::AcqRel);
                if sent.is_err() {
                    return;
                }
            }
            incoming = socket.next() => {
                let reply = match incoming {
                    Some(Ok(Message::Text(text))) => on_text(server, id, &text, &mut published),
                    Some(Ok(Message::Binary(frame))) => on_binary(server, &frame, &published).await,
                    Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                    Some(Ok(_)) => None,
                };
                if let Some((level, message)) = reply {
                    if status(&mut socket, level, &message).await.is_err() {
                        return;
                    }
                }
            }
            _ = report.tick() => {
                let (dropped, channels) = server.take_losses(id);
                if let Some(channels) = channels {
                    // An advertisement was lost with the rest: all of them again, ids and all.
                    let text = super::advertise_text(&channels);
                    if socket.send(Message::text(text)).await.is_err() {
                        return;
                    }
                }
                if dropped > 0 {
                    let message = format!("{dropped} message(s) dropped: this client reads more slowly than the robot publishes");
                    if status(&mut socket, 1, &message).await.is_err() {
                        return;
                    }
                }
            }
        }
    }
}

async fn status(
    socket: &mut WebSocketStream<TcpStream>,
    level: u8,
    message: &str,
) -> Result<(), tokio_tungstenite::tungstenite::Error> {
    let text = serde_json::to_string(&protocol::Status { level, message }).unwrap_or_default();
    socket.send(Message::text(text)).await
}

/// A client's text message; a status line (level, text) to send back when it needs one.
fn on_text(
    server: &Server,
    id: u64,
    text: &str,
    published: &mut HashMap<u32, ClientChannel>,
) -> Option<(u8, String)> {
    match protocol::client_op(text) {
        Ok(ClientOp::Subscribe { subscriptions }) => {
            let unknown: Vec<String> = subscriptions
                .iter()
                .filter(|s| !server.subscribe(id, s.id, s.channel_id))
                .map(|s| s.channel_id.to_string())
                .collect();
            (!unknown.is_empty()).then(|| {
                (
                    1,
                    format!("no channel {}: nothing to subscribe to", unknown.join(", ")),
                )
            })
        }
        Ok(ClientOp::Unsubscribe { subscription_ids }) => {
            for subscription in subscription_ids {
                server.unsubscribe(id, subscription);
            }
            None
        }
        Ok(ClientOp::Advertise { channels }) => {
            let mut refused = Vec::new();
            for channel in channels {
                if channel.encoding != "json" {
                    refused.push(format!("{} ({})", channel.topic, channel.encoding));
                    continue;
                }
                published.insert(channel.id, channel);
            }
            (!refused.is_empty()).then(|| {
                (
                    2,
                    format!(
                        "only JSON is taken, not {}: send a Twist (Foxglove's Teleop panel) to drive",
                        refused.join(", ")
                    ),
                )
            })
        }
        Ok(ClientOp::Unadvertise { channel_ids }) => {
            for channel in channel_ids {
                published.remove(&channel);
            }
            None
        }
        Err(why) => Some((1, why)),
    }
}

/// A client's message on one of its channels: a Twist drives; anything else is refused.
async fn on_binary(
    server: &Server,
    frame: &[u8],
    published: &HashMap<u32, ClientChannel>,
) -> Option<(u8, String)> {
    let (channel, message) = match protocol::client_message(frame) {
        Ok(m) => m,
        Err(why) => return Some((1, why)),
    };
    let Some(channel) = published.get(&channel) else {
        return Some((1, format!("client channel {channel} was not advertised")));
    };
    match protocol::velocity(message) {
        Ok((linear, angular)) => match server.drive(linear, angular).await {
            Ok(()) => None,
            Err(why) => Some((2, format!("teleop: {why}"))),
        },
        Err(why) => Some((
            2,
            format!(
                "{}: {why}; only Twists drive the robot (through teleop's keyboard source)",
                channel.topic
            ),
        )),
    }
}
