// SPDX-License-Identifier: MIT OR Apache-2.0
//! Counting what is lost, two processes: `uvdar-hps twin --devroot DIR` at 60 FPS and
//! `uvdar-hps run --devroot DIR`. The daemon is stopped (SIGSTOP) for 2 s while the twin goes on;
//! its level lines stay masked after their last record, so no records queue up. Afterwards
//! every FPGA frame number is either a processed frame or a counted gap, each lost frame is
//! counted once in `dropped_frames`, and every processed frame's image is either stored or
//! counted under one cause.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {

    use std::time::Duration;

    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;
    use serde_json::Value;

    use crate::common::{devroot_daemon, status_of as status, twin_process, wait_for_state};

    fn n(v: &Value, key: &str) -> u64 {
        v[key].as_u64().unwrap_or_else(|| panic!("{key} in {v}"))
    }

    fn images(v: &Value) -> u64 {
        let missed: u64 = v["images_missed"]
            .as_object()
            .expect("images_missed")
            .values()
            .map(|x| x.as_u64().unwrap())
            .sum();
        n(v, "images_stored") + missed
    }

    #[test]
    fn a_stopped_daemon_counts_each_lost_frame_once() {
        let dir = tempfile::tempdir().unwrap();
        let devroot = dir.path().join("dev");
        let _twin = twin_process(&devroot);
        let socket = dir.path().join("c.sock");
        let daemon = devroot_daemon(&devroot, dir.path(), &socket);
        wait_for_state(&socket, "running", Duration::from_secs(30));
        let before = status(&socket);
        let pid = Pid::from_raw(i32::try_from(daemon.0.id()).unwrap());
        kill(pid, Signal::SIGSTOP).unwrap();
        std::thread::sleep(Duration::from_secs(2));
        kill(pid, Signal::SIGCONT).unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        let after = status(&socket);
        let d = |key: &str| n(&after, key) - n(&before, key);
        let last = |v: &Value| v["last_frame"].as_u64().expect("last_frame");
        let numbers = last(&after) - last(&before);
        let gaps = d("dropped_frames") - d("tracker_drops");
        // A loaded machine slows the real-time twin down; it still runs on while the daemon
        // is stopped.
        assert!(
            numbers > 20,
            "the twin ran on for the 3.5 s: {numbers} frames"
        );
        assert_eq!(
            d("frames") + gaps,
            numbers,
            "every frame number is processed or a gap, once: {after}"
        );
        assert!(
            gaps > 0,
            "the stop lost frames and they are counted: {gaps}"
        );
        assert!(
            gaps <= numbers,
            "no loss counted twice: {gaps} of {numbers}"
        );
        // Level lines (the board's, and the twin's since issue 18): a line is masked after its
        // record until the daemon re-arms it, so nothing queues up while it is stopped, and a
        // re-fire for a frame already serviced is not serviced again (hw/mod.rs).
        assert_eq!(
            d("stale_records"),
            0,
            "no records queue up behind a masked line"
        );
        assert_eq!(
            images(&after) - images(&before),
            d("frames"),
            "every processed frame's image is stored or missed under one cause"
        );
    }
}
