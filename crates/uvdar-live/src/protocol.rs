// SPDX-License-Identifier: MIT OR Apache-2.0
//! The Foxglove WebSocket protocol v1, server side, read-only: written from the protocol's
//! specification (`docs/spec.md` of foxglove/ws-protocol).
//!
//! The server sends `serverInfo` and `advertise` (JSON text) on connection, `status` (JSON) for
//! client errors, and Message Data (binary: opcode 0x01, subscription id u32 LE, timestamp u64
//! LE ns, payload). Clients may send `subscribe` and `unsubscribe`; every other operation
//! (publishing, parameters, services, assets, connection graph) is refused with a status message
//! because the server announces none of those capabilities.

use base64::Engine as _;
use serde::{Deserialize, Serialize};
use uvdar_record::ChannelDef;

/// The subprotocol of the original specification (Lichtblick, older Foxglove,
/// `@foxglove/ws-protocol`).
pub const SUBPROTOCOL_V1: &str = "foxglove.websocket.v1";
/// The name current Foxglove SDK clients and servers negotiate (same v1 wire format).
pub const SUBPROTOCOL_SDK: &str = "foxglove.sdk.v1";
/// Both names, either accepted.
pub const SUBPROTOCOLS: [&str; 2] = [SUBPROTOCOL_V1, SUBPROTOCOL_SDK];

/// Binary opcode of Message Data (server to client).
pub const OP_MESSAGE_DATA: u8 = 0x01;
/// Bytes in front of a Message Data payload.
pub const MESSAGE_DATA_HEADER: usize = 1 + 4 + 8;
/// Subscriptions in one `subscribe` request at most.
pub const MAX_SUBSCRIPTIONS_PER_REQUEST: usize = 64;

/// Picks the subprotocol from a `Sec-WebSocket-Protocol` header value list: the first name the
/// client offers that we speak (clients list their preferred name first).
pub fn choose_subprotocol<'a>(offered: impl IntoIterator<Item = &'a str>) -> Option<&'static str> {
    offered
        .into_iter()
        .flat_map(|v| v.split(','))
        .map(str::trim)
        .find_map(|name| SUBPROTOCOLS.into_iter().find(|&p| p == name))
}

/// Status level of a `status` message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// 0.
    Info = 0,
    /// 1.
    Warning = 1,
    /// 2.
    Error = 2,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct ServerInfo<'a> {
    op: &'static str,
    name: &'a str,
    capabilities: [&'static str; 0],
    metadata: std::collections::BTreeMap<&'static str, &'a str>,
    session_id: &'a str,
}

/// The `serverInfo` message: no capabilities (read-only).
pub fn server_info(name: &str, session_id: &str, subprotocol: &str) -> String {
    let mut metadata = std::collections::BTreeMap::new();
    metadata.insert("subprotocol", subprotocol);
    let msg = ServerInfo {
        op: "serverInfo",
        name,
        capabilities: [],
        metadata,
        session_id,
    };
    // Serialising plain strings and maps cannot fail.
    serde_json::to_string(&msg).unwrap_or_default()
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct AdvertisedChannel<'a> {
    id: u32,
    topic: &'a str,
    encoding: &'a str,
    schema_name: &'a str,
    schema: String,
    schema_encoding: &'a str,
}

#[derive(Serialize)]
struct Advertise<'a> {
    op: &'static str,
    channels: Vec<AdvertisedChannel<'a>>,
}

/// The channels with their ids: 1, 2, … in order (the one place that numbers them).
pub fn numbered(channels: &[ChannelDef]) -> impl Iterator<Item = (&ChannelDef, u32)> {
    channels.iter().zip(1u32..)
}

/// The `advertise` message for `channels`, numbered by [`numbered`]. Protobuf schemas are the
/// binary FileDescriptorSet in base64, as the specification asks.
pub fn advertise(channels: &[ChannelDef]) -> String {
    let msg = Advertise {
        op: "advertise",
        channels: numbered(channels)
            .map(|(c, id)| AdvertisedChannel {
                id,
                topic: c.name,
                encoding: c.encoding,
                schema_name: c.schema_name,
                schema: base64::engine::general_purpose::STANDARD.encode(&c.schema_data),
                schema_encoding: c.schema_encoding,
            })
            .collect(),
    };
    serde_json::to_string(&msg).unwrap_or_default()
}

/// A `status` message.
pub fn status(level: Level, message: &str) -> String {
    serde_json::json!({"op": "status", "level": level as u8, "message": message}).to_string()
}

/// The Message Data frame: header then payload.
pub fn message_data(subscription: u32, timestamp_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(MESSAGE_DATA_HEADER + payload.len());
    out.push(OP_MESSAGE_DATA);
    out.extend_from_slice(&subscription.to_le_bytes());
    out.extend_from_slice(&timestamp_ns.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// One requested subscription.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Subscription {
    /// Chosen by the client.
    pub id: u32,
    /// From `advertise`.
    pub channel_id: u32,
}

/// A client request the server acts on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClientOp {
    /// `subscribe`.
    Subscribe(Vec<Subscription>),
    /// `unsubscribe`.
    Unsubscribe(Vec<u32>),
}

/// Why a client's text message was not acted on (sent back as an error status).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    /// Not a JSON object with a string `op`.
    #[error("not a JSON object with an \"op\" field")]
    NotAnOp,
    /// An operation this read-only server does not offer.
    #[error("operation \"{0}\" is not supported: this server is read-only (no capabilities)")]
    Unsupported(String),
    /// A known operation with missing or mistyped fields.
    #[error("malformed \"{0}\" request")]
    Malformed(&'static str),
    /// Too many subscriptions in one request.
    #[error("more than {MAX_SUBSCRIPTIONS_PER_REQUEST} subscriptions in one request")]
    TooMany,
}

#[derive(Deserialize)]
struct OpOnly {
    op: String,
}

#[derive(Deserialize)]
struct SubscribeMsg {
    subscriptions: Vec<Subscription>,
}

#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct UnsubscribeMsg {
    subscription_ids: Vec<u32>,
}

/// Parses a client text message.
pub fn parse_client_text(text: &str) -> Result<ClientOp, RequestError> {
    let op: OpOnly = serde_json::from_str(text).map_err(|_| RequestError::NotAnOp)?;
    match op.op.as_str() {
        "subscribe" => {
            let m: SubscribeMsg =
                serde_json::from_str(text).map_err(|_| RequestError::Malformed("subscribe"))?;
            if m.subscriptions.len() > MAX_SUBSCRIPTIONS_PER_REQUEST {
                return Err(RequestError::TooMany);
            }
            Ok(ClientOp::Subscribe(m.subscriptions))
        }
        "unsubscribe" => {
            let m: UnsubscribeMsg =
                serde_json::from_str(text).map_err(|_| RequestError::Malformed("unsubscribe"))?;
            if m.subscription_ids.len() > MAX_SUBSCRIPTIONS_PER_REQUEST {
                return Err(RequestError::TooMany);
            }
            Ok(ClientOp::Unsubscribe(m.subscription_ids))
        }
        other => {
            let mut name: String = other.chars().take(64).collect();
            if name.len() < other.len() {
                name.push('…');
            }
            Err(RequestError::Unsupported(name))
        }
    }
}

#[cfg(test)]
mod tests {
    use uvdar_record::{channel_defs, writer::Topic};

    use super::*;

    #[test]
    fn either_name_is_accepted_in_the_clients_order() {
        assert_eq!(
            choose_subprotocol(["foxglove.sdk.v1"]),
            Some(SUBPROTOCOL_SDK)
        );
        assert_eq!(
            choose_subprotocol(["foxglove.websocket.v1"]),
            Some(SUBPROTOCOL_V1)
        );
        assert_eq!(
            choose_subprotocol(["x, foxglove.sdk.v1 ,foxglove.websocket.v1"]),
            Some(SUBPROTOCOL_SDK)
        );
        assert_eq!(
            choose_subprotocol(["x", "foxglove.websocket.v1"]),
            Some(SUBPROTOCOL_V1)
        );
        assert_eq!(choose_subprotocol(["foxglove.websocket.v2", ""]), None);
        assert_eq!(choose_subprotocol([]), None);
    }

    #[test]
    fn advertise_carries_base64_descriptor_sets() {
        let defs = channel_defs(&[Topic::Image, Topic::Blinkers]);
        let v: serde_json::Value = serde_json::from_str(&advertise(&defs)).expect("json");
        assert_eq!(v["op"], "advertise");
        let ch = &v["channels"][1];
        assert_eq!(
            (&ch["id"], &ch["topic"], &ch["schemaName"]),
            (
                &serde_json::json!(2),
                &serde_json::json!("/uvdar/blinkers"),
                &serde_json::json!("uvdar.Blinkers")
            )
        );
        assert_eq!(
            (&ch["encoding"], &ch["schemaEncoding"]),
            (&"protobuf".into(), &"protobuf".into())
        );
        let schema = base64::engine::general_purpose::STANDARD
            .decode(ch["schema"].as_str().expect("string"))
            .expect("base64");
        assert_eq!(schema, defs[1].schema_data);
    }

    #[test]
    fn server_info_announces_nothing() {
        let v: serde_json::Value =
            serde_json::from_str(&server_info("n", "s", SUBPROTOCOL_SDK)).expect("json");
        assert_eq!(v["op"], "serverInfo");
        assert_eq!(v["capabilities"], serde_json::json!([]));
        assert_eq!(v["sessionId"], "s");
    }

    #[test]
    fn message_data_layout_is_little_endian() {
        let m = message_data(0x0403_0201, 0x0c0b_0a09_0807_0605, b"xy");
        assert_eq!(m, [1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, b'x', b'y']);
    }

    #[test]
    fn requests_parse_and_garbage_is_named() {
        assert_eq!(
            parse_client_text(r#"{"op":"subscribe","subscriptions":[{"id":7,"channelId":2}]}"#),
            Ok(ClientOp::Subscribe(vec![Subscription {
                id: 7,
                channel_id: 2
            }]))
        );
        assert_eq!(
            parse_client_text(r#"{"op":"unsubscribe","subscriptionIds":[7]}"#),
            Ok(ClientOp::Unsubscribe(vec![7]))
        );
        assert_eq!(parse_client_text("{"), Err(RequestError::NotAnOp));
        assert_eq!(parse_client_text("[1]"), Err(RequestError::NotAnOp));
        assert_eq!(
            parse_client_text(r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":2}]}"#),
            Err(RequestError::Malformed("subscribe"))
        );
        assert_eq!(
            parse_client_text(r#"{"op":"setParameters","parameters":[]}"#),
            Err(RequestError::Unsupported("setParameters".into()))
        );
        let many: Vec<String> = (0..65)
            .map(|i| format!(r#"{{"id":{i},"channelId":1}}"#))
            .collect();
        let text = format!(
            r#"{{"op":"subscribe","subscriptions":[{}]}}"#,
            many.join(",")
        );
        assert_eq!(parse_client_text(&text), Err(RequestError::TooMany));
    }
}
