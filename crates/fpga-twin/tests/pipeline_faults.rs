// SPDX-License-Identifier: MIT OR Apache-2.0
//! The pipeline as the daemon sees it: replay source, pause, the real-time clock and every
//! fault hook (dropped, lost and delayed interrupts, stalled clock, slot overflow, corrupt
//! words).

mod common;

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use fpga_regs::postprocess::{PostConfig, PostProcessor};
    use fpga_regs::{
        map, regmap, Caching, Control, DetBufConfig, Fpga, IrqSet, MmioRegion, RegisterBus, Status,
        Thresholds, VideoSource,
    };
    use fpga_twin::{Clock, Frame, FrameSource, IrqLine, Twin, TwinConfig, TwinError, TwinHandle};
    use uvdar_irq::IrqDevice;

    use crate::common::{scene, vectors, TempDir};

    const DET_ADDR: u32 = 0x3000_0000;
    const SLOT_WORDS: u16 = 4096;

    struct Rig {
        _dir: TempDir,
        twin: TwinHandle,
        fpga: Fpga<MmioRegion>,
        dev: IrqDevice,
    }

    fn rig(clock: Clock, source: FrameSource, video: VideoSource) -> Rig {
        let dir = TempDir::new("pipeline");
        let mut cfg = TwinConfig::new(dir.0.join("devroot"), source);
        cfg.clock = clock;
        let twin = Twin::start(cfg).unwrap();
        let regs =
            MmioRegion::open_with(twin.mem_path(), map::REGS_PHYS, 4096, Caching::Cached).unwrap();
        let fpga = Fpga::new(regs).unwrap();
        let dev = IrqDevice::connect(twin.irq_socket_path(), Duration::from_secs(5)).unwrap();
        fpga.set_det_buffer(
            DET_ADDR,
            DetBufConfig {
                slot_words: SLOT_WORDS,
                slots: 2,
            },
        )
        .unwrap();
        fpga.set_irq_mask(IrqSet::ALL).unwrap();
        fpga.set_control(Control {
            run: true,
            source: video,
            pause: false,
        })
        .unwrap();
        Rig {
            _dir: dir,
            twin,
            fpga,
            dev,
        }
    }

    impl Rig {
        /// The next record, serviced as the daemon does (level lines): clear the FPGA source,
        /// re-arm the line, and re-arm every masked line after a record that says some were lost.
        fn next(&mut self, timeout: Duration) -> Option<(String, u32)> {
            let ev = self.dev.next_event(Some(timeout)).unwrap()?;
            let name = self.dev.lines()[ev.line as usize].name.clone();
            let set = match name.as_str() {
                "frame" => IrqSet::FRAME,
                "detections" => IrqSet::DETECTIONS,
                "replay" => IrqSet::REPLAY,
                _ => IrqSet::NONE,
            };
            self.fpga.ack_irq(set).unwrap();
            // Passive shared memory: a second W1C store before the twin's next poll would
            // overwrite this one, so wait until the twin shows the source cleared.
            let t0 = std::time::Instant::now();
            while self.fpga.irq_status().unwrap().bits() & set.bits() != 0 {
                assert!(
                    t0.elapsed() < Duration::from_secs(2),
                    "source {name} never cleared"
                );
                std::thread::sleep(Duration::from_micros(100));
            }
            self.dev.enable(ev.line).unwrap();
            if ev.overflow {
                self.dev.rearm_masked().unwrap();
            }
            Some((name, ev.seqno))
        }
        fn names(&mut self, n: usize) -> Vec<(String, u32)> {
            (0..n)
                .map(|_| self.next(Duration::from_secs(5)).expect("an interrupt"))
                .collect()
        }
        /// `n` records in line order (a re-arm the twin has not seen yet when the next tick
        /// comes delays that line's record behind the others of the tick).
        fn sorted(&mut self, n: usize) -> Vec<(String, u32)> {
            let mut v = self.names(n);
            v.sort_by_key(|(name, _)| self.dev.line(name).map_or(u32::MAX, |l| l.index));
            v
        }
        fn quiet(&mut self) -> bool {
            self.next(Duration::from_millis(100)).is_none()
        }
        fn slot(&self) -> Vec<u32> {
            let (last, _) = self.fpga.det_last().unwrap();
            let ddr = MmioRegion::open_with(
                self.twin.mem_path(),
                u64::from(DET_ADDR),
                2 * 4 * usize::from(SLOT_WORDS),
                Caching::Cached,
            )
            .unwrap();
            let mut w = vec![0; usize::from(SLOT_WORDS)];
            ddr.read_words(usize::from(last.slot) * 4 * usize::from(SLOT_WORDS), &mut w)
                .unwrap();
            w
        }
    }

    fn ev(name: &str, seq: u32) -> (String, u32) {
        (name.to_owned(), seq)
    }

    #[test]
    fn replay_frames_are_consumed_on_the_doorbell() {
        let mut r = rig(Clock::Stepped, FrameSource::Black, VideoSource::Replay);
        r.fpga
            .set_thresholds(Thresholds {
                marker: 200,
                diff: 100,
                sun: 150,
            })
            .unwrap();
        // No doorbell: the clock ticks, nothing is consumed.
        r.twin.step(2).unwrap();
        assert!(r.quiet());
        let f01 = vectors().join("fast/f01_basic");
        let frame = Frame::load_png(&f01.join("image.png")).unwrap();
        let bram = MmioRegion::open_with(
            r.twin.mem_path(),
            map::FRAME_BRAM.base,
            map::FRAME_BYTES,
            Caching::Cached,
        )
        .unwrap();
        bram.write_bytes(0, frame.pixels()).unwrap();
        r.fpga.submit_replay_frame(41).unwrap();
        r.twin.step(1).unwrap();
        assert_eq!(r.names(2), [ev("replay", 1), ev("detections", 1)]);
        assert_eq!(r.fpga.replay_done().unwrap(), 41);
        assert!(
            Status::from_bits(r.fpga.bus().read32(regmap::STATUS.offset).unwrap()).replay_ready
        );
        let out = PostProcessor::new(PostConfig::like_cpu_reference())
            .unwrap()
            .process(&r.slot());
        let expected: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(f01.join("expected.json")).unwrap())
                .unwrap();
        let want: Vec<(u64, u64)> = expected["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_u64().unwrap(), p[1].as_u64().unwrap()))
            .collect();
        let got: Vec<(u64, u64)> = out
            .markers
            .iter()
            .map(|p| (u64::from(p.x), u64::from(p.y)))
            .collect();
        assert_eq!(got, want);
        // The same number again is no new doorbell.
        r.fpga.submit_replay_frame(41).unwrap();
        r.twin.step(1).unwrap();
        assert!(r.quiet());
        assert_eq!(r.fpga.frame_count().unwrap(), 1);
    }

    #[test]
    fn pause_counts_dropped_frames_and_run_rising_clears_counters() {
        let mut r = rig(
            Clock::Stepped,
            FrameSource::Scene(Box::new(scene(3))),
            VideoSource::Camera,
        );
        for _ in 0..2 {
            r.twin.step(1).unwrap();
            assert_eq!(r.names(2).len(), 2);
        }
        r.fpga
            .set_control(Control {
                run: true,
                source: VideoSource::Camera,
                pause: true,
            })
            .unwrap();
        r.twin.step(3).unwrap();
        assert!(r.quiet());
        assert_eq!(
            (
                r.fpga.frame_count().unwrap(),
                r.fpga.dropped_frames().unwrap()
            ),
            (2, 3)
        );
        r.fpga.set_control(Control::default()).unwrap();
        r.twin.step(1).unwrap();
        r.fpga
            .set_control(Control {
                run: true,
                source: VideoSource::Camera,
                pause: false,
            })
            .unwrap();
        r.twin.step(1).unwrap();
        assert_eq!(
            (
                r.fpga.frame_count().unwrap(),
                r.fpga.dropped_frames().unwrap()
            ),
            (1, 0)
        );
        assert_eq!(r.twin.stats().dropped, 3);
    }

    #[test]
    fn interrupt_faults_drop_lose_and_delay() {
        let mut r = rig(
            Clock::Stepped,
            FrameSource::Scene(Box::new(scene(4))),
            VideoSource::Camera,
        );
        r.twin.faults(|f| f.drop_irqs(IrqLine::Detections, 1));
        r.twin.step(1).unwrap();
        assert_eq!(r.names(1), [ev("frame", 1)]);
        r.twin.step(1).unwrap();
        // Dropped at the source: no record and no seqno for frame 0's detections.
        assert_eq!(r.sorted(2), [ev("frame", 2), ev("detections", 1)]);
        r.twin.faults(|f| f.lose_irqs(IrqLine::Frame, 1));
        r.twin.step(1).unwrap();
        // Lost on the way: the seqno moved on, the next record says records were lost, and
        // the reader's re-arm of the masked frame line delivers the still asserted source.
        assert_eq!(r.names(1), [ev("detections", 2)]);
        assert_eq!(r.names(1), [ev("frame", 4)]);
        assert!(r.quiet());
        r.twin.step(1).unwrap();
        assert_eq!(r.sorted(2), [ev("frame", 5), ev("detections", 3)]);
        r.twin
            .faults(|f| f.delay_irqs(IrqLine::Frame, Some(Duration::from_millis(300))));
        let t0 = Instant::now();
        r.twin.step(1).unwrap();
        assert_eq!(r.names(1), [ev("detections", 4)]);
        assert_eq!(r.names(1), [ev("frame", 6)]);
        assert!(
            t0.elapsed() >= Duration::from_millis(290),
            "{:?}",
            t0.elapsed()
        );
    }

    #[test]
    fn stall_overflow_and_corruption() {
        let mut r = rig(
            Clock::Stepped,
            FrameSource::Scene(Box::new(scene(6))),
            VideoSource::Camera,
        );
        r.twin.faults(|f| f.stall_frames(2));
        r.twin.step(3).unwrap();
        assert_eq!(r.fpga.frame_count().unwrap(), 1);
        assert_eq!(r.twin.stats().stalled, 2);
        r.names(2);

        r.twin.faults(|f| f.overflow_detections(1, 3));
        r.twin.step(1).unwrap();
        let (last, frame) = r.fpga.det_last().unwrap();
        assert_eq!((frame, last.count, last.truncated), (1, 2, true));
        assert!(
            Status::from_bits(r.fpga.bus().read32(regmap::STATUS.offset).unwrap()).det_overflow
        );
        assert_eq!(
            r.slot()[2],
            0,
            "a truncated slot still ends with the terminator"
        );
        assert_eq!(
            r.fpga.bus().read32(regmap::DET_OVERFLOWS.offset).unwrap(),
            1
        );
        r.twin.step(1).unwrap();
        assert!(!r.fpga.det_last().unwrap().0.truncated);

        r.twin.faults(|f| f.corrupt_words(1, 1 << 31));
        r.twin.step(1).unwrap();
        let out = PostProcessor::new(PostConfig::like_cpu_reference())
            .unwrap()
            .process(&r.slot());
        assert!(out.stats.words > 0);
        // Markers now carry both flags and suns none: every word is malformed.
        assert_eq!(out.stats.malformed, out.stats.words);
        assert!(out.markers.is_empty());
    }

    #[test]
    fn real_time_clock_runs_near_its_rate() {
        let r = rig(
            Clock::RealTime { fps: 100.0 },
            FrameSource::Black,
            VideoSource::Camera,
        );
        assert!(matches!(r.twin.step(1), Err(TwinError::NotStepped)));
        let start = r.fpga.frame_count().unwrap();
        std::thread::sleep(Duration::from_millis(500));
        let frames = r.fpga.frame_count().unwrap() - start;
        // 50 expected. Generous bounds for a loaded 2-core machine: a stuck clock gives 0, a
        // bursting one more than 50.
        assert!(
            (15..=60).contains(&frames),
            "{frames} frames in 0.5 s at 100 FPS"
        );
    }
}
