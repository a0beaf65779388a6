// SPDX-License-Identifier: MIT OR Apache-2.0
//! Wire format of the control protocol: one JSON object per line, both ways.
//!
//! Requests are parsed in two steps (envelope, then the command's arguments) so that every
//! malformed request gets a precise error reply instead of a generic serde message, and so that
//! unknown fields can be refused per command. The format is documented in
//! `docs/control-protocol.md`; changing it means bumping [`PROTOCOL_VERSION`].

use std::path::PathBuf;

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
    /// The peer's credentials do not allow this command (see `docs/control-protocol.md`).
    PermissionDenied,
    /// An input file named in the request is damaged or holds no usable data.
    BadData,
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

/// Arguments of a command that takes none (an empty object or absent).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoArgs {}

/// Arguments of `threshold.set` (wide integers so that out-of-range values get our message).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThresholdSetArgs {
    /// New marker threshold.
    #[serde(default)]
    pub marker: Option<i64>,
    /// New diff threshold.
    #[serde(default)]
    pub diff: Option<i64>,
    /// New sun threshold.
    #[serde(default)]
    pub sun: Option<i64>,
}

/// Arguments of `record.start`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordStartArgs {
    /// Directory of the recording (inside the configured recordings directory).
    #[serde(default)]
    pub dir: Option<PathBuf>,
}

/// Arguments of `grab`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrabArgs {
    /// Number of frames.
    #[serde(default)]
    pub frames: Option<u64>,
    /// Or a duration.
    #[serde(default)]
    pub seconds: Option<f64>,
    /// One MCAP file.
    #[serde(default)]
    pub out: Option<PathBuf>,
    /// Or a folder of PNG files.
    #[serde(default)]
    pub png: Option<PathBuf>,
}

/// Arguments of `play`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlayArgs {
    /// A PNG folder or an MCAP recording.
    pub path: PathBuf,
    /// Start over at the end.
    #[serde(default, rename = "loop")]
    pub looped: bool,
    /// Submission rate limit.
    #[serde(default)]
    pub fps: Option<f64>,
}

/// Arguments of `camera.exposure`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExposureArgs {
    /// Exposure in rows.
    #[serde(default)]
    pub rows: Option<i64>,
}

/// Arguments of `camera.aec`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AecArgs {
    /// Automatic exposure on or off.
    #[serde(default)]
    pub on: Option<bool>,
}

/// Arguments of `camera.flip`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlipArgs {
    /// `none`, `rows`, `columns` or `both`.
    #[serde(default)]
    pub mode: Option<String>,
}

/// A control command with its arguments, parsed at the socket (`docs/control-protocol.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cmd", content = "args", deny_unknown_fields)]
pub enum Command {
    /// Protocol and daemon version.
    #[serde(rename = "hello")]
    Hello(NoArgs),
    /// The status report.
    #[serde(rename = "status")]
    Status(NoArgs),
    /// The FAST thresholds.
    #[serde(rename = "threshold.get")]
    ThresholdGet(NoArgs),
    /// Change FAST thresholds.
    #[serde(rename = "threshold.set")]
    ThresholdSet(ThresholdSetArgs),
    /// Start recording.
    #[serde(rename = "record.start")]
    RecordStart(RecordStartArgs),
    /// Stop recording.
    #[serde(rename = "record.stop")]
    RecordStop(NoArgs),
    /// Save the next frames (answered when they are written).
    #[serde(rename = "grab")]
    Grab(GrabArgs),
    /// Replay recorded frames through the FPGA.
    #[serde(rename = "play")]
    Play(PlayArgs),
    /// Stop replaying.
    #[serde(rename = "play.stop")]
    PlayStop(NoArgs),
    /// Re-read the configuration file (as SIGHUP).
    #[serde(rename = "reload")]
    Reload(NoArgs),
    /// The camera's settings.
    #[serde(rename = "camera.get")]
    CameraGet(NoArgs),
    /// Read or set the exposure.
    #[serde(rename = "camera.exposure")]
    CameraExposure(ExposureArgs),
    /// Read or set automatic exposure.
    #[serde(rename = "camera.aec")]
    CameraAec(AecArgs),
    /// Read or set the image flip.
    #[serde(rename = "camera.flip")]
    CameraFlip(FlipArgs),
}

/// What a command does to the daemon, for authorisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// Reads state only.
    Read,
    /// Changes state, or touches files.
    Change,
}

impl Command {
    /// Every command name, as on the wire.
    pub const NAMES: [&'static str; 14] = [
        "hello",
        "status",
        "threshold.get",
        "threshold.set",
        "record.start",
        "record.stop",
        "grab",
        "play",
        "play.stop",
        "reload",
        "camera.get",
        "camera.exposure",
        "camera.aec",
        "camera.flip",
    ];

    /// Parse `cmd` with its `args` (absent arguments mean `{}`); unknown commands and unknown or
    /// malformed arguments get their own error codes.
    pub fn parse(cmd: &str, args: Value) -> Result<Self, ControlError> {
        if !Self::NAMES.contains(&cmd) {
            return Err(ControlError::new(
                ErrorCode::UnknownCommand,
                format!("unknown command {cmd:?}"),
            ));
        }
        let args = if args.is_null() {
            Value::Object(Default::default())
        } else {
            args
        };
        let mut tagged = serde_json::Map::new();
        tagged.insert("cmd".into(), Value::String(cmd.to_owned()));
        tagged.insert("args".into(), args);
        serde_json::from_value(Value::Object(tagged))
            .map_err(|e| ControlError::invalid(format!("{cmd}: {e}", e = crate::error::chain(&e))))
    }

    /// The command's name on the wire.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Hello(_) => "hello",
            Self::Status(_) => "status",
            Self::ThresholdGet(_) => "threshold.get",
            Self::ThresholdSet(_) => "threshold.set",
            Self::RecordStart(_) => "record.start",
            Self::RecordStop(_) => "record.stop",
            Self::Grab(_) => "grab",
            Self::Play(_) => "play",
            Self::PlayStop(_) => "play.stop",
            Self::Reload(_) => "reload",
            Self::CameraGet(_) => "camera.get",
            Self::CameraExposure(_) => "camera.exposure",
            Self::CameraAec(_) => "camera.aec",
            Self::CameraFlip(_) => "camera.flip",
        }
    }

    /// Whether the command only reads state.
    pub fn class(&self) -> Class {
        match self {
            Self::Hello(_) | Self::Status(_) | Self::ThresholdGet(_) | Self::CameraGet(_) => {
                Class::Read
            }
            _ => Class::Change,
        }
    }
}

/// A decoded request: its id and command.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Echoed in the reply.
    pub id: Option<u64>,
    /// The command.
    pub command: Command,
}

/// Decode a request line (without its newline) down to its typed command. On error the id is
/// returned when it was readable, so the error reply can still carry it.
pub fn decode_request(line: &[u8]) -> Result<Request, (Option<u64>, ControlError)> {
    let req = decode_envelope(line)?;
    let command = Command::parse(&req.cmd, req.args).map_err(|e| (req.id, e))?;
    Ok(Request {
        id: req.id,
        command,
    })
}

/// Decode a request line's envelope (version, id, command name, raw arguments).
pub fn decode_envelope(line: &[u8]) -> Result<RequestLine, (Option<u64>, ControlError)> {
    let value: Value = serde_json::from_slice(line).map_err(|e| {
        (
            None,
            ControlError::new(
                ErrorCode::BadRequest,
                format!("malformed json: {e}", e = crate::error::chain(&e)),
            ),
        )
    })?;
    let id = value.get("id").and_then(Value::as_u64);
    let req: RequestLine = serde_json::from_value(value).map_err(|e| {
        (
            id,
            ControlError::new(
                ErrorCode::BadRequest,
                format!("malformed request: {e}", e = crate::error::chain(&e)),
            ),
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
    serde_json::from_value(args)
        .map_err(|e| ControlError::invalid(format!("{cmd}: {e}", e = crate::error::chain(&e))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_round_trip() {
        let line = encode_request(Some(7), "status", Value::Null);
        assert_eq!(line.last(), Some(&b'\n'));
        let req = decode_envelope(&line[..line.len() - 1]).unwrap();
        assert_eq!((req.v, req.id, req.cmd.as_str()), (1, Some(7), "status"));
        assert!(req.args.is_null());
        let req = decode_request(&line[..line.len() - 1]).unwrap();
        assert_eq!(req.command, Command::Status(NoArgs {}));
    }

    #[test]
    fn commands_parse_into_their_variants_and_refuse_unknown_fields() {
        let c = Command::parse("threshold.set", serde_json::json!({"marker": 90})).unwrap();
        assert_eq!(
            c,
            Command::ThresholdSet(ThresholdSetArgs {
                marker: Some(90),
                diff: None,
                sun: None
            })
        );
        assert_eq!(c.class(), Class::Change);
        let c = Command::parse("play", serde_json::json!({"path": "/x", "loop": true})).unwrap();
        assert!(matches!(c, Command::Play(PlayArgs { looped: true, .. })));
        for name in Command::NAMES {
            // Every name parses (with its arguments absent where that is allowed) and
            // round-trips.
            if let Ok(c) = Command::parse(name, Value::Null) {
                assert_eq!(c.name(), name);
            }
        }
        let e = Command::parse("status", serde_json::json!({"verbose": true})).unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidArgument);
        assert!(
            e.message.contains("verbose"),
            "{e}",
            e = crate::error::chain(&e)
        );
        let e = Command::parse("record.begin", Value::Null).unwrap_err();
        assert_eq!(e.code, ErrorCode::UnknownCommand);
        let e = Command::parse("grab", serde_json::json!(5)).unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidArgument);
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
            let (_, e) = decode_envelope(bad).unwrap_err();
            assert_eq!(
                e.code,
                ErrorCode::BadRequest,
                "{e}",
                e = crate::error::chain(&e)
            );
        }
        let (id, e) = decode_envelope(br#"{"v":1,"id":5,"cmd":"x","extra":1}"#).unwrap_err();
        assert_eq!((id, e.code), (Some(5), ErrorCode::BadRequest));
    }

    #[test]
    fn wrong_version_is_refused_with_its_own_code() {
        let (id, e) = decode_request(br#"{"v":2,"id":1,"cmd":"status"}"#).unwrap_err();
        assert_eq!((id, e.code), (Some(1), ErrorCode::UnsupportedVersion));
        assert!(
            e.message.contains("version 2"),
            "{e}",
            e = crate::error::chain(&e)
        );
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
