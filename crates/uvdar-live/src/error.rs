// SPDX-License-Identifier: MIT OR Apache-2.0
//! Errors of the live server.

use std::net::SocketAddr;

/// A `[live]` value outside its range.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key} = {value}: allowed {allowed}")]
pub struct LiveConfigError {
    /// The dotted key (e.g. `live.max_clients`).
    pub key: &'static str,
    /// The value given.
    pub value: String,
    /// The allowed range.
    pub allowed: &'static str,
}

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// A setting is out of range.
    #[error("invalid live view settings")]
    Config(#[from] LiveConfigError),
    /// No channel to serve.
    #[error("the live view needs at least one channel")]
    NoChannels,
    /// Binding the listening socket failed.
    #[error("cannot listen on {addr}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Socket setup or thread creation failed.
    #[error("cannot start the live view ({what})")]
    Start {
        /// What failed.
        what: &'static str,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}
