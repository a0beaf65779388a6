// SPDX-License-Identifier: MIT OR Apache-2.0
//! Figures of the twin: per-frame cost of the scene generator, of the streaming detector model
//! (compared with `fast_detect` on the same frames) and of a whole pipeline tick in stepped
//! mode. Run with `cargo bench -p fpga-twin --bench twin`; prints medians in milliseconds.

use std::time::{Duration, Instant};

use fast_detect::{Detector, DetectorConfig};
use fpga_twin::detector::{StreamingDetector, Thresholds};
use fpga_twin::frame::{HEIGHT, WIDTH};
use fpga_twin::{Clock, FrameSource, Scene, SceneConfig, Sequences, SunSpec, Twin, TwinConfig};

fn median(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn sequences() -> Sequences {
    let path = test_vectors::dir("sequences").join("TBS-L14-P0.500000-HD3-NO3-NZ3-N21.txt");
    Sequences::load(&path, false).expect("shared sequence set")
}

fn main() {
    let n = 60u64;
    for (name, sun) in [
        ("3x3 LEDs, reflections", None),
        (
            "same + sun r=40",
            Some(SunSpec {
                x: 376.0,
                y: 240.0,
                radius: 40.0,
                edge: 6.0,
                drift: (0.0, 0.0),
            }),
        ),
    ] {
        let mut cfg = SceneConfig::new(1, sequences());
        cfg.sun = sun;
        let scene = Scene::new(cfg).expect("scene");
        let mut render = Vec::new();
        let frames: Vec<_> = (0..n)
            .map(|k| {
                let t = Instant::now();
                let f = scene.render(k).0;
                render.push(t.elapsed());
                f
            })
            .collect();
        let th = Thresholds::DEFAULT;
        let mut det = StreamingDetector::new();
        let mut words = Vec::new();
        let mut stream = Vec::new();
        for f in &frames {
            words.clear();
            let t = Instant::now();
            det.process(f, th, &mut words);
            stream.push(t.elapsed());
        }
        let cfg = DetectorConfig {
            threshold: th.marker,
            threshold_diff: th.diff,
            threshold_sun: th.sun,
            max_markers: 100,
        };
        let mut soft = Detector::new(cfg, WIDTH, HEIGHT).expect("detector");
        let mut software = Vec::new();
        for f in &frames {
            let t = Instant::now();
            let _ = soft.detect(f.pixels(), None);
            software.push(t.elapsed());
        }
        println!(
            "{name}: scene render {:.2} ms/frame, streaming detector model {:.2} ms/frame, fast-detect {:.2} ms/frame ({} words last frame)",
            median(render),
            median(stream),
            median(software),
            words.len()
        );
    }
    let dir = std::env::temp_dir().join(format!("twin-bench-{}", std::process::id()));
    let scene = Scene::new(SceneConfig::new(1, sequences())).expect("scene");
    let mut cfg = TwinConfig::new(&dir, FrameSource::Scene(Box::new(scene)));
    cfg.clock = Clock::Stepped;
    let twin = Twin::start(cfg).expect("twin");
    let regs = fpga_regs::MmioRegion::open_with(
        twin.mem_path(),
        fpga_regs::map::REGS_PHYS,
        4096,
        fpga_regs::Caching::Cached,
    )
    .expect("map");
    let fpga = fpga_regs::Fpga::new(regs).expect("fpga");
    fpga.set_det_buffer(
        0x3000_0000,
        fpga_regs::DetBufConfig {
            slot_words: 4096,
            slots: 4,
        },
    )
    .expect("regs");
    fpga.set_irq_mask(fpga_regs::IrqSet::ALL).expect("regs");
    fpga.set_control(fpga_regs::Control {
        run: true,
        ..Default::default()
    })
    .expect("regs");
    let t = Instant::now();
    twin.step(n).expect("step");
    let per = t.elapsed().as_secs_f64() * 1e3 / n as f64;
    println!("stepped pipeline tick (render + BRAM + detector + slot + irq): {per:.2} ms/frame = {:.0} frames/s", 1e3 / per);
    drop(twin);
    let _ = std::fs::remove_dir_all(&dir);
}
