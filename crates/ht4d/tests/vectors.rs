// SPDX-License-Identifier: MIT OR Apache-2.0
//! The shared reference vectors: every scene exact with the production engine (all frames, all
//! fields, diagnostics included) and with the reference engine on a prefix of each scene (the
//! full reference replay is the `vectors_reference_full` target).

// Integration-test crates are test-only by construction.
#![allow(clippy::tests_outside_test_module)]

mod common;

use common::{load_scene, replay, SCENES};
use ht4d::{Engine, ReferenceEngine, Tracker};

/// Frames of each scene replayed through the reference engine here. `HT4D_REFERENCE_FRAMES`
/// overrides it (the armv7 run under qemu uses a smaller prefix).
fn reference_prefix() -> usize {
    std::env::var("HT4D_REFERENCE_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(30)
}

/// The production engine on every frame: with flattening statistics (the full row engine,
/// diagnostics compared too) and without (the lazy path the daemon runs).
fn fast(name: &str) {
    let scene = load_scene(name);
    for flat_stats in [true, false] {
        let mut t = Tracker::new(scene.config.clone());
        t.set_flat_stats(flat_stats);
        assert_eq!(
            replay(&mut t, &scene, usize::MAX, flat_stats),
            scene.expected.len()
        );
    }
}

macro_rules! scene_tests {
    ($($fast:ident, $reference:ident => $name:literal;)*) => {$(
        #[test]
        fn $fast() {
            fast($name);
        }
        #[test]
        fn $reference() {
            let scene = load_scene($name);
            let mut e = ReferenceEngine::new(scene.config.clone());
            let n = replay(&mut e, &scene, reference_prefix(), true);
            assert_eq!(n, reference_prefix().min(scene.expected.len()));
        }
    )*};
}

scene_tests! {
    s01_fast, s01_reference_prefix => "s01_static_single";
    s02_fast, s02_reference_prefix => "s02_moving3";
    s03_fast, s03_reference_prefix => "s03_dropout10";
    s04_fast, s04_reference_prefix => "s04_reflections";
    s05_fast, s05_reference_prefix => "s05_enter_leave";
    s06_fast, s06_reference_prefix => "s06_stress30";
    s07_fast, s07_reference_prefix => "s07_default_params";
    s08_fast, s08_reference_prefix => "s08_frame_gaps";
}

#[test]
fn scene_list_is_complete() {
    let mut on_disk: Vec<String> = std::fs::read_dir(common::vectors_dir())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('s'))
        .collect();
    on_disk.sort();
    assert_eq!(on_disk, SCENES);
}

#[test]
fn quirk_all_culled_is_reported_as_absent_yaw_and_pitch() {
    // s06 holds the vectors' one all-culled retrieval (a Hough origin): upstream's yaw/pitch are
    // NaN conversions there, reported as absent plus a flag.
    let scene = load_scene("s06_stress30");
    let mut t = Tracker::new(scene.config.clone());
    let mut feeder = ht4d::TimingFeeder::new();
    let mut culled = Vec::new();
    for (k, (time, pts)) in scene.stream.iter().enumerate() {
        t.insert_empty_frames(feeder.on_message(ht4d::seconds_to_ns(*time).unwrap()));
        t.insert_frame(pts).unwrap();
        for tr in t.compute().tracks.iter().filter(|tr| tr.all_culled) {
            assert_eq!(
                (tr.yaw, tr.pitch, tr.source),
                (None, None, ht4d::Source::Hough)
            );
            assert!(tr.signal.is_all_zero() && !tr.signal.is_empty());
            culled.push((k, tr.x, tr.y));
        }
    }
    assert_eq!(culled.len(), 1, "{culled:?}");
    assert_eq!((culled[0].1, culled[0].2), (464, 142));
}
