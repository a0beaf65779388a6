// SPDX-License-Identifier: MIT OR Apache-2.0
//! Soak: 60 s of 60 FPS scene (3600 frames) through the daemon on the stepped twin, without a
//! drop, in order, with bounded memory. Slow in debug builds, hence ignored by default:
//!
//! `cargo test --release -p uvdar-hps --test daemon_soak -- --ignored --nocapture`
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use uvdar_hps::config::Config;

    use crate::common::Harness;

    fn rss_kib() -> u64 {
        let s = std::fs::read_to_string("/proc/self/status").unwrap();
        let line = s.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
        line.split_whitespace().nth(1).unwrap().parse().unwrap()
    }

    #[test]
    #[ignore = "slow: 3600 frames; run with --release -- --ignored"]
    fn sixty_seconds_at_60_fps_without_drops_and_with_bounded_memory() {
        let mut cfg = Config::default();
        cfg.recording.autostart = true;
        let h = Harness::start(cfg);
        let started = std::time::Instant::now();
        let mut next = 0u32;
        let mut rss_at_600 = 0;
        for chunk in 0..36 {
            for p in h.run_frames(100) {
                assert_eq!(p.detections.frame, next, "frames in order, none lost");
                next += 1;
            }
            if chunk == 5 {
                rss_at_600 = rss_kib();
            }
        }
        let s = h.status();
        println!(
            "3600 frames in {:.1} s; status {s}",
            started.elapsed().as_secs_f64()
        );
        assert_eq!(s["frames"], 3600);
        assert_eq!(s["dropped_frames"], 0, "{s}");
        assert_eq!(s["missed_interrupts"], 0, "{s}");
        assert_eq!(s["recording"]["dropped"], 0, "{s}");
        let growth = rss_kib().saturating_sub(rss_at_600);
        println!("RSS after 600 frames {rss_at_600} KiB, growth to 3600 frames {growth} KiB");
        assert!(growth < 16 * 1024, "memory grows: +{growth} KiB");
        let summary = h.finish();
        assert_eq!(summary.recordings.len(), 1);
    }
}
