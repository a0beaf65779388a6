// SPDX-License-Identifier: MIT OR Apache-2.0
//! `config check` and `run` share one validation (issue 17, items 12–14): a configuration the
//! check accepts starts, one it refuses is refused by `run` with the same message and exit 3.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use crate::common::binary;

    /// Exit code and stderr of `run --twin` with `config`, killed after 20 s (None: it ran).
    fn run_exit(dir: &std::path::Path, config: &std::path::Path) -> Option<(i32, String)> {
        let mut child = Command::new(binary())
            .args(["run", "--twin", "--config"])
            .arg(config)
            .arg("--control-socket")
            .arg(dir.join("c.sock"))
            .arg("--recordings")
            .arg(dir.join("rec"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(st) = child.try_wait().unwrap() {
                let mut err = String::new();
                std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
                return Some((st.code().unwrap_or(-1), err));
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    #[test]
    fn check_and_run_refuse_the_same_configs_with_exit_3() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("uvdar.toml");
        let bad: &[&[u8]] = &[
            b"[pipeline]\ntracker_queue = 1000000000000\n",
            b"[pipeline]\nrecorder_queue = 1000000000000\n",
            b"[tracker]\naccumulator_length = 0\n",
            b"[tracker]\npitch_steps = 0\n",
            b"[tracker]\nyaw_steps = 0\n",
            b"[tracker]\npitch_steps = 4294967296\nyaw_steps = 4294967296\n",
            b"[tracker]\nmax_pixel_shift = 0\n",
            b"[tracker]\nmax_pixel_shift = 1000000000\n",
            b"[control]\nclient_timeout_ms = 0\n",
            b"[control]\nadmin_group = \"no-such-group-h17\"\n",
            b"[tracker]\nsequence_file = \"\xff\xfe\"\n",
        ];
        for text in bad {
            std::fs::write(&cfg, text).unwrap();
            let shown = String::from_utf8_lossy(text);
            let o = Command::new(binary())
                .args(["config", "check"])
                .arg(&cfg)
                .output()
                .unwrap();
            let check_err = String::from_utf8_lossy(&o.stderr).trim().to_owned();
            assert_eq!(
                o.status.code(),
                Some(3),
                "config check of {shown}: {check_err}"
            );
            let (code, run_err) =
                run_exit(dir.path(), &cfg).unwrap_or_else(|| panic!("run started with {shown}"));
            assert_eq!(code, 3, "run with {shown}: {run_err}");
            assert!(
                run_err.contains(check_err.trim_start_matches("error: ")),
                "run and check disagree on {shown}:\n check: {check_err}\n run: {run_err}"
            );
        }
    }

    #[test]
    fn a_partial_thresholds_table_is_accepted() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("uvdar.toml");
        std::fs::write(&cfg, "[thresholds]\nmarker = 100\n").unwrap();
        let o = Command::new(binary())
            .args(["config", "check"])
            .arg(&cfg)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}
