// SPDX-License-Identifier: MIT OR Apache-2.0
//! What the client subcommands share: the control socket option and error mapping.

use std::path::PathBuf;
use std::time::Duration;

use serde_json::Value;

use crate::control::{Client, ClientError, ErrorCode};
use crate::error::CliError;

/// The outputs `run` and `demo` can switch on from the command line.
#[derive(Debug, Clone, clap::Args)]
pub struct OutputArgs {
    /// Publish to the flight computer's ROS 1 master at URI (enables `[ros]`, docs/ros.md).
    #[arg(long, value_name = "URI")]
    pub ros_master: Option<String>,
    /// The UAV's name in the ROS topics (`/<NAME>/uvdar/blinkers_seen`), with --ros-master.
    #[arg(long, value_name = "NAME", default_value = "uav1")]
    pub uav_name: String,
    /// Serve the live view (Foxglove WebSocket) on ADDR, e.g. 127.0.0.1:8765 (enables `[live]`
    /// with this bind address).
    #[arg(long, value_name = "ADDR")]
    pub live: Option<std::net::SocketAddr>,
}

impl OutputArgs {
    /// Switch the outputs on in `config` (a bad `--ros-master` is a usage error).
    pub fn apply(&self, config: &mut crate::config::Config) -> Result<(), CliError> {
        if let Some(uri) = &self.ros_master {
            config
                .ros
                .enable(uri, &self.uav_name)
                .map_err(|e| CliError::usage(crate::error::chain(&e)))?;
        }
        if let Some(addr) = self.live {
            config.live.enabled = true;
            config.live.bind = addr;
        }
        Ok(())
    }
}

/// Default control socket path.
pub const DEFAULT_SOCKET: &str = "/run/uvdar/control.sock";

/// The `--control-socket` option.
#[derive(Debug, Clone, clap::Args)]
pub struct ControlArgs {
    /// The daemon's control socket.
    #[arg(long, value_name = "PATH", default_value = DEFAULT_SOCKET)]
    pub control_socket: PathBuf,
}

impl ControlArgs {
    /// Connect with a reply timeout.
    pub fn connect(&self, timeout: Duration) -> Result<Client, CliError> {
        Client::connect(&self.control_socket, timeout).map_err(map_error)
    }

    /// One request, one reply.
    pub fn call(&self, cmd: &str, args: Value, timeout: Duration) -> Result<Value, CliError> {
        self.connect(timeout)?.call(cmd, args).map_err(map_error)
    }
}

/// Map a client error to the documented exit codes.
pub fn map_error(e: ClientError) -> CliError {
    match &e {
        ClientError::Connect { .. } | ClientError::NoReply => {
            CliError::unavailable(crate::error::chain(&e))
        }
        ClientError::Io { .. } => CliError::unavailable(crate::error::chain(&e)),
        ClientError::BadReply { .. } => CliError::failure(crate::error::chain(&e)),
        ClientError::Daemon(d) => match d.code {
            ErrorCode::InvalidArgument | ErrorCode::UnknownCommand => {
                CliError::usage(crate::error::chain(&e))
            }
            ErrorCode::BadRequest | ErrorCode::TooLarge | ErrorCode::UnsupportedVersion => {
                CliError::failure(crate::error::chain(&e))
            }
            ErrorCode::Unavailable | ErrorCode::Failed | ErrorCode::PermissionDenied => {
                CliError::failure(crate::error::chain(&e))
            }
            ErrorCode::BadData => CliError::bad_data(crate::error::chain(&e)),
        },
    }
}

/// Print a JSON value on one line.
pub fn print_json(v: &Value) -> Result<(), CliError> {
    write_out(&format!(
        "{}\n",
        serde_json::to_string(v).unwrap_or_default()
    ))
}

/// Write to stdout without panicking when the reader went away (`status --watch | head`):
/// a closed pipe ends the command quietly with [`CLOSED`].
pub fn write_out(text: &str) -> Result<(), CliError> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(CliError::failure(CLOSED)),
        Err(e) => Err(CliError::failure(format!(
            "cannot write to stdout: {e}",
            e = crate::error::chain(&e)
        ))),
    }
}

/// Message of the error [`write_out`] returns when stdout is closed.
pub const CLOSED: &str = "stdout closed";

/// The usual reply timeout.
pub const TIMEOUT: Duration = Duration::from_secs(5);
