// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon against the in-process twin (stepped clock, as fast as the daemon keeps up):
//! steady processing, every control command with its error paths, hostile control input and
//! twin faults.
#![cfg(feature = "twin")]

mod common;

#[cfg(test)]
mod tests {
    use std::io::{BufRead, BufReader, Write};
    use std::os::unix::net::UnixStream;
    use std::time::Duration;

    use serde_json::{json, Value};
    use uvdar_hps::config::Config;
    use uvdar_hps::control::ErrorCode;

    use crate::common::code;
    use crate::common::Harness;

    #[test]
    fn steady_stream_is_processed_without_drops_and_identifies_blinkers() {
        let h = Harness::start(Config::default());
        let frames = h.run_frames(240);
        let numbers: Vec<u32> = frames.iter().map(|p| p.detections.frame).collect();
        assert_eq!(
            numbers,
            (0..240).collect::<Vec<u32>>(),
            "every frame, in order"
        );
        let s = h.status();
        assert_eq!(s["state"], "running", "{s}");
        assert_eq!(s["frames"], 240);
        assert_eq!(s["dropped_frames"], 0, "{s}");
        assert_eq!(s["missed_interrupts"], 0);
        assert_eq!(s["interrupts"]["detections"], 240);
        assert_eq!(s["backend"], "twin");
        assert_eq!(s["design_id"], "0x55564452");
        assert!(s["fps"].as_f64().unwrap() > 0.0);
        assert!(s["latency_p99_ms"].as_f64().is_some());
        let ids = s["identified_ids"].as_array().unwrap();
        assert!(ids.len() >= 5, "most of the 9 LEDs have an id: {s}");
        let summary = h.finish();
        assert_eq!((summary.frames, summary.dropped), (240, 0));
    }

    #[test]
    fn thresholds_are_validated_and_nothing_changes_on_error() {
        let h = Harness::start(Config::default());
        let get = || h.call("threshold.get", Value::Null).unwrap();
        assert_eq!(get(), json!({"marker": 120, "diff": 60, "sun": 240}));
        let t = h
            .call("threshold.set", json!({"marker": 100, "diff": 40}))
            .unwrap();
        assert_eq!(t, json!({"marker": 100, "diff": 40, "sun": 240}));
        for bad in [
            json!({"marker": 256}),
            json!({"marker": -1}),
            json!({"diff": 150}),
            json!({"sun": 90}),
            json!({"marker": "x"}),
            json!({"marker": 10, "bogus": 1}),
            json!({}),
        ] {
            let e = h.call("threshold.set", bad.clone()).unwrap_err();
            assert_eq!(code(e), ErrorCode::InvalidArgument, "{bad}");
        }
        assert_eq!(get(), json!({"marker": 100, "diff": 40, "sun": 240}));
        // The FPGA register holds what the daemon reports (packed as the ROS driver does).
        let st = h.status();
        assert_eq!(
            st["thresholds"],
            json!({"marker": 100, "diff": 40, "sun": 240})
        );
    }

    #[test]
    fn commands_and_their_error_paths() {
        let h = Harness::start(Config::default());
        h.run_frames(20);
        let hello = h.call("hello", Value::Null).unwrap();
        assert_eq!(hello["protocol"], 1);
        assert_eq!(
            code(h.call("frobnicate", Value::Null).unwrap_err()),
            ErrorCode::UnknownCommand
        );
        assert_eq!(
            code(h.call("record.stop", Value::Null).unwrap_err()),
            ErrorCode::Unavailable
        );
        let e = h.call("camera.exposure", json!({"rows": 0})).unwrap_err();
        assert_eq!(code(e), ErrorCode::InvalidArgument);
        for bad in [
            json!({}),
            json!({"frames": 0, "png": "x"}),
            json!({"frames": 5}),
            json!({"frames": 1, "seconds": 1.0, "png": "x"}),
            json!({"frames": 2, "out": "x.txt"}),
            json!({"frames": 2, "out": "x.mcap", "more": 1}),
        ] {
            assert_eq!(
                code(h.call("grab", bad.clone()).unwrap_err()),
                ErrorCode::InvalidArgument,
                "{bad}"
            );
        }
        let e = h
            .call("play", json!({"path": "nonexistent.mcap"}))
            .unwrap_err();
        assert_eq!(code(e), ErrorCode::InvalidArgument);
        // Paths outside the configured directories, or through a symlink out, are refused.
        std::fs::create_dir_all(h.dir.path().join("rec")).unwrap();
        std::os::unix::fs::symlink("/etc", h.dir.path().join("rec/etc")).unwrap();
        for (cmd, args) in [
            ("play", json!({"path": "/etc/passwd"})),
            ("play", json!({"path": h.dir.path().join("rec/etc/passwd")})),
            ("grab", json!({"frames": 1, "out": "/tmp/evil.mcap"})),
            ("grab", json!({"frames": 1, "out": "../evil.mcap"})),
            ("grab", json!({"frames": 1, "png": "etc/x"})),
            ("record.start", json!({"dir": "/"})),
        ] {
            assert_eq!(
                code(h.call(cmd, args.clone()).unwrap_err()),
                ErrorCode::PermissionDenied,
                "{cmd} {args}"
            );
        }

        // grab: the reply comes once the frames are written.
        let png = h.dir.path().join("rec").join("png");
        let mut c = h.client();
        let (tx, rx) = std::sync::mpsc::channel();
        let png2 = png.clone();
        let waiter = std::thread::spawn(move || {
            let r = c.call("grab", json!({"frames": 3, "png": png2}));
            tx.send(()).unwrap();
            r
        });
        while rx.try_recv().is_err() {
            h.step(1);
            while h.frames.try_recv().is_ok() {}
            std::thread::sleep(Duration::from_millis(5));
        }
        let r = waiter.join().unwrap().unwrap();
        assert_eq!(r["frames"], 3, "{r}");
        let files = std::fs::read_dir(&png).unwrap().count();
        assert_eq!(files, 3);

        // record: start, a second start is refused, stop finishes a readable file.
        let dir = h.dir.path().join("rec").join("rec2");
        let file = h.call("record.start", json!({"dir": dir})).unwrap()["file"]
            .as_str()
            .unwrap()
            .to_owned();
        assert_eq!(
            code(h.call("record.start", json!({"dir": dir})).unwrap_err()),
            ErrorCode::Unavailable
        );
        h.run_frames(30);
        assert_eq!(h.status()["recording"]["state"], "recording");
        let stopped = h.call("record.stop", Value::Null).unwrap();
        assert_eq!(stopped["files"][0], file.as_str());
        let rec = uvdar_record::read::Recording::open(std::path::Path::new(&file)).unwrap();
        let mut frames = 0;
        rec.frames(|f| {
            frames += u32::from(f.detections.is_some());
            Ok(())
        })
        .unwrap();
        assert!(frames >= 25, "{frames} frames recorded");
    }

    #[test]
    fn play_replays_a_png_folder_through_the_fpga() {
        let h = Harness::start(Config::default());
        h.run_frames(5);
        // Three camera frames as PNGs (with LEDs in them), then replayed.
        let png = h.dir.path().join("rec").join("png");
        let mut c = h.client();
        let png2 = png.clone();
        let waiter = std::thread::spawn(move || c.call("grab", json!({"frames": 3, "png": png2})));
        while !waiter.is_finished() {
            h.step(1);
            while h.frames.try_recv().is_ok() {}
            std::thread::sleep(Duration::from_millis(5));
        }
        waiter.join().unwrap().unwrap();
        let r = h.call("play", json!({"path": png, "loop": false})).unwrap();
        assert_eq!(r["frames"], 3);
        assert_eq!(h.status()["source"], "replay");
        let mut replayed = Vec::new();
        for _ in 0..6 {
            h.step(1);
            while let Ok(p) = h.frames.recv_timeout(Duration::from_millis(300)) {
                replayed.push(p);
            }
        }
        assert!(
            replayed.len() >= 3,
            "{} replayed frames processed",
            replayed.len()
        );
        assert!(
            replayed.iter().any(|p| !p.detections.markers.is_empty()),
            "LEDs detected"
        );
        // The input ended without --loop: back to the camera.
        assert_eq!(h.status()["source"], "camera");
        assert_eq!(
            code(
                h.call("play", json!({"path": "nonexistent-dir"}))
                    .unwrap_err()
            ),
            ErrorCode::InvalidArgument
        );
    }

    #[test]
    fn garbage_and_oversize_input_get_error_replies_and_the_daemon_survives() {
        let mut cfg = Config::default();
        cfg.control.max_request_bytes = 1024;
        let h = Harness::start(cfg);
        let mut s = UnixStream::connect(&h.socket).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut r = BufReader::new(s.try_clone().unwrap());
        let mut reply = |s: &mut UnixStream, line: &[u8]| {
            s.write_all(line).unwrap();
            let mut out = String::new();
            r.read_line(&mut out).unwrap();
            serde_json::from_str::<Value>(&out).unwrap()
        };
        assert_eq!(
            reply(&mut s, b"{not json\n")["error"]["code"],
            "bad_request"
        );
        assert_eq!(
            reply(&mut s, b"\xff\xfe\x00\n")["error"]["code"],
            "bad_request"
        );
        assert_eq!(reply(&mut s, b"[1,2]\n")["error"]["code"], "bad_request");
        assert_eq!(
            reply(&mut s, b"{\"v\":9,\"cmd\":\"status\"}\n")["error"]["code"],
            "unsupported_version"
        );
        let ok = reply(&mut s, b"{\"v\":1,\"id\":4,\"cmd\":\"threshold.get\"}\n");
        assert_eq!(
            (ok["ok"].as_bool(), ok["id"].as_u64()),
            (Some(true), Some(4))
        );
        // A line over the limit: error reply, then the connection is closed.
        let mut big = vec![b'x'; 5000];
        big.push(b'\n');
        assert_eq!(reply(&mut s, &big)["error"]["code"], "too_large");
        let mut rest = String::new();
        assert_eq!(
            r.read_line(&mut rest).unwrap_or(0),
            0,
            "closed after too_large"
        );
        // A flood without newline is cut at the limit too.
        let mut f = UnixStream::connect(&h.socket).unwrap();
        let _ = f.write_all(&vec![b'{'; 64 * 1024]);
        // Others are still served.
        assert_eq!(h.call("threshold.get", Value::Null).unwrap()["marker"], 120);
        h.run_frames(5);
        assert_eq!(h.status()["frames"], 5);
    }

    #[test]
    fn idle_clients_time_out() {
        let mut cfg = Config::default();
        cfg.control.client_timeout_ms = 200;
        let h = Harness::start(cfg);
        let s = UnixStream::connect(&h.socket).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut r = BufReader::new(s);
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        assert!(line.contains("timed out"), "{line}");
        line.clear();
        assert_eq!(r.read_line(&mut line).unwrap(), 0);
    }

    #[test]
    fn missing_frame_interrupts_degrade_the_status() {
        let h = Harness::start(Config::default());
        h.run_frames(10);
        assert_eq!(h.status()["state"], "running");
        h.twin
            .handle
            .faults(|f| f.drop_irqs(fpga_twin::IrqLine::Frame, 1000));
        // Detections keep flowing; no frame is stored for longer than frame_timeout (500 ms).
        let until = std::time::Instant::now() + Duration::from_millis(900);
        while std::time::Instant::now() < until {
            h.run_frames(1);
        }
        let s = h.status();
        assert_eq!(s["state"], "degraded", "{s}");
        assert!(
            s["reason"].as_str().unwrap().starts_with("no frame stored"),
            "{s}"
        );
        h.twin.handle.faults(|f| f.clear());
        h.run_frames(3);
        assert_eq!(h.status()["state"], "running");
    }

    #[test]
    fn a_dma_fault_is_counted_and_recovered() {
        use uvdar_hps::hw::Layout;
        let h = Harness::start(Config::default());
        h.run_frames(10);
        assert_eq!(h.status()["dma_faults"], 0);
        // Break the microcode of ring slot 0 (0xFF is no DMA-330 opcode): every copy into
        // that slot faults; the daemon kills the channel and the next frame's copy works.
        let layout = Layout::new(Config::default().pipeline.ring_slots);
        let mem = fpga_regs::MmioRegion::open_with(
            h.twin.devroot.join("mem"),
            0x3000_0000 + layout.code_offset() as u64,
            4096,
            fpga_regs::Caching::Cached,
        )
        .unwrap();
        mem.write_words(0, &[0xFFFF_FFFF; 8]).unwrap();
        // Enough frames for the 8-slot ring to come round to slot 0 at least twice.
        h.run_frames(40);
        let s = h.status();
        assert!(s["dma_faults"].as_u64().unwrap() >= 1, "{s}");
        assert_eq!(
            s["state"], "running",
            "copies into the other slots go on: {s}"
        );
    }

    #[test]
    fn a_withheld_dma_completion_times_out_and_the_copies_restart() {
        let h = Harness::start(Config::default());
        h.run_frames(10);
        assert_eq!(h.status()["dma_timeouts"], 0);
        // The channel stops at the end of its program without the completion flag and without
        // an interrupt: the jam of issue 17. Without a deadline the copies stopped for good.
        h.twin.handle.faults(|f| f.withhold_dma_completions(1));
        h.run_frames(5);
        assert_eq!(h.twin.handle.stats().dma_withheld, 1);
        // Beyond the 100 ms deadline the poll kills the channel and the next frame copies.
        std::thread::sleep(std::time::Duration::from_millis(250));
        h.run_frames(20);
        let s = h.status();
        assert_eq!(s["dma_timeouts"], 1, "{s}");
        assert!(s["dma_faults"].as_u64().unwrap() >= 1, "{s}");
        assert_eq!(s["state"], "running", "frames are stored again: {s}");
        let dma0 = s["interrupts"]["dma0"].as_u64().unwrap();
        h.run_frames(10);
        assert!(
            h.status()["interrupts"]["dma0"].as_u64().unwrap() > dma0,
            "the copies go on"
        );
    }

    #[test]
    fn detection_overflow_and_lost_records_are_reported() {
        let h = Harness::start(Config::default());
        h.run_frames(5);
        h.twin.handle.faults(|f| f.overflow_detections(3, 2));
        h.run_frames(5);
        h.twin
            .handle
            .faults(|f| f.lose_irqs(fpga_twin::IrqLine::Detections, 2));
        h.step(2);
        h.run_frames(3);
        let s = h.status();
        assert_eq!(s["detection_overflows"], 3, "{s}");
        assert_eq!(s["missed_interrupts"], 2, "{s}");
        assert!(s["dropped_frames"].as_u64().unwrap() >= 2, "{s}");
        assert_eq!(s["state"], "running");
    }
}
