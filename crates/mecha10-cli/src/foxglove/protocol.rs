//! The part of Foxglove's WebSocket protocol (`foxglove.sdk.v1`, formerly
//! `foxglove.websocket.v1`) that `mecha10 dev --foxglove` speaks: the server's `serverInfo`,
//! `advertise`, `unadvertise` and `status` and its binary message data; the client's
//! `subscribe`, `unsubscribe`, `advertise` and `unadvertise` and its binary client message data.

use serde::{Deserialize, Serialize};

/// The subprotocols we answer to, in the order we prefer them.
pub(crate) const SUBPROTOCOLS: &[&str] = &["foxglove.sdk.v1", "foxglove.websocket.v1"];

/// The subprotocol to answer a `Sec-WebSocket-Protocol` header with: ours that the client
/// offers, the most preferred first.
pub(crate) fn choose_subprotocol(offered: Option<&str>) -> Option<&'static str> {
    let offered: Vec<&str> = offered?.split(',').map(str::trim).collect();
    SUBPROTOCOLS
        .iter()
        .copied()
        .find(|ours| offered.contains(ours))
}

/// The binary opcode of message data, both ways.
const MESSAGE_DATA: u8 = 0x01;

/// A server's binary message: `0x01`, the subscription's id and the message's time (both
/// little-endian), then the message.
pub(crate) fn message_data(subscription: u32, time_ns: u64, message: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(13 + message.len());
    out.push(MESSAGE_DATA);
    out.extend_from_slice(&subscription.to_le_bytes());
    out.extend_from_slice(&time_ns.to_le_bytes());
    out.extend_from_slice(message);
    out
}

/// A client's binary message: the client channel's id and the message.
pub(crate) fn client_message(frame: &[u8]) -> Result<(u32, &[u8]), String> {
    match frame {
        [MESSAGE_DATA, a, b, c, d, message @ ..] => {
            Ok((u32::from_le_bytes([*a, *b, *c, *d]), message))
        }
        [MESSAGE_DATA, ..] => Err("a client message shorter than its 5-byte header".into()),
        [op, ..] => Err(format!(
            "binary opcode {op:#04x} is not one this server takes"
        )),
        [] => Err("an empty binary message".into()),
    }
}

/// What the server says first.
#[derive(Debug, Serialize)]
#[serde(tag = "op", rename = "serverInfo", rename_all = "camelCase")]
pub(crate) struct ServerInfo<'a> {
    pub(crate) name: &'a str,
    pub(crate) capabilities: &'a [&'a str],
    pub(crate) supported_encodings: &'a [&'a str],
    pub(crate) session_id: String,
}

/// One of the server's channels.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
#[serde(rename_all = "camelCase")]
pub(crate) struct Channel {
    pub(crate) id: u32,
    pub(crate) topic: String,
    pub(crate) encoding: String,
    pub(crate) schema_name: String,
    pub(crate) schema_encoding: String,
    pub(crate) schema: String,
}

#[derive(Debug, Serialize)]
#[serde(tag = "op", rename = "advertise")]
pub(crate) struct Advertise<'a> {
    pub(crate) channels: &'a [Channel],
}

/// A status line for the client's problems panel.
#[derive(Debug, Serialize)]
#[serde(tag = "op", rename = "status")]
pub(crate) struct Status<'a> {
    /// 0 info, 1 warning, 2 error.
    pub(crate) level: u8,
    pub(crate) message: &'a str,
}

/// What a client asks in text.
#[derive(Debug, Deserialize, PartialEq)]
#[serde(tag = "op", rename_all = "camelCase")]
pub(crate) enum ClientOp {
    Subscribe {
        subscriptions: Vec<Subscription>,
    },
    #[serde(rename_all = "camelCase")]
    Unsubscribe {
        subscription_ids: Vec<u32>,
    },
    Advertise {
        channels: Vec<ClientChannel>,
    },
    #[serde(rename_all = "camelCase")]
    Unadvertise {
        channel_ids: Vec<u32>,
    },
}

#[derive(Debug, Deserialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub(crate) struct Subscription {
    pub(crate) id: u32,
    pub(crate) channel_id: u32,
}

/// A channel a client publishes on (Foxglove's Teleop panel advertises one).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub(crate) struct ClientChannel {
    pub(crate) id: u32,
    pub(crate) topic: String,
    pub(crate) encoding: String,
    #[serde(default)]
    pub(crate) schema_name: String,
}

/// A client's text message, or why it is not one we take. Operations we do not offer
/// (parameters, services, assets) are named as such.
pub(crate) fn client_op(text: &str) -> Result<ClientOp, String> {
    #[derive(Deserialize)]
    struct Op<'a> {
        op: &'a str,
    }
    let op = serde_json::from_str::<Op>(text)
        .map_err(|e| format!("not a Foxglove protocol message: {e}"))?
        .op;
    if !["subscribe", "unsubscribe", "advertise", "unadvertise"].contains(&op) {
        return Err(format!("`{op}` is not offered by this server"));
    }
    serde_json::from_str(text).map_err(|e| format!("a malformed `{op}`: {e}"))
}

/// A velocity from a client's channel: a `geometry_msgs/Twist` in JSON, as Foxglove's Teleop
/// panel publishes it (`linear.x` forward in m/s, `angular.z` left in rad/s), or our own
/// `{"linear": .., "angular": ..}`.
pub(crate) fn velocity(message: &[u8]) -> Result<(f64, f64), String> {
    #[derive(Deserialize)]
    struct Axes {
        #[serde(default)]
        x: f64,
        #[serde(default)]
        z: f64,
    }
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Part {
        Axes(Axes),
        Number(f64),
    }
    #[derive(Deserialize)]
    struct Twist {
        linear: Part,
        angular: Part,
    }
    let twist: Twist = serde_json::from_slice(message)
        .map_err(|e| format!("not a Twist (`linear` and `angular`): {e}"))?;
    let linear = match twist.linear {
        Part::Axes(a) => a.x,
        Part::Number(n) => n,
    };
    let angular = match twist.angular {
        Part::Axes(a) => a.z,
        Part::Number(n) => n,
    };
    if !(linear.is_finite() && angular.is_finite()) {
        return Err("speeds must be finite numbers".into());
    }
    Ok((linear, angular))
}

/// The `Origin`s a browser-based Foxglove may connect from beside the ones asked for: the
/// Foxglove web app, and the desktop app's pages. A request without an `Origin` is not from a
/// page and is taken too.
pub(crate) const FOXGLOVE_ORIGINS: &[&str] = &["https://app.foxglove.dev", "file://"];

/// Whether a request with this `Origin` may connect: none, Foxglove's, or one of `extra`.
pub(crate) fn origin_allowed(origin: Option<&str>, extra: &[String]) -> bool {
    let Some(origin) = origin else {
        return true;
    };
    let origin = origin.trim_end_matches('/');
    FOXGLOVE_ORIGINS
        .iter()
        .map(|o| o.trim_end_matches('/'))
        .chain(extra.iter().map(|o| o.trim_end_matches('/')))
        .any(|allowed| allowed.eq_ignore_ascii_case(origin))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_newest_subprotocol_the_client_offers_is_chosen() {
        assert_eq!(
            choose_subprotocol(Some("foxglove.websocket.v1, foxglove.sdk.v1")),
            Some("foxglove.sdk.v1")
        );
        assert_eq!(
            choose_subprotocol(Some("foxglove.websocket.v1")),
            Some("foxglove.websocket.v1")
        );
        assert_eq!(choose_subprotocol(Some("foxglove.sdk.v1.1x")), None);
        assert_eq!(choose_subprotocol(None), None);
    }

    #[test]
    fn binary_frames_are_opcode_id_time_and_message() {
        let frame = message_data(7, 0x0102_0304_0506_0708, b"{}");
        assert_eq!(
            frame,
            [1, 7, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, b'{', b'}'].to_vec()
        );
        assert_eq!(client_message(&[1, 2, 0, 0, 0, b'x']), Ok((2, &b"x"[..])));
        assert!(client_message(&[1, 2]).unwrap_err().contains("shorter"));
        assert!(client_message(&[2, 0, 0, 0, 0])
            .unwrap_err()
            .contains("0x02"));
        assert!(client_message(&[]).is_err());
    }

    #[test]
    fn client_ops_parse_and_unknown_ones_are_named() {
        assert_eq!(
            client_op(r#"{"op":"subscribe","subscriptions":[{"id":0,"channelId":3}]}"#),
            Ok(ClientOp::Subscribe {
                subscriptions: vec![Subscription {
                    id: 0,
                    channel_id: 3
                }]
            })
        );
        assert_eq!(
            client_op(r#"{"op":"unsubscribe","subscriptionIds":[0]}"#),
            Ok(ClientOp::Unsubscribe {
                subscription_ids: vec![0]
            })
        );
        let advertise = r#"{"op":"advertise","channels":[{"id":1,"topic":"/cmd_vel","encoding":"json","schemaName":"geometry_msgs/Twist"}]}"#;
        assert!(matches!(
            client_op(advertise),
            Ok(ClientOp::Advertise { channels }) if channels[0].topic == "/cmd_vel"
        ));
        assert!(client_op(r#"{"op":"getParameters","parameterNames":[]}"#)
            .unwrap_err()
            .contains("`getParameters` is not offered"));
        assert!(client_op(r#"{"op":"subscribe"}"#)
            .unwrap_err()
            .contains("malformed `subscribe`"));
        assert!(client_op("[]").is_err());
    }

    #[test]
    fn a_twist_gives_forward_and_turn() {
        let panel = br#"{"linear":{"x":0.5,"y":0,"z":0},"angular":{"x":0,"y":0,"z":-1}}"#;
        assert_eq!(velocity(panel), Ok((0.5, -1.0)));
        assert_eq!(velocity(br#"{"linear":0.2,"angular":0.1}"#), Ok((0.2, 0.1)));
        assert!(velocity(br#"{"linear":{"x":1}}"#).is_err());
        assert!(velocity(b"not json").is_err());
    }

    #[test]
    fn only_foxglove_and_asked_origins_connect() {
        assert!(origin_allowed(None, &[]));
        assert!(origin_allowed(Some("https://app.foxglove.dev"), &[]));
        assert!(origin_allowed(Some("https://APP.foxglove.dev/"), &[]));
        assert!(!origin_allowed(Some("https://evil.example"), &[]));
        assert!(!origin_allowed(Some("null"), &[]));
        assert!(!origin_allowed(
            Some("https://app.foxglove.dev.evil.example"),
            &[]
        ));
        let extra = vec!["http://studio.local:8080".to_string()];
        assert!(origin_allowed(Some("http://studio.local:8080"), &extra));
    }
}
