// SPDX-License-Identifier: MIT OR Apache-2.0
//! How the driver waits for a DMA event: a small trait the daemon implements over the kernel
//! module's (or the twin's) interrupt records, and a polling implementation.

use std::time::Duration;

use crate::isa::Event;

/// Blocks until a DMA event's interrupt arrives, e.g. from the kernel module's "dmaN" line or
/// the twin's socket. The driver re-checks the registers after every return, so spurious or
/// coalesced wake-ups are harmless.
pub trait EventWaiter {
    /// Wait up to `timeout` for event `event`; `Ok(true)` if it (or anything) fired.
    fn wait_event(&mut self, event: Event, timeout: Duration) -> std::io::Result<bool>;
}

/// The waiter used for bounded polling: sleeps `interval` and reports a possible event.
#[derive(Debug, Clone, Copy)]
pub struct Polling {
    /// Pause between register polls (zero: spin).
    pub interval: Duration,
}

impl EventWaiter for Polling {
    fn wait_event(&mut self, _event: Event, timeout: Duration) -> std::io::Result<bool> {
        let pause = self.interval.min(timeout);
        if pause.is_zero() {
            std::hint::spin_loop();
        } else {
            std::thread::sleep(pause);
        }
        Ok(true)
    }
}
