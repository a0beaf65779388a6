// SPDX-License-Identifier: MIT OR Apache-2.0
//! Every frame of every shared scene through the slow reference engine, all fields and
//! diagnostics exact. Slow (about 80 ms per frame on s06 on x86); run with
//! `cargo test -p ht4d --test vectors_reference_full`.

// Integration-test crates are test-only by construction.
#![allow(clippy::tests_outside_test_module)]

mod common;

use common::{load_scene, replay, SCENES};
use ht4d::ReferenceEngine;

#[test]
fn every_scene_every_frame_reference() {
    for name in SCENES {
        let scene = load_scene(name);
        let mut e = ReferenceEngine::new(scene.config.clone());
        let n = replay(&mut e, &scene, usize::MAX, true);
        assert_eq!(n, scene.expected.len(), "{name}");
    }
}
