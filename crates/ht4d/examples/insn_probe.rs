// SPDX-License-Identifier: MIT OR Apache-2.0
//! Replays a shared vector scene and brackets every result computation with a marker syscall
//! (`getppid`), so the `insn-marks` QEMU plugin can report the guest instructions spent in each
//! computation. Used by `scripts/test.d/30-ht4d-armv7.sh` and docs/performance.md.
//!
//! Usage: `insn_probe <scene> [fast|reference] [frames]`, e.g. under
//! `env -i qemu-arm -plugin libinsn-marks.so -d plugin -D marks.log insn_probe s06_stress30`.
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use ht4d::{seconds_to_ns, Engine, ReferenceEngine, TimingFeeder, Tracker};

fn mark() {
    // getppid(2): the marker syscall the plugin listens for.
    std::hint::black_box(std::os::unix::process::parent_id());
}

fn run<E: Engine>(engine: &mut E, scene: &common::Scene, frames: usize) -> usize {
    let mut feeder = TimingFeeder::new();
    let mut tracks = 0;
    for (t, pts) in scene.stream.iter().take(frames) {
        if scene.emulate_timing {
            let ns = seconds_to_ns(*t).expect("time in range");
            engine.insert_empty_frames(feeder.on_message(ns));
        }
        engine.insert_frame(pts).expect("points inside the image");
        mark();
        tracks += engine.compute().tracks.len();
        mark();
    }
    tracks
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("s06_stress30", String::as_str);
    let engine = args.get(2).map_or("fast", String::as_str);
    let frames = args
        .get(3)
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX);
    let scene = common::load_scene(name);
    let tracks = match engine {
        "reference" => run(
            &mut ReferenceEngine::new(scene.config.clone()),
            &scene,
            frames,
        ),
        _ => run(&mut Tracker::new(scene.config.clone()), &scene, frames),
    };
    println!("{name} {engine}: {tracks} tracks");
}
