// SPDX-License-Identifier: MIT OR Apache-2.0
//! Helpers shared by the twin's integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use fpga_twin::{Scene, SceneConfig, Sequences};

/// The shared vectors directory (`$UVDAR_VECTORS` or the repository's copy in `crates/test-vectors/data`).
pub fn vectors() -> PathBuf {
    test_vectors::root()
}

/// The upstream TBS-L14 set (21 sequences of 14 bits), as the FPGA launch file uses.
pub fn tbs_l14() -> Sequences {
    Sequences::load(
        &vectors().join("sequences/TBS-L14-P0.500000-HD3-NO3-NZ3-N21.txt"),
        false,
    )
    .expect("shared sequence set")
}

/// A default scene (3 drones × 3 LEDs, reflections, noise) with TBS-L14.
pub fn scene(seed: u64) -> Scene {
    Scene::new(SceneConfig::new(seed, tbs_l14())).expect("default scene")
}

/// A fresh temporary directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        let n = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let p = std::env::temp_dir().join(format!("twin-{tag}-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
