// SPDX-License-Identifier: MIT OR Apache-2.0
//! A twin scene, seen the way the daemon sees it (detection slots in DDR, post-processed with
//! `fpga_regs::postprocess`), fed through the real HT4D tracker: the tracker identifies the
//! scene's emitters by the sequence each LED blinks.

mod common;

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use fpga_regs::postprocess::{PostConfig, PostProcessor};
    use fpga_regs::{map, Caching, Control, DetBufConfig, Fpga, IrqSet, MmioRegion, VideoSource};
    use fpga_twin::{Clock, FrameSource, Twin, TwinConfig};
    use ht4d::{Config, Engine, Params, SequenceFormat, Tracker};

    use crate::common::{scene, vectors, TempDir};

    const DET_ADDR: u32 = 0x3000_0000;
    const SLOT_WORDS: u16 = 4096;
    const FRAMES: u32 = 120;

    #[test]
    fn tracker_identifies_every_emitter_of_a_twin_scene() {
        let dir = TempDir::new("ht4d");
        let scene = scene(2024);
        let emitters = scene.truth(0).emitters.len();
        let mut cfg = TwinConfig::new(dir.0.join("devroot"), FrameSource::Scene(Box::new(scene)));
        cfg.clock = Clock::Stepped;
        let twin = Twin::start(cfg).unwrap();
        let open = |phys: u64, len| {
            MmioRegion::open_with(twin.mem_path(), phys, len, Caching::Cached).unwrap()
        };
        let fpga = Fpga::new(open(map::REGS_PHYS, 4096)).unwrap();
        let slots = open(u64::from(DET_ADDR), 4 * usize::from(SLOT_WORDS));
        fpga.set_det_buffer(
            DET_ADDR,
            DetBufConfig {
                slot_words: SLOT_WORDS,
                slots: 1,
            },
        )
        .unwrap();
        fpga.set_irq_mask(IrqSet::ALL).unwrap();
        fpga.set_control(Control {
            run: true,
            source: VideoSource::Camera,
            pause: false,
        })
        .unwrap();

        let text = std::fs::read_to_string(
            vectors().join("sequences/TBS-L14-P0.500000-HD3-NO3-NZ3-N21.txt"),
        )
        .unwrap();
        let seqs = ht4d::parse_sequences(&text, SequenceFormat::default()).unwrap();
        let mut tracker = Tracker::new(Config::new(Params::default(), seqs).unwrap());
        let mut post = PostProcessor::new(PostConfig::like_cpu_reference()).unwrap();
        let mut words = vec![0u32; usize::from(SLOT_WORDS)];
        // Per emitter id, over the frames it is lit: frames in which a track with its id sat on
        // the LED, and frames judged. (While an LED is off the tracker may or may not find a
        // Hough peak for it; those recoveries are counted, not required.)
        let mut hits: HashMap<usize, (u32, u32)> = HashMap::new();
        let mut recovered_off = 0u32;
        let mut wrong = 0u32;
        for k in 0..FRAMES {
            twin.step(1).unwrap();
            let (_, frame) = fpga.det_last().unwrap();
            assert_eq!(frame, k);
            slots.read_words(0, &mut words).unwrap();
            let out = post.process(&words);
            let points: Vec<ht4d::Point> = out
                .markers
                .iter()
                .map(|p| ht4d::Point::new(i32::from(p.x), i32::from(p.y)))
                .collect();
            tracker.insert_frame(&points).unwrap();
            let tracks = tracker.compute().tracks.clone();
            let truth = twin.truth(k).unwrap();
            // Judge once the 14-frame accumulator is full and the scene had time to settle.
            if k < 30 {
                continue;
            }
            for e in &truth.emitters {
                let near = |t: &&ht4d::Track| {
                    (f64::from(t.x) - e.x).abs() <= 3.0 && (f64::from(t.y) - e.y).abs() <= 3.0
                };
                let identified = tracks.iter().filter(near).any(|t| t.id == Some(e.id));
                if !e.visible() {
                    recovered_off += u32::from(identified);
                    continue;
                }
                let entry = hits.entry(e.id).or_default();
                entry.1 += 1;
                entry.0 += u32::from(identified);
            }
            wrong += tracks
                .iter()
                .filter(|t| {
                    t.id.is_some_and(|id| !truth.emitters.iter().any(|e| e.id == id))
                })
                .count() as u32;
        }
        assert_eq!(hits.len(), emitters);
        let mut ids: Vec<_> = hits.iter().collect();
        ids.sort();
        for (id, (hit, judged)) in ids {
            println!("emitter {id}: identified in {hit} of {judged} frames");
        }
        println!("tracks with an id no emitter has: {wrong}; off LEDs recovered: {recovered_off}");
        for (id, (hit, judged)) in &hits {
            assert!(
                f64::from(*hit) >= 0.95 * f64::from(*judged),
                "emitter {id}: {hit}/{judged}"
            );
        }
        assert!(
            wrong <= FRAMES / 10,
            "{wrong} tracks carry ids of no emitter"
        );
    }
}
