// SPDX-License-Identifier: MIT OR Apache-2.0
//! Per-frame time of the detector on every shared FAST vector (752×480).
//!
//! `cargo bench -p fast-detect --bench detect [-- ITERATIONS]` prints, per vector, the median,
//! 10th and 90th percentile of the wall time of one `detect_into` call (buffers reused, as in the
//! daemon), after a warm-up. Vectors: `$UVDAR_VECTORS/fast` or the repository's copy (`crates/test-vectors/data/fast`).
//!
//! `--marks`: additionally bracket 10 calls per vector with `getppid()` marker syscalls, for
//! instruction counting of an armv7 build under qemu-arm with the `insn-marks` TCG plugin
//! (`scripts/setup.d/50-insn-plugin.sh`); see docs/performance.md for the command.

use std::path::PathBuf;
use std::time::Instant;

use fast_detect::{Detections, Detector, DetectorConfig};

/// Calls between two instruction-count marks (`--marks`).
const MARKED_CALLS: usize = 10;

fn main() {
    let marks = std::env::args().any(|a| a == "--marks");
    let iterations: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(300);
    let base = test_vectors::root();
    let mut dirs: Vec<PathBuf> = match std::fs::read_dir(base.join("fast")) {
        Ok(rd) => rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("image.png").is_file())
            .collect(),
        Err(e) => {
            eprintln!(
                "no FAST vectors under {}: {e} (set UVDAR_VECTORS)",
                base.display()
            );
            std::process::exit(1);
        }
    };
    dirs.sort();
    println!("fast-detect per-frame time, 752x480, {iterations} iterations after warm-up");
    println!(
        "{:<20} {:>9} {:>9} {:>9} {:>7} {:>5}",
        "vector", "p10 ms", "median ms", "p90 ms", "markers", "sun"
    );
    for dir in dirs {
        let img = image::open(dir.join("image.png"))
            .expect("image")
            .into_luma8();
        let (w, h) = (img.width() as usize, img.height() as usize);
        let cfg_text = std::fs::read_to_string(dir.join("config.json")).unwrap_or_default();
        let cfg_json: serde_json::Value = serde_json::from_str(&cfg_text).unwrap_or_default();
        let threshold = cfg_json
            .get("threshold")
            .and_then(|v| v.as_u64())
            .unwrap_or(200);
        let cfg = DetectorConfig::from_threshold(u8::try_from(threshold).expect("8-bit threshold"));
        let mask = cfg_json.get("mask").and_then(|m| m.as_str()).map(|m| {
            image::open(dir.join(m))
                .expect("mask")
                .into_luma8()
                .into_raw()
        });
        let mut det = Detector::new(cfg, w, h).expect("detector");
        let mut out = Detections::default();
        for _ in 0..20 {
            det.detect_into(img.as_raw(), mask.as_deref(), &mut out)
                .expect("detect");
        }
        if marks {
            // Two marks around MARKED_CALLS calls: instructions per frame = delta / MARKED_CALLS.
            let _ = std::os::unix::process::parent_id();
            for _ in 0..MARKED_CALLS {
                det.detect_into(img.as_raw(), mask.as_deref(), &mut out)
                    .expect("detect");
            }
            let _ = std::os::unix::process::parent_id();
        }
        let mut times: Vec<f64> = (0..iterations)
            .map(|_| {
                let t = Instant::now();
                det.detect_into(img.as_raw(), mask.as_deref(), &mut out)
                    .expect("detect");
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let q = |f: f64| times[((times.len() - 1) as f64 * f).round() as usize];
        println!(
            "{:<20} {:>9.4} {:>9.4} {:>9.4} {:>7} {:>5}",
            dir.file_name().unwrap().to_string_lossy(),
            q(0.1),
            q(0.5),
            q(0.9),
            out.points.len(),
            out.sun_points.len()
        );
    }
}
