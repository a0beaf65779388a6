// SPDX-License-Identifier: MIT OR Apache-2.0
//! The CLI side of the control socket: a blocking request/reply client.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::Value;

use super::protocol::{encode_request, ControlError, ReplyLine};

/// Errors of talking to the daemon.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// Nobody listens on the socket (or it cannot be opened).
    #[error("cannot reach the daemon on {path}")]
    Connect {
        /// The socket path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The connection broke or timed out mid-request.
    #[error("control connection to {path} failed")]
    Io {
        /// The socket path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The daemon closed the connection without replying.
    #[error("the daemon closed the connection without a reply")]
    NoReply,
    /// The reply is not valid protocol.
    #[error("malformed reply from the daemon: {message}")]
    BadReply {
        /// What is wrong.
        message: String,
    },
    /// The daemon answered with an error.
    #[error("{0}")]
    Daemon(ControlError),
}

/// A connection to the daemon.
#[derive(Debug)]
pub struct Client {
    path: PathBuf,
    reader: BufReader<UnixStream>,
    next_id: u64,
}

impl Client {
    /// Connect to `path`; replies must arrive within `timeout`.
    pub fn connect(path: &Path, timeout: Duration) -> Result<Self, ClientError> {
        let stream = UnixStream::connect(path).map_err(|source| ClientError::Connect {
            path: path.to_owned(),
            source,
        })?;
        let io = |source| ClientError::Io {
            path: path.to_owned(),
            source,
        };
        stream.set_read_timeout(Some(timeout)).map_err(io)?;
        stream.set_write_timeout(Some(timeout)).map_err(io)?;
        Ok(Self {
            path: path.to_owned(),
            reader: BufReader::new(stream),
            next_id: 1,
        })
    }

    /// Change the reply timeout (for commands that take long, such as `grab`).
    pub fn set_timeout(&mut self, timeout: Duration) -> Result<(), ClientError> {
        self.reader
            .get_ref()
            .set_read_timeout(Some(timeout))
            .map_err(|source| ClientError::Io {
                path: self.path.clone(),
                source,
            })
    }

    /// Send one request and wait for its reply.
    pub fn call(&mut self, cmd: &str, args: Value) -> Result<Value, ClientError> {
        let id = self.next_id;
        self.next_id += 1;
        let line = encode_request(Some(id), cmd, args);
        let path = self.path.clone();
        let io = |source| ClientError::Io {
            path: path.clone(),
            source,
        };
        if let Err(e) = self.reader.get_mut().write_all(&line) {
            // A daemon that refuses the connection answers and closes before reading: its
            // reply is still readable after our write failed, and it is the better error.
            if matches!(
                e.kind(),
                std::io::ErrorKind::BrokenPipe | std::io::ErrorKind::ConnectionReset
            ) {
                let mut reply = String::new();
                if self.reader.read_line(&mut reply).is_ok_and(|n| n > 0) {
                    if let Ok(r) = serde_json::from_str::<ReplyLine>(&reply) {
                        return r.into_outcome().map_err(ClientError::Daemon);
                    }
                }
            }
            return Err(io(e));
        }
        loop {
            let mut reply = String::new();
            let n = self.reader.read_line(&mut reply).map_err(io)?;
            if n == 0 {
                return Err(ClientError::NoReply);
            }
            let reply: ReplyLine =
                serde_json::from_str(&reply).map_err(|e| ClientError::BadReply {
                    message: crate::error::chain(&e),
                })?;
            // Replies without our id are unsolicited errors (e.g. a timeout notice); a reply
            // with another id cannot happen with one request in flight, so skip it defensively.
            match reply.id {
                Some(got) if got != id => continue,
                _ => return reply.into_outcome().map_err(ClientError::Daemon),
            }
        }
    }
}
