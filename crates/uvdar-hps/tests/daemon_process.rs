// SPDX-License-Identifier: MIT OR Apache-2.0
//! The `uvdar-hps` binary as a process: `run --twin` with signals (SIGTERM finalises the
//! recording and exits 0, SIGHUP reloads thresholds), the client commands' output and exit
//! codes, `config check`.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::process::{Child, Command, Output, Stdio};
    use std::time::{Duration, Instant};

    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;

    use crate::common::binary;

    fn cli(args: &[&str]) -> Output {
        Command::new(binary()).args(args).output().unwrap()
    }

    fn text(o: &Output) -> String {
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    }

    struct Daemon {
        child: Child,
        socket: String,
    }

    impl Daemon {
        fn start(dir: &Path, config: &Path) -> Self {
            let socket = dir.join("c.sock").display().to_string();
            let child = Command::new(binary())
                .args(["run", "--twin", "--config"])
                .arg(config)
                .args(["--control-socket", &socket, "--recordings"])
                .arg(dir.join("rec"))
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            let d = Self { child, socket };
            let deadline = Instant::now() + Duration::from_secs(20);
            loop {
                let o = cli(&["status", "--json", "--control-socket", &d.socket]);
                if o.status.success() && String::from_utf8_lossy(&o.stdout).contains("\"running\"")
                {
                    return d;
                }
                assert!(
                    Instant::now() < deadline,
                    "daemon did not reach running: {}",
                    text(&o)
                );
                std::thread::sleep(Duration::from_millis(100));
            }
        }

        fn signal(&self, s: Signal) {
            kill(Pid::from_raw(self.child.id() as i32), s).unwrap();
        }

        fn wait(mut self) -> std::process::ExitStatus {
            let deadline = Instant::now() + Duration::from_secs(20);
            loop {
                if let Some(st) = self.child.try_wait().unwrap() {
                    return st;
                }
                assert!(Instant::now() < deadline, "daemon did not exit");
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }

    impl Drop for Daemon {
        fn drop(&mut self) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    const AUTOSTART: &str = "[recording]\nautostart = true\n";

    #[test]
    fn sigterm_exits_0_with_a_finalised_recording() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("uvdar.toml");
        std::fs::write(&cfg, AUTOSTART).unwrap();
        let d = Daemon::start(dir.path(), &cfg);
        std::thread::sleep(Duration::from_millis(1500));
        d.signal(Signal::SIGTERM);
        let st = d.wait();
        assert_eq!(st.code(), Some(0));
        let files: Vec<_> = std::fs::read_dir(dir.path().join("rec"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert_eq!(files.len(), 1, "{files:?}");
        // A finished MCAP ends with the footer magic; the reader decodes every frame.
        let bytes = std::fs::read(&files[0]).unwrap();
        assert!(bytes.ends_with(b"\x89MCAP0\r\n"), "recording not finalised");
        let rec = uvdar_record::read::Recording::open(&files[0]).unwrap();
        let mut frames = 0;
        rec.frames(|_| {
            frames += 1;
            Ok(())
        })
        .unwrap();
        assert!(frames > 10, "{frames} frames");
    }

    #[test]
    fn sighup_reloads_thresholds_and_clients_report_exit_codes() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("uvdar.toml");
        std::fs::write(&cfg, "").unwrap();
        let d = Daemon::start(dir.path(), &cfg);
        let sock = d.socket.clone();
        let get = || cli(&["threshold", "get", "--json", "--control-socket", &sock]);
        assert_eq!(
            String::from_utf8_lossy(&get().stdout).trim(),
            r#"{"diff":60,"marker":120,"sun":240}"#
        );

        std::fs::write(&cfg, "[thresholds]\nmarker = 90\ndiff = 30\nsun = 200\n").unwrap();
        d.signal(Signal::SIGHUP);
        let deadline = Instant::now() + Duration::from_secs(5);
        while !String::from_utf8_lossy(&get().stdout).contains("\"marker\":90") {
            assert!(Instant::now() < deadline, "reload not applied");
            std::thread::sleep(Duration::from_millis(50));
        }
        // A broken file on reload keeps the old values.
        std::fs::write(&cfg, "[thresholds]\nmarker = 900\n").unwrap();
        d.signal(Signal::SIGHUP);
        std::thread::sleep(Duration::from_millis(300));
        assert!(String::from_utf8_lossy(&get().stdout).contains("\"marker\":90"));

        let o = cli(&[
            "threshold",
            "set",
            "--marker",
            "300",
            "--control-socket",
            &sock,
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(
            text(&o).contains("marker threshold 300 is outside 0..=255"),
            "{}",
            text(&o)
        );
        let o = cli(&[
            "threshold",
            "set",
            "--marker",
            "50",
            "--diff",
            "60",
            "--control-socket",
            &sock,
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("must not exceed"), "{}", text(&o));
        let o = cli(&[
            "threshold",
            "set",
            "--marker",
            "100",
            "--control-socket",
            &sock,
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(
            String::from_utf8_lossy(&o.stdout).trim(),
            "marker 100 diff 30 sun 200"
        );

        // The human-readable status; a loaded machine can stall the real-time twin for a
        // moment (state degraded), so wait for running rather than catch one instant.
        let deadline = Instant::now() + Duration::from_secs(10);
        let out = loop {
            let o = cli(&["status", "--control-socket", &sock]);
            assert!(o.status.success(), "{}", text(&o));
            let out = String::from_utf8_lossy(&o.stdout).into_owned();
            if out.starts_with("state:              running") {
                break out;
            }
            assert!(Instant::now() < deadline, "{out}");
            std::thread::sleep(Duration::from_millis(100));
        };
        assert!(
            out.contains("thresholds:         marker 100 diff 30 sun 200"),
            "{out}"
        );

        d.signal(Signal::SIGINT);
        assert_eq!(d.wait().code(), Some(0));
        let o = cli(&["status", "--control-socket", &sock]);
        assert_eq!(o.status.code(), Some(4), "daemon unavailable: {}", text(&o));
    }

    #[test]
    fn systemd_gets_ready_status_and_watchdog_pings() {
        use std::os::unix::net::UnixDatagram;
        let dir = tempfile::tempdir().unwrap();
        let notify = dir.path().join("notify.sock");
        let sd = UnixDatagram::bind(&notify).unwrap();
        sd.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        let socket = dir.path().join("c.sock");
        let mut child = Command::new(binary())
            .args(["run", "--twin", "--control-socket"])
            .arg(&socket)
            .env("NOTIFY_SOCKET", &notify)
            .env("WATCHDOG_USEC", "400000")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut seen = String::new();
        let mut buf = [0u8; 512];
        let deadline = Instant::now() + Duration::from_secs(20);
        while !(seen.contains("READY=1") && seen.matches("WATCHDOG=1").count() >= 2) {
            assert!(Instant::now() < deadline, "got only {seen:?}");
            let n = sd.recv(&mut buf).unwrap();
            seen.push_str(&String::from_utf8_lossy(&buf[..n]));
            seen.push('\n');
        }
        assert!(
            seen.contains("STATUS=starting: waiting for the first frame"),
            "{seen}"
        );
        assert!(seen.contains("STATUS=running"), "{seen}");
        // READY comes only after frames flow: the first STATUS line precedes it.
        assert!(
            seen.find("STATUS=starting").unwrap() < seen.find("READY=1").unwrap(),
            "{seen}"
        );
        kill(Pid::from_raw(child.id() as i32), Signal::SIGTERM).unwrap();
        assert_eq!(child.wait().unwrap().code(), Some(0));
        let mut rest = String::new();
        sd.set_read_timeout(Some(Duration::from_millis(500)))
            .unwrap();
        while let Ok(n) = sd.recv(&mut buf) {
            rest.push_str(&String::from_utf8_lossy(&buf[..n]));
        }
        assert!(rest.contains("STOPPING=1"), "{rest}");
    }

    #[test]
    fn config_check_reports_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/uvdar.toml");
        let o = cli(&["config", "check", good.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, "[pipeline]\nring_slots = 8\nqueue = 3\n").unwrap();
        let o = cli(&["config", "check", bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(3));
        assert!(
            text(&o).contains("bad.toml:3:1: unknown field `queue`"),
            "{}",
            text(&o)
        );
        let o = cli(&["config", "check", "/nonexistent.toml"]);
        assert_eq!(o.status.code(), Some(1));
        let o = cli(&[
            "run",
            "--devroot",
            dir.path().to_str().unwrap(),
            "--control-socket",
            "/tmp/x.sock",
        ]);
        assert_eq!(o.status.code(), Some(1));
        assert!(text(&o).contains("start-up refused"), "{}", text(&o));
    }
}
