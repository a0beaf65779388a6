// SPDX-License-Identifier: MIT OR Apache-2.0
//! Wire format of the control protocol: one JSON object per line, both ways.
//!
//! Requests are parsed in two steps (envelope, then the command's arguments) so that every
//! malformed request gets a precise error reply instead of a generic serde message, and so that
//! unknown fields can be refused per command. The format is documented in
//! `docs/control-protocol.md`; changing it means bumping [`PROTOCOL_VERSION`].

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Version of the protocol spoken by this build (the `v` field of every message).
pub const PROTOCOL_VERSION: u32 = 1;

/// Machine-readable error codes of an error reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The line is not a JSON object of the envelope's shape.
    BadRequest,
    /// The line exceeds the daemon's request size limit.
    TooLarge,
    /// The `v` field names a version this daemon does not speak.
    UnsupportedVersion,
    /// The `cmd` is not known.
    UnknownCommand,
    /// The arguments are malformed or a value is refused (nothing was changed).
    InvalidArgument,
    /// The command cannot run in the daemon's current state (e.g. no recorder, already grabbing).
    Unavailable,
    /// The command ran and failed.
    Failed,
}

/// A failed request: code and a one-line message.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("{message}")]
pub struct ControlError {
    /// What kind of failure.
    pub code: ErrorCode,
    /// Human-readable, lower case, no trailing period.
    pub message: String,
}

impl ControlError {
    /// An error with `code` and `message`.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
    /// [`ErrorCode::InvalidArgument`].
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::InvalidArgument, message)
    }
    /// [`ErrorCode::Unavailable`].
    pub fn unavailable(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::Unavailable, message)
    }
    /// [`ErrorCode::Failed`].
    pub fn failed(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::Failed, message)
    }
}

/// The envelope of a request line.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RequestLine {
    /// Protocol version.
    pub v: u32,
    /// Echoed in the reply, for clients that pipeline requests.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
    /// The command name.
    pub cmd: String,
    /// The command's arguments (an object; absent means none).
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub args: Value,
}

/// The envelope of a reply line.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplyLine {
    /// Protocol version.
    pub v: u32,
    /// The request's id, if it had one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
    /// Whether the command succeeded.
    pub ok: bool,
    /// The command's result (present when `ok`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result: Option<Value>,
    /// The error (present when not `ok`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<ControlError>,
}

impl ReplyLine {
    /// Encode a reply as one line (with the trailing newline).
    pub fn encode(id: Option<u64>, outcome: Result<Value, ControlError>) -> Vec<u8> {
        let reply = match outcome {
            Ok(result) => Self {
                v: PROTOCOL_VERSION,
                id,
                ok: true,
                result: Some(result),
                error: None,
            },
            Err(e) => Self {
                v: PROTOCOL_VERSION,
                id,
                ok: false,
                result: None,
                error: Some(e),
            },
        };
        // Serialising these plain structs cannot fail; fall back to a fixed line if it ever does.
        let mut line = serde_json::to_vec(&reply).unwrap_or_else(|_| {
            br#"{"v":1,"ok":false,"error":{"code":"failed","message":"reply encoding failed"}}"#
                .to_vec()
        });
        line.push(b'\n');
        line
    }

    /// The outcome carried by a decoded reply.
    pub fn into_outcome(self) -> Result<Value, ControlError> {
        match (self.ok, self.result, self.error) {
            (true, r, _) => Ok(r.unwrap_or(Value::Null)),
            (false, _, Some(e)) => Err(e),
            (false, _, None) => Err(ControlError::failed("error reply without an error")),
        }
    }
}

/// Decode a request line (without its newline). On error the id is returned when it was readable,
/// so the error reply can still carry it.
pub fn decode_request(line: &[u8]) -> Result<RequestLine, (Option<u64>, ControlError)> {
    let value: Value = serde_json::from_slice(line).map_err(|e| {
        (
            None,
            ControlError::new(ErrorCode::BadRequest, format!("malformed json: {e}")),
        )
    })?;
    let id = value.get("id").and_then(Value::as_u64);
    let req: RequestLine = serde_json::from_value(value).map_err(|e| {
        (
            id,
            ControlError::new(ErrorCode::BadRequest, format!("malformed request: {e}")),
        )
    })?;
    if req.v != PROTOCOL_VERSION {
        let msg = format!(
            "protocol version {} not supported (this daemon speaks {PROTOCOL_VERSION})",
            req.v
        );
        return Err((
            req.id,
            ControlError::new(ErrorCode::UnsupportedVersion, msg),
        ));
    }
    Ok(req)
}

/// Encode a request line (with its newline).
pub fn encode_request(id: Option<u64>, cmd: &str, args: Value) -> Vec<u8> {
    let req = RequestLine {
        v: PROTOCOL_VERSION,
        id,
        cmd: cmd.to_owned(),
        args,
    };
    let mut line = serde_json::to_vec(&req).unwrap_or_default();
    line.push(b'\n');
    line
}

/// Deserialise a command's arguments into `T` (absent arguments mean `{}`).
pub fn args<T: serde::de::DeserializeOwned>(cmd: &str, args: Value) -> Result<T, ControlError> {
    let args = if args.is_null() {
        Value::Object(Default::default())
    } else {
        args
    };
    serde_json::from_value(args).map_err(|e| ControlError::invalid(format!("{cmd}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_round_trip() {
        let line = encode_request(Some(7), "status", Value::Null);
        assert_eq!(line.last(), Some(&b'\n'));
        let req = decode_request(&line[..line.len() - 1]).unwrap();
        assert_eq!((req.v, req.id, req.cmd.as_str()), (1, Some(7), "status"));
        assert!(req.args.is_null());
    }

    #[test]
    fn malformed_requests_get_bad_request() {
        for bad in [
            &b"{"[..],
            b"[]",
            b"\xff\xfe",
            b"{\"v\":1}",
            b"{\"v\":1,\"cmd\":3}",
            b"null",
        ] {
            let (_, e) = decode_request(bad).unwrap_err();
            assert_eq!(e.code, ErrorCode::BadRequest, "{e}");
        }
        let (id, e) = decode_request(br#"{"v":1,"id":5,"cmd":"x","extra":1}"#).unwrap_err();
        assert_eq!((id, e.code), (Some(5), ErrorCode::BadRequest));
    }

    #[test]
    fn wrong_version_is_refused_with_its_own_code() {
        let (id, e) = decode_request(br#"{"v":2,"id":1,"cmd":"status"}"#).unwrap_err();
        assert_eq!((id, e.code), (Some(1), ErrorCode::UnsupportedVersion));
        assert!(e.message.contains("version 2"), "{e}");
    }

    #[test]
    fn replies_encode_ok_and_error() {
        let ok = ReplyLine::encode(Some(3), Ok(serde_json::json!({"a": 1})));
        let r: ReplyLine = serde_json::from_slice(&ok).unwrap();
        assert_eq!(r.into_outcome().unwrap()["a"], 1);
        let err = ReplyLine::encode(None, Err(ControlError::invalid("nope")));
        let text = String::from_utf8(err).unwrap();
        assert_eq!(
            text,
            "{\"v\":1,\"ok\":false,\"error\":{\"code\":\"invalid_argument\",\"message\":\"nope\"}}\n"
        );
    }

    #[test]
    fn args_defaults_and_rejects_unknown_fields() {
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        struct A {
            #[serde(default)]
            n: Option<u32>,
        }
        assert!(args::<A>("x", Value::Null).unwrap().n.is_none());
        assert_eq!(
            args::<A>("x", serde_json::json!({"n": 4})).unwrap().n,
            Some(4)
        );
        let e = args::<A>("x", serde_json::json!({"m": 4})).unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidArgument);
    }
}
