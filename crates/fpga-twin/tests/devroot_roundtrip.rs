// SPDX-License-Identifier: MIT OR Apache-2.0
//! The daemon's view of a running twin: map `DEVROOT/mem` with `fpga_regs::MmioRegion`, drive
//! the registers with `fpga_regs::Fpga`, receive interrupts with `uvdar_irq::IrqDevice`, read
//! the detection slots, run a DMA-330 program through the debug doorbell.

mod common;

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use dma330::gen::{frame_copy, CopyOptions};
    use dma330::Event;
    use fpga_regs::postprocess::{PostConfig, PostProcessor};
    use fpga_regs::{
        map, regmap, Caching, Control, DetBufConfig, Fpga, IrqSet, MmioRegion, RegisterBus,
        VideoSource,
    };
    use fpga_twin::{Clock, FrameSource, Twin, TwinConfig, TwinHandle};
    use uvdar_irq::IrqDevice;

    use crate::common::{scene, TempDir};

    const DET_ADDR: u32 = 0x3000_0000;
    const SLOT_WORDS: u16 = 4096;

    fn start(dir: &TempDir, source: FrameSource) -> TwinHandle {
        let mut cfg = TwinConfig::new(dir.0.join("devroot"), source);
        cfg.clock = Clock::Stepped;
        Twin::start(cfg).unwrap()
    }

    fn map(twin: &TwinHandle, phys: u64, len: usize) -> MmioRegion {
        MmioRegion::open_with(twin.mem_path(), phys, len, Caching::Cached).unwrap()
    }

    fn configure(fpga: &Fpga<MmioRegion>, source: VideoSource) {
        fpga.set_det_buffer(
            DET_ADDR,
            DetBufConfig {
                slot_words: SLOT_WORDS,
                slots: 4,
            },
        )
        .unwrap();
        fpga.set_irq_mask(IrqSet::ALL).unwrap();
        fpga.set_control(Control {
            run: true,
            source,
            pause: false,
        })
        .unwrap();
    }

    fn next(dev: &mut IrqDevice) -> (String, u32) {
        let ev = dev
            .next_event(Some(Duration::from_secs(5)))
            .unwrap()
            .expect("an interrupt");
        (dev.lines()[ev.line as usize].name.clone(), ev.seqno)
    }

    /// The next record, serviced as the daemon does: clear the FPGA source, re-arm the line.
    fn serve(fpga: &Fpga<MmioRegion>, dev: &mut IrqDevice) -> (String, u32) {
        let (name, seqno) = next(dev);
        let set = match name.as_str() {
            "frame" => IrqSet::FRAME,
            "detections" => IrqSet::DETECTIONS,
            "replay" => IrqSet::REPLAY,
            _ => IrqSet::NONE,
        };
        fpga.ack_irq(set).unwrap();
        // Passive shared memory: a second W1C store before the twin's next poll would
        // overwrite this one, so wait until the twin shows the source cleared.
        let t0 = std::time::Instant::now();
        while fpga.irq_status().unwrap().bits() & set.bits() != 0 {
            assert!(
                t0.elapsed() < Duration::from_secs(2),
                "source {name} never cleared"
            );
            std::thread::sleep(Duration::from_micros(100));
        }
        let line = dev.line(&name).unwrap().index;
        dev.enable(line).unwrap();
        (name, seqno)
    }

    #[test]
    fn registers_interrupts_and_detection_slots() {
        let dir = TempDir::new("roundtrip");
        let scene = scene(21);
        let twin = start(&dir, FrameSource::Scene(Box::new(scene)));
        let (fpga, version) = Fpga::probe(map(&twin, map::REGS_PHYS, 4096)).unwrap();
        assert_eq!(
            (version.major, version.minor),
            (regmap::VERSION_MAJOR, regmap::VERSION_MINOR)
        );
        let mut dev = IrqDevice::connect(twin.irq_socket_path(), Duration::from_secs(5)).unwrap();
        configure(&fpga, VideoSource::Camera);
        let mut got: Vec<(String, u32)> = Vec::new();
        for _ in 0..3 {
            twin.step(1).unwrap();
            got.extend((0..2).map(|_| serve(&fpga, &mut dev)));
        }
        let want: Vec<(String, u32)> = (1..=3)
            .flat_map(|s| [("frame".to_owned(), s), ("detections".to_owned(), s)])
            .collect();
        assert_eq!(got, want);
        assert_eq!(fpga.frame_count().unwrap(), 3);
        assert_eq!(fpga.bram_frame().unwrap(), 2);
        let (last, det_frame) = fpga.det_last().unwrap();
        assert_eq!((det_frame, last.slot, last.truncated), (2, 2, false));

        // The slot holds the frame's words; post-processed they sit on the visible LEDs.
        let ddr = map(&twin, u64::from(DET_ADDR), 4 * 4 * usize::from(SLOT_WORDS));
        let mut words = vec![0u32; usize::from(SLOT_WORDS)];
        ddr.read_words(2 * 4 * usize::from(SLOT_WORDS), &mut words)
            .unwrap();
        assert_eq!(words[usize::from(last.count)], 0, "terminator");
        let out = PostProcessor::new(PostConfig::like_cpu_reference())
            .unwrap()
            .process(&words);
        let truth = twin.truth(2).expect("ground truth of frame 2");
        let lit: Vec<_> = truth.emitters.iter().filter(|e| e.visible()).collect();
        assert!(!lit.is_empty());
        for e in &lit {
            let near = out.markers.iter().any(|m| {
                (f64::from(m.x) - e.x).abs() <= 1.5 && (f64::from(m.y) - e.y).abs() <= 1.5
            });
            assert!(
                near,
                "lit LED {} at ({:.1}, {:.1}) has no marker in {:?}",
                e.id, e.x, e.y, out.markers
            );
        }

        // Stray writes to read-only registers are undone; the W1C ack is accepted.
        fpga.bus().write32(regmap::ID.offset, 0).unwrap();
        fpga.ack_irq(IrqSet::ALL).unwrap();
        twin.step(1).unwrap();
        assert_eq!(fpga.design_id().unwrap(), regmap::DESIGN_ID);
        assert_eq!(fpga.irq_pending().unwrap(), IrqSet::NONE);

        // A masked source latches in IRQ_EDGE instead of interrupting.
        fpga.set_irq_mask(IrqSet::DETECTIONS).unwrap();
        twin.step(1).unwrap();
        assert_eq!(fpga.irq_pending().unwrap(), IrqSet::FRAME);
        drop(twin);
    }

    #[test]
    fn dma_copies_the_bram_through_the_debug_doorbell() {
        let dir = TempDir::new("dma");
        let twin = start(&dir, FrameSource::Scene(Box::new(scene(5))));
        let fpga = Fpga::new(map(&twin, map::REGS_PHYS, 4096)).unwrap();
        let mut dev = IrqDevice::connect(twin.irq_socket_path(), Duration::from_secs(5)).unwrap();
        configure(&fpga, VideoSource::Camera);
        twin.step(1).unwrap();
        assert_eq!(next(&mut dev).0, "frame");
        let prog_addr: u32 = 0x3100_0000;
        let dst: u32 = 0x3180_0000;
        let opts = CopyOptions {
            event: Some(Event::new(0).unwrap()),
            ..CopyOptions::default()
        };
        let mut prog = frame_copy(map::FRAME_BRAM.base as u32, dst, &opts).unwrap();
        prog.resize(prog.len().next_multiple_of(4), 0);
        map(&twin, u64::from(prog_addr), 4096)
            .write_bytes(0, &prog)
            .unwrap();
        let dmac = map(&twin, map::DMA330_SECURE.base, 4096);
        dmac.write32(dma330::regs::INTEN, 1).unwrap();
        // DMAGO on the manager thread: byte0 0xA0 (secure), byte1 = channel 0.
        dmac.write32(dma330::regs::DBGINST0, 0xA0 << 16).unwrap();
        dmac.write32(dma330::regs::DBGINST1, prog_addr).unwrap();
        dmac.write32(dma330::regs::DBGCMD, 0).unwrap();
        let ev = loop {
            let (name, _) = next(&mut dev);
            if name != "detections" {
                break name;
            }
        };
        assert_eq!(ev, "dma0");
        let mut bram = vec![0u8; map::FRAME_BYTES];
        let mut copy = vec![0u8; map::FRAME_BYTES];
        map(&twin, map::FRAME_BRAM.base, map::FRAME_BYTES)
            .read_bytes(0, &mut bram)
            .unwrap();
        map(&twin, u64::from(dst), map::FRAME_BYTES)
            .read_bytes(0, &mut copy)
            .unwrap();
        assert!(
            bram.iter().any(|&p| p > 100),
            "the BRAM holds a scene frame"
        );
        assert_eq!(bram, copy);
        assert_eq!(dmac.read32(dma330::regs::INT_EVENT_RIS).unwrap() & 1, 1);
        dmac.write32(dma330::regs::INTCLR, 1).unwrap();
        // The twin's model thread syncs the DMAC window on its own poll period (200 µs), not
        // on step(); on a loaded machine that can take a while, so wait with a bound.
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while dmac.read32(dma330::regs::INT_EVENT_RIS).unwrap() & 1 != 0 {
            assert!(
                std::time::Instant::now() < deadline,
                "INTCLR was not applied by the twin within 5 s"
            );
            twin.step(1).unwrap();
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert!(twin.stats().dma_steps > 0);
    }
}
