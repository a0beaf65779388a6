// SPDX-License-Identifier: MIT OR Apache-2.0
//! Memory of the production engine measured with a counting global allocator: live heap bytes
//! of the tracker stay ≤ 8 MiB on the densest shared scene, agree with the engine's own
//! accounting, and a warmed-up tracker allocates nothing per frame.
// Integration-test crates are test-only by construction.
#![allow(clippy::tests_outside_test_module)]
// The counting allocator below is the only unsafe code of the crate's tests: implementing
// `GlobalAlloc` is unsafe by definition.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

use ht4d::{seconds_to_ns, Engine, TimingFeeder, Tracker};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every method forwards to `System` with the caller's arguments unchanged, so the
// allocator contract is `System`'s; the counters are plain atomics with no effect on it.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Relaxed) + layout.size();
        PEAK.fetch_max(live, Relaxed);
        ALLOCS.fetch_add(1, Relaxed);
        // SAFETY: same layout the caller passed, which satisfies `alloc`'s preconditions.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Relaxed);
        // SAFETY: `ptr` was returned by `System.alloc` above with this `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn memory_bound_and_no_per_frame_allocation() {
    // Load the scene first so only the tracker's own allocations are counted below.
    let scene = common::load_scene("s06_stress30");
    let frames: Vec<(i64, Vec<ht4d::Point>)> = scene
        .stream
        .iter()
        .map(|(t, p)| (seconds_to_ns(*t).unwrap(), p.clone()))
        .collect();
    let base = LIVE.load(Relaxed);
    PEAK.store(base, Relaxed);
    let mut tracker = Tracker::new(scene.config.clone());
    let mut feeder = TimingFeeder::new();
    let mut run = |tracker: &mut Tracker, offset: i64| {
        for (ns, pts) in &frames {
            tracker.insert_empty_frames(feeder.on_message(ns + offset));
            tracker.insert_frame(pts).unwrap();
            std::hint::black_box(tracker.compute());
        }
    };
    // Warm-up passes grow every buffer (each accumulator slot comes to see every frame size).
    let span = frames.last().unwrap().0 - frames[0].0 + 16_666_667;
    let warm_up = 6;
    for pass in 0..warm_up {
        run(&mut tracker, pass * span);
    }
    let allocs_before = ALLOCS.load(Relaxed);
    run(&mut tracker, warm_up * span);
    let per_frame = ALLOCS.load(Relaxed) - allocs_before;
    let peak = PEAK.load(Relaxed) - base;
    let live = LIVE.load(Relaxed) - base;
    println!(
        "tracker heap: peak {peak} B, live {live} B, engine accounting {} B",
        tracker.state_bytes()
    );
    assert_eq!(
        per_frame,
        0,
        "allocations during a warmed-up pass of {} frames",
        frames.len()
    );
    assert!(peak <= 8 << 20, "peak heap {peak} B exceeds 8 MiB");
    // The engine's accounting counts capacities of the same buffers; it must not under-report.
    assert!(
        tracker.state_bytes() >= live,
        "{} < {live}",
        tracker.state_bytes()
    );
    assert!(tracker.state_bytes() <= live + live / 100);
}
