// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon's hardware path over a twin-style `DEVROOT/mem` file: a sparse file indexed by
//! physical address, mapped window by window with [`MmioRegion`], exactly as on the board.
//!
//! The test plays the FPGA by writing the "hardware side" through a second mapping of the same
//! file, then checks what the daemon-side code sees.

#[cfg(test)]
mod tests {
    use std::fs::File;
    use std::path::PathBuf;

    use fpga_regs::detection::Detection;
    use fpga_regs::postprocess::{Point, PostConfig, PostProcessor};
    use fpga_regs::{map, regmap, Caching, DetBufConfig, Fpga, FpgaError, MmioRegion, RegisterBus};

    struct Devroot(PathBuf);
    impl Devroot {
        fn new(tag: &str) -> Self {
            let dir = std::env::temp_dir()
                .join(format!("fpga-regs-devroot-{}-{tag}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            // Sparse: covers every window up to the top of the 4 GiB space, costs no disk.
            File::create(dir.join("mem"))
                .unwrap()
                .set_len(1 << 32)
                .unwrap();
            Devroot(dir)
        }
        fn mem(&self) -> PathBuf {
            self.0.join("mem")
        }
    }
    impl Drop for Devroot {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn probe_refuses_an_empty_fabric_then_accepts_the_design() {
        let root = Devroot::new("probe");
        let regs = MmioRegion::open(root.mem(), map::REGS_PHYS, regmap::REGS_SIZE).unwrap();
        // Nothing programmed: reads as zero, like a missing bitstream.
        assert!(matches!(
            Fpga::probe(&regs),
            Err(FpgaError::UnknownDesign { id: 0, .. })
        ));
        let hw = MmioRegion::open_with(root.mem(), map::LW_BRIDGE.base, 0x1000, Caching::Cached)
            .unwrap();
        for r in regmap::REGISTERS {
            hw.write32(regmap::REGS_OFFSET + r.offset, r.reset).unwrap();
        }
        let (fpga, version) = Fpga::probe(&regs).unwrap();
        assert_eq!(
            (version.major, version.minor),
            (regmap::VERSION_MAJOR, regmap::VERSION_MINOR)
        );
        fpga.set_thresholds(fpga_regs::Thresholds {
            marker: 100,
            diff: 50,
            sun: 200,
        })
        .unwrap();
        assert_eq!(hw.read32(0x10).unwrap(), 100 | 50 << 8 | 200 << 16);
    }

    #[test]
    fn a_detection_slot_in_ddr_is_read_and_post_processed() {
        let root = Devroot::new("slot");
        let ring = DetBufConfig {
            slot_words: 64,
            slots: 4,
        };
        let ring_phys = map::UDMABUF_DEFAULT.base + 0x0100_0000;
        // FPGA side: slot 2 holds two close markers, a far one, a sun pixel and the terminator.
        let hw = MmioRegion::open_with(root.mem(), ring_phys, ring.ring_bytes(), Caching::Cached)
            .unwrap();
        let words: Vec<u32> = [
            Detection::marker(100, 200),
            Detection::marker(102, 201),
            Detection::marker(400, 300),
            Detection::sun(404, 304),
            Detection::marker(600, 100),
        ]
        .iter()
        .map(|d| d.encode().unwrap())
        .chain([0])
        .collect();
        hw.write_words(ring.slot_offset(2), &words).unwrap();

        // Daemon side: map the ring, read the slot DET_LAST names, post-process it.
        let ddr = MmioRegion::open_with(root.mem(), ring_phys, ring.ring_bytes(), Caching::Cached)
            .unwrap();
        let mut slot = vec![0u32; usize::from(ring.slot_words)];
        ddr.read_words(ring.slot_offset(2), &mut slot).unwrap();
        let out = PostProcessor::new(PostConfig::default())
            .unwrap()
            .process(&slot);
        assert_eq!(
            out.markers,
            vec![Point { x: 101, y: 201 }, Point { x: 600, y: 100 }]
        );
        assert_eq!(out.sun_points, vec![Point { x: 404, y: 304 }]);
        assert_eq!(
            (out.stats.words, out.stats.merged, out.stats.sun_filtered),
            (5, 1, 1)
        );
    }

    #[test]
    fn frame_bram_roundtrips_a_whole_frame() {
        let root = Devroot::new("bram");
        let bram = MmioRegion::open(root.mem(), map::FRAME_BRAM.base, map::FRAME_BYTES).unwrap();
        let frame: Vec<u8> = (0..map::FRAME_BYTES).map(|i| (i * 7 % 251) as u8).collect();
        bram.write_bytes(0, &frame).unwrap();
        let mut back = vec![0u8; map::FRAME_BYTES];
        bram.read_bytes(0, &mut back).unwrap();
        assert!(back == frame);
        // One byte past the BRAM window is refused, not silently read from the next window.
        assert!(bram.read32(map::FRAME_BYTES).is_err());
    }
}
