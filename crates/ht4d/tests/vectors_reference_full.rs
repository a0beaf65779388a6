// SPDX-License-Identifier: MIT OR Apache-2.0
//! Every frame of every shared scene through the slow reference engine, all fields and
//! diagnostics exact. Slow (about 3 minutes of CPU on this x86 machine; 12 minutes wall-clock under
//! heavy load), so ignored by default; run with
//! `cargo test --release -p ht4d --test vectors_reference_full -- --ignored`.

// Integration-test crates are test-only by construction.
#![allow(clippy::tests_outside_test_module)]

mod common;

use common::{load_scene, replay, SCENES};
use ht4d::ReferenceEngine;

#[test]
#[ignore = "slow: the full reference replay, scheduled separately"]
fn every_scene_every_frame_reference() {
    for name in SCENES {
        let scene = load_scene(name);
        let mut e = ReferenceEngine::new(scene.config.clone());
        let n = replay(&mut e, &scene, usize::MAX, true);
        assert_eq!(n, scene.expected.len(), "{name}");
    }
}
