// SPDX-License-Identifier: MIT OR Apache-2.0
//! End to end, two processes: `uvdar-hps twin --devroot DIR` and `uvdar-hps run --devroot DIR`
//! with a systemd notify socket. While frames flow the daemon pings the watchdog; when the twin
//! process is frozen (SIGSTOP: no more frame interrupts, exactly what a stalled FPGA looks like)
//! the daemon reports `degraded` and sends no WATCHDOG=1; after SIGCONT the pings resume.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use std::os::unix::net::UnixDatagram;
    use std::path::Path;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;

    use crate::common::{binary, twin_process, wait_for_state, Reap};

    fn state(socket: &Path) -> String {
        let o = Command::new(binary())
            .args(["status", "--json", "--control-socket"])
            .arg(socket)
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
        v["state"].as_str().unwrap_or("").to_owned()
    }

    /// Collect notify messages for `span`; returns how many WATCHDOG=1 arrived.
    fn pings_during(sd: &UnixDatagram, span: Duration) -> usize {
        let mut buf = [0u8; 512];
        let end = Instant::now() + span;
        let mut pings = 0;
        while Instant::now() < end {
            if let Ok(n) = sd.recv(&mut buf) {
                pings += String::from_utf8_lossy(&buf[..n])
                    .matches("WATCHDOG=1")
                    .count();
            }
        }
        pings
    }

    #[test]
    fn a_stalled_fpga_stops_the_watchdog_and_degrades_until_frames_return() {
        let dir = tempfile::tempdir().unwrap();
        let devroot = dir.path().join("dev");
        let twin = twin_process(&devroot);
        let notify = dir.path().join("notify.sock");
        let sd = UnixDatagram::bind(&notify).unwrap();
        sd.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let socket = dir.path().join("c.sock");
        let _daemon = Reap(
            Command::new(binary())
                .args(["run", "--devroot"])
                .arg(&devroot)
                .arg("--control-socket")
                .arg(&socket)
                .arg("--recordings")
                .arg(dir.path().join("rec"))
                .env("NOTIFY_SOCKET", &notify)
                .env("WATCHDOG_USEC", "400000")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
        wait_for_state(&socket, "running", Duration::from_secs(20));
        assert!(
            pings_during(&sd, Duration::from_secs(1)) >= 2,
            "the watchdog is fed while frames flow"
        );

        let twin_pid = Pid::from_raw(twin.0.id() as i32);
        kill(twin_pid, Signal::SIGSTOP).unwrap();
        wait_for_state(&socket, "degraded", Duration::from_secs(10));
        // Drain what was sent before the state changed, then watch a full second.
        pings_during(&sd, Duration::from_millis(300));
        assert_eq!(
            pings_during(&sd, Duration::from_secs(1)),
            0,
            "no watchdog ping while no frames arrive"
        );
        assert_eq!(state(&socket), "degraded");

        kill(twin_pid, Signal::SIGCONT).unwrap();
        wait_for_state(&socket, "running", Duration::from_secs(10));
        assert!(
            pings_during(&sd, Duration::from_secs(1)) >= 2,
            "the pings resume once frames flow again"
        );
    }
}
