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
                interval_ms = u64::try_from(w.as_millis()).unwrap_or(u64::MAX),
                "systemd watchdog enabled"
            );
        }
        Self::with_watchdog(watchdog)
    }

    /// A notifier with a given watchdog interval (tests; production reads the environment).
    pub fn with_watchdog(watchdog: Option<Duration>) -> Self {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watchdog_is_fed_only_while_healthy_and_at_half_the_interval() {
        let t0 = Instant::now();
        let mut n = Notifier::with_watchdog(Some(Duration::from_secs(2)));
        n.tick(t0, false);
        assert_eq!(n.pings(), 0, "no ping while degraded");
        n.tick(t0, true);
        assert_eq!(n.pings(), 1);
        n.tick(t0 + Duration::from_millis(500), true);
        assert_eq!(n.pings(), 1, "not due before half the interval");
        assert_eq!(n.next_tick(t0), Some(t0 + Duration::from_secs(1)));
        n.tick(t0 + Duration::from_secs(1), true);
        assert_eq!(n.pings(), 2);
        n.tick(t0 + Duration::from_secs(5), false);
        assert_eq!(n.pings(), 2, "a stalled pipeline is not pinged");
    }

    #[test]
    fn without_a_watchdog_nothing_is_sent() {
        let mut n = Notifier::with_watchdog(None);
        n.tick(Instant::now(), true);
        assert_eq!((n.pings(), n.next_tick(Instant::now())), (0, None));
        n.ready();
        assert!(n.is_ready());
    }
}
