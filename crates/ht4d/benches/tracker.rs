// SPDX-License-Identifier: MIT OR Apache-2.0
//! divan benchmark: one result computation on the shared `s06_stress30` scene (30 markers,
//! FPGA configuration, 752×480), with the accumulator filled by the scene's first 150 frames.
//! Run with `cargo bench -p ht4d --bench tracker`.
#![allow(missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use divan::Bencher;
use ht4d::{seconds_to_ns, Engine, ReferenceEngine, TimingFeeder, Tracker};

fn main() {
    divan::main();
}

/// `engine` after replaying the first `frames` frames of `scene` (one computation per frame).
fn prepared<E: Engine>(mut engine: E, scene: &common::Scene, frames: usize) -> E {
    let mut feeder = TimingFeeder::new();
    for (t, pts) in scene.stream.iter().take(frames) {
        engine.insert_empty_frames(feeder.on_message(seconds_to_ns(*t).unwrap()));
        engine.insert_frame(pts).unwrap();
        engine.compute();
    }
    engine
}

#[divan::bench(sample_count = 100)]
fn fast_s06(b: Bencher) {
    let scene = common::load_scene("s06_stress30");
    let mut t = prepared(Tracker::new(scene.config.clone()), &scene, 150);
    b.bench_local(|| t.compute().tracks.len());
}

#[divan::bench(sample_count = 100)]
fn fast_s06_with_flat_stats(b: Bencher) {
    let scene = common::load_scene("s06_stress30");
    let mut t = Tracker::new(scene.config.clone());
    t.set_flat_stats(true);
    let mut t = prepared(t, &scene, 150);
    b.bench_local(|| t.compute().tracks.len());
}

#[divan::bench(sample_count = 10, sample_size = 1)]
fn reference_s06(b: Bencher) {
    let scene = common::load_scene("s06_stress30");
    let mut e = prepared(ReferenceEngine::new(scene.config.clone()), &scene, 150);
    b.bench_local(|| e.compute().tracks.len());
}
