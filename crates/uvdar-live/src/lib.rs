// SPDX-License-Identifier: MIT OR Apache-2.0
//! Live view of UVDAR: a read-only Foxglove WebSocket server.
//!
//! Foxglove and Lichtblick open a "Foxglove WebSocket" connection; this server accepts both
//! names of its v1 protocol (`foxglove.websocket.v1`, offered by Lichtblick and the
//! `@foxglove/ws-protocol` client, and `foxglove.sdk.v1`, offered by current Foxglove SDK
//! clients) and serves the recordings' channels with the recordings' schemas
//! ([`uvdar_record::channel_defs`], [`uvdar_record::encode::frame_messages`]), so a layout made
//! for a recording works unchanged live.
//!
//! The pipeline hands each frame to [`LiveServer::offer`], which never blocks. Each client has a
//! bounded queue: a slow client loses its own messages (images first, `/uvdar/status` never),
//! counted per client in [`LiveStatus`], and a client that takes nothing for
//! `client_timeout_ms` is disconnected. WebSocket framing is tungstenite's; the protocol layer
//! ([`protocol`]) is written from the specification. See `docs/live-view.md`.

// The board is 32-bit: every narrowing or sign-changing cast is checked (issue 14); the few
// that remain say why they cannot lose bits. Test code is exempt.
#![cfg_attr(
    not(test),
    warn(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_possible_wrap
    )
)]

pub mod config;
pub mod error;
pub mod protocol;
mod queue;
pub mod server;

pub use config::{LiveConfig, DEFAULT_PORT};
pub use error::{LiveConfigError, LiveError};
pub use server::{ClientStatus, LiveServer, LiveStatus};
