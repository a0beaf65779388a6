// SPDX-License-Identifier: MIT OR Apache-2.0
//! The control protocol: JSON lines over a Unix stream socket (`docs/control-protocol.md`).

pub mod auth;
pub mod client;
pub mod protocol;
pub mod server;

pub use client::{Client, ClientError};
pub use protocol::{ControlError, ErrorCode, PROTOCOL_VERSION};
