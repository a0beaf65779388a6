// SPDX-License-Identifier: MIT OR Apache-2.0
//! Level-triggered lines end to end, two processes: `uvdar-hps twin --devroot DIR` (whose
//! "module" masks a level line after its record until a reader re-arms it) and
//! `uvdar-hps run --devroot DIR`. SIGKILL the daemon: the next frame's record goes nowhere and
//! its line stays masked — the state of a daemon killed between a record and its re-arm,
//! checked through the twin's line table. A new daemon must re-arm it and reach `running`.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::time::{Duration, Instant};

    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;
    use uvdar_irq::IrqDevice;

    use crate::common::{devroot_daemon, twin_process, wait_for_state};

    /// The masked flags of the twin's lines, from a fresh connection's line table.
    fn masked(devroot: &Path) -> Vec<(String, bool)> {
        let dev =
            IrqDevice::connect(devroot.join("uvdar-irq.sock"), Duration::from_secs(5)).unwrap();
        dev.lines()
            .iter()
            .map(|l| (l.name.clone(), l.masked))
            .collect()
    }

    fn is_masked(devroot: &Path, name: &str) -> bool {
        masked(devroot).iter().any(|(n, m)| n == name && *m)
    }

    #[test]
    fn a_daemon_killed_between_a_record_and_its_re_arm_is_followed_by_one_that_runs() {
        let dir = tempfile::tempdir().unwrap();
        let devroot = dir.path().join("dev");
        let _twin = twin_process(&devroot);
        let socket = dir.path().join("c.sock");
        let mut first = devroot_daemon(&devroot, dir.path(), &socket);
        wait_for_state(&socket, "running", Duration::from_secs(20));

        kill(Pid::from_raw(first.0.id() as i32), Signal::SIGKILL).unwrap();
        first.0.wait().unwrap();
        // Within a frame period the frame line fires once more and is masked; nobody re-arms it.
        let deadline = Instant::now() + Duration::from_secs(5);
        while !is_masked(&devroot, "frame") {
            assert!(
                Instant::now() < deadline,
                "the frame line never masked: {:?}",
                masked(&devroot)
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(300));
        assert!(
            is_masked(&devroot, "frame") && is_masked(&devroot, "detections"),
            "the lines stay masked without a re-arm: {:?}",
            masked(&devroot)
        );

        let _second = devroot_daemon(&devroot, dir.path(), &socket);
        let s = wait_for_state(&socket, "running", Duration::from_secs(20));
        assert!(s["frames"].as_u64().unwrap() > 0, "{s}");
        assert!(s["interrupts"]["frame"].as_u64().unwrap() > 0, "{s}");
        assert!(s["interrupts"]["dma0"].as_u64().unwrap() > 0, "{s}");
    }
}
