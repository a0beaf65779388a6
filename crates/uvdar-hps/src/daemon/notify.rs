// SPDX-License-Identifier: MIT OR Apache-2.0
//! systemd integration: READY=1 once frames flow, STATUS= lines, watchdog pings.
//!
//! The watchdog is fed only while frames are being processed: a daemon whose event loop still
//! spins but whose pipeline has stalled is exactly what systemd should restart. Outside systemd
//! (`NOTIFY_SOCKET` unset) every call is a cheap no-op.

use std::time::{Duration, Instant};

use sd_notify::NotifyState;

/// systemd notification state.
#[derive(Debug)]
pub struct Notifier {
    ready_sent: bool,
    last_status: String,
    watchdog: Option<Duration>,
    last_ping: Option<Instant>,
    pings: u64,
}

impl Default for Notifier {
    fn default() -> Self {
        Self::from_env()
    }
}

impl Notifier {
    /// Read `WATCHDOG_USEC`/`WATCHDOG_PID` from the environment.
    pub fn from_env() -> Self {
        let watchdog = sd_notify::watchdog_enabled();
        if let Some(w) = watchdog {
            tracing::info!(
                interval_ms = w.as_millis() as u64,
                "systemd watchdog enabled"
            );
        }
        Self {
            ready_sent: false,
            last_status: String::new(),
            watchdog,
            last_ping: None,
            pings: 0,
        }
    }

    /// Tell systemd we are ready (once).
    pub fn ready(&mut self) {
        if !self.ready_sent {
            self.ready_sent = true;
            send(&[NotifyState::Ready]);
        }
    }

    /// Whether READY=1 has been sent.
    pub fn is_ready(&self) -> bool {
        self.ready_sent
    }

    /// Publish a status line (only when it changed).
    pub fn status(&mut self, line: &str) {
        if line != self.last_status {
            self.last_status = line.to_owned();
            send(&[NotifyState::Status(line)]);
        }
    }

    /// Tell systemd we are reloading / done reloading.
    pub fn reloading(&self, done: bool) {
        if done {
            send(&[NotifyState::Ready]);
        } else {
            send(&[NotifyState::Reloading]);
        }
    }

    /// Tell systemd we are stopping.
    pub fn stopping(&self) {
        send(&[NotifyState::Stopping]);
    }

    /// Feed the watchdog if it is due and `healthy`; pings at half the interval.
    pub fn tick(&mut self, now: Instant, healthy: bool) {
        let Some(interval) = self.watchdog else {
            return;
        };
        let due = self
            .last_ping
            .is_none_or(|t| now.duration_since(t) >= interval / 2);
        if healthy && due {
            self.last_ping = Some(now);
            self.pings += 1;
            send(&[NotifyState::Watchdog]);
        }
    }

    /// How long until [`Notifier::tick`] may have work.
    pub fn next_tick(&self, now: Instant) -> Option<Instant> {
        let interval = self.watchdog?;
        Some(self.last_ping.map_or(now, |t| t + interval / 2))
    }

    /// Watchdog pings sent.
    pub fn pings(&self) -> u64 {
        self.pings
    }
}

fn send(states: &[NotifyState<'_>]) {
    if let Err(e) = sd_notify::notify(states) {
        tracing::debug!(error = %e, "sd_notify failed");
    }
}
