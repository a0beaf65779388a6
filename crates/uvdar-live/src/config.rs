// SPDX-License-Identifier: MIT OR Apache-2.0
//! The `[live]` settings and their ranges.

use std::net::SocketAddr;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::LiveConfigError;

/// Port of the live view unless configured otherwise (Foxglove's usual WebSocket port).
pub const DEFAULT_PORT: u16 = 8765;

/// Settings of the live Foxglove WebSocket server.
///
/// In TOML (the daemon's `[live]` section) every key is optional and unknown keys are errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LiveConfig {
    /// Serve the live view at all.
    pub enabled: bool,
    /// Address and port to listen on (`0.0.0.0:8765`: every interface of the board).
    pub bind: SocketAddr,
    /// Clients served at once, 1..=16; one more is refused with HTTP 503.
    pub max_clients: usize,
    /// Camera images per second sent on `/camera/image`, 0..=60 (0: no images).
    pub image_hz: f64,
    /// A client that has not taken a pending message for this long is disconnected,
    /// 500..=60000 ms.
    pub client_timeout_ms: u64,
    /// Bytes waiting for one client before its messages are dropped, in KiB, 512..=65536 (at
    /// least one camera image must fit).
    pub queue_kib: usize,
}

impl Default for LiveConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            bind: SocketAddr::from(([0, 0, 0, 0], DEFAULT_PORT)),
            max_clients: 4,
            image_hz: 10.0,
            client_timeout_ms: 5000,
            queue_kib: 2048,
        }
    }
}

impl LiveConfig {
    /// Checks every range.
    pub fn validate(&self) -> Result<(), LiveConfigError> {
        let bad = |key: &'static str, value: String, allowed: &'static str| {
            Err(LiveConfigError {
                key,
                value,
                allowed,
            })
        };
        if !(1..=16).contains(&self.max_clients) {
            return bad("live.max_clients", self.max_clients.to_string(), "1..=16");
        }
        if !(self.image_hz.is_finite() && (0.0..=60.0).contains(&self.image_hz)) {
            return bad("live.image_hz", self.image_hz.to_string(), "0..=60");
        }
        if !(500..=60_000).contains(&self.client_timeout_ms) {
            return bad(
                "live.client_timeout_ms",
                self.client_timeout_ms.to_string(),
                "500..=60000",
            );
        }
        if !(512..=65_536).contains(&self.queue_kib) {
            return bad("live.queue_kib", self.queue_kib.to_string(), "512..=65536");
        }
        Ok(())
    }

    /// [`LiveConfig::client_timeout_ms`] as a duration.
    pub fn client_timeout(&self) -> Duration {
        Duration::from_millis(self.client_timeout_ms)
    }

    /// [`LiveConfig::queue_kib`] in bytes.
    pub fn queue_bytes(&self) -> usize {
        self.queue_kib * 1024
    }

    /// Shortest log-time interval between two images (`None` when images are off).
    pub fn image_period(&self) -> Option<Duration> {
        (self.image_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / self.image_hz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_off() {
        let c = LiveConfig::default();
        c.validate().expect("valid");
        assert!(!c.enabled);
        assert_eq!(c.bind.port(), 8765);
        assert_eq!((c.max_clients, c.image_hz), (4, 10.0));
    }

    #[test]
    fn out_of_range_values_are_named() {
        let cases = [
            LiveConfig {
                max_clients: 0,
                ..LiveConfig::default()
            },
            LiveConfig {
                image_hz: f64::NAN,
                ..LiveConfig::default()
            },
            LiveConfig {
                image_hz: 61.0,
                ..LiveConfig::default()
            },
            LiveConfig {
                client_timeout_ms: 100,
                ..LiveConfig::default()
            },
            LiveConfig {
                queue_kib: 256,
                ..LiveConfig::default()
            },
        ];
        let fields: Vec<&str> = cases
            .iter()
            .map(|c| c.validate().expect_err("out of range").key)
            .collect();
        assert_eq!(
            fields,
            [
                "live.max_clients",
                "live.image_hz",
                "live.image_hz",
                "live.client_timeout_ms",
                "live.queue_kib"
            ]
        );
    }

    #[test]
    fn toml_keys_are_checked() {
        let c: LiveConfig =
            serde_json::from_str(r#"{"enabled":true,"bind":"127.0.0.1:9000"}"#).expect("parses");
        assert!(c.enabled);
        assert_eq!(c.bind.to_string(), "127.0.0.1:9000");
        assert_eq!(c.max_clients, 4);
        assert!(serde_json::from_str::<LiveConfig>(r#"{"max_client":3}"#).is_err());
    }

    #[test]
    fn image_period_follows_the_rate() {
        assert_eq!(
            LiveConfig::default().image_period(),
            Some(Duration::from_millis(100))
        );
        let off = LiveConfig {
            image_hz: 0.0,
            ..LiveConfig::default()
        };
        assert_eq!(off.image_period(), None);
    }
}
