// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the command-line front end and their process exit codes.

use std::process::ExitCode;

/// Exit codes of every `uvdar-hps` subcommand (also listed in `--help` and the README).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    /// Success.
    Ok = 0,
    /// A runtime failure (I/O, device, internal error).
    Failure = 1,
    /// Usage error: bad arguments or option values (clap uses 2 as well).
    Usage = 2,
    /// Bad input data: a malformed file, configuration or stream.
    BadData = 3,
    /// The daemon could not be reached on its control socket.
    Unavailable = 4,
    /// The command finished but a check it performs failed (e.g. outputs differ, a self-test failed).
    CheckFailed = 5,
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> Self {
        ExitCode::from(e as u8)
    }
}

/// An error that ends a subcommand: a message for stderr and the exit code.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct CliError {
    /// What went wrong, in one line (shown as `uvdar-hps: <message>`).
    pub message: String,
    /// The process exit code.
    pub exit: Exit,
}

impl CliError {
    /// A failure with [`Exit::Failure`].
    pub fn failure(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            exit: Exit::Failure,
        }
    }
    /// Bad input data, [`Exit::BadData`].
    pub fn bad_data(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            exit: Exit::BadData,
        }
    }
    /// A usage error, [`Exit::Usage`].
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            exit: Exit::Usage,
        }
    }
    /// The daemon is unreachable, [`Exit::Unavailable`].
    pub fn unavailable(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            exit: Exit::Unavailable,
        }
    }
    /// A check failed, [`Exit::CheckFailed`].
    pub fn check_failed(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            exit: Exit::CheckFailed,
        }
    }
}

/// Result of a subcommand.
pub type CliResult = Result<(), CliError>;

/// An error and its sources as one line (the one definition is in `error-report`).
pub use error_report::chain;
