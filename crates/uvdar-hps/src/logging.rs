// SPDX-License-Identifier: MIT OR Apache-2.0
//! Logging with tracing: the journal when running under systemd, stderr otherwise.
//!
//! `RUST_LOG` selects the level (default `info`).

use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::EnvFilter;

/// Install the global subscriber once (later calls do nothing), level `info` by default.
pub fn init() {
    init_with("info");
}

/// Like [`init`] with another default level (`RUST_LOG` still wins).
pub fn init_with(default_level: &str) {
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default_level));
    // systemd sets INVOCATION_ID for every service; only then is the journal "present" for us.
    let under_systemd = std::env::var_os("INVOCATION_ID").is_some();
    if under_systemd {
        if let Ok(journal) = tracing_journald::layer() {
            let _ = tracing_subscriber::registry()
                .with(filter)
                .with(journal)
                .try_init();
            return;
        }
    }
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_target(false);
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(fmt)
        .try_init();
}
