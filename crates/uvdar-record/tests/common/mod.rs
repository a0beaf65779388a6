// SPDX-License-Identifier: MIT OR Apache-2.0
//! Shared helpers of the integration tests: a synthetic scene and recording keepers.
#![allow(dead_code, missing_docs)]

use std::path::Path;

use uvdar_record::{
    BlinkerRecord, BlinkerSource, DetectionWord, EmitterRecord, FrameRecord, Image, Pixel,
    RecordingMetadata, StatusRecord, Thresholds, FRAME_HEIGHT, FRAME_WIDTH,
};

/// 60 FPS frame period.
pub const PERIOD_NS: u64 = 16_666_667;
/// First log time (an arbitrary wall-clock-like instant).
pub const T0: u64 = 1_765_620_000_000_000_000;

/// A dark noisy frame with a few bright spots, deterministic from `n`.
pub fn image(n: u64) -> Image {
    let mut img = Image::zeroed(FRAME_WIDTH, FRAME_HEIGHT);
    let mut s = n.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    for p in img.pixels_mut() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        *p = 8 + (s & 7) as u8;
    }
    for (x, y) in spots(n) {
        let w = FRAME_WIDTH as usize;
        for dy in 0..3 {
            for dx in 0..3 {
                img.pixels_mut()[(y as usize + dy) * w + x as usize + dx] = 250;
            }
        }
    }
    img
}

fn spots(n: u64) -> Vec<(u32, u32)> {
    (0..3)
        .map(|k| (100 + 200 * k + (n % 50) as u32, 100 + 80 * k))
        .collect()
}

/// Frame `n` with all optional parts present (image every frame, status every 60th).
pub fn frame(n: u64) -> FrameRecord {
    let markers: Vec<Pixel> = spots(n)
        .iter()
        .map(|&(x, y)| Pixel {
            x: x as i32 + 1,
            y: y as i32 + 1,
        })
        .collect();
    let words = markers
        .iter()
        .map(|p| DetectionWord::new(p.x as u16, p.y as u16, true, false))
        .chain(std::iter::once(DetectionWord::new(600, 400, false, true)))
        .collect();
    let blinkers = markers
        .iter()
        .enumerate()
        .map(|(k, p)| BlinkerRecord {
            x: p.x,
            y: p.y,
            id: if k == 2 { -1 } else { k as i32 },
            signal: (0..14).map(|b| (b + k + n as usize) % 3 == 0).collect(),
            yaw: if k == 1 { None } else { Some(0.01 * k as f64) },
            pitch: Some(-0.02),
            source: if n % 2 == 0 {
                BlinkerSource::Visible
            } else {
                BlinkerSource::Hough
            },
        })
        .collect();
    let truth = markers
        .iter()
        .enumerate()
        .map(|(k, p)| EmitterRecord {
            id: k as i32,
            x: f64::from(p.x) + 0.25,
            y: f64::from(p.y),
            visible: n % 3 != 0,
        })
        .collect();
    FrameRecord {
        frame: n,
        log_time_ns: T0 + n * PERIOD_NS,
        image: Some(image(n)),
        words,
        markers,
        sun_points: vec![Pixel { x: 600, y: 400 }],
        blinkers: Some(blinkers),
        truth: Some(truth),
        status: (n % 60 == 0).then(|| StatusRecord {
            state: "running".into(),
            fps: 60.0,
            frames: n,
            thresholds: Thresholds {
                marker: 120,
                diff: 60,
                sun: 240,
            },
            ids: vec![0, 1],
            ..Default::default()
        }),
    }
}

pub fn metadata() -> RecordingMetadata {
    RecordingMetadata {
        daemon_version: "0.1.0-test".into(),
        config: "[recording]\nimage_every = 1\n".into(),
        thresholds: Thresholds {
            marker: 120,
            diff: 60,
            sun: 240,
        },
        fpga_design_id: "0x55564452 v1".into(),
        scene_seed: Some(7),
        extra: Default::default(),
    }
}

/// When `UVDAR_KEEP_RECORDINGS` names a directory, copies `file` there as `<name>.mcap` with a
/// `<name>.json` of what the Python checks should find (scripts/test.d/60-recordings-python.sh).
pub fn keep(file: &Path, name: &str, expect: serde_json::Value) {
    let Some(dir) = std::env::var_os("UVDAR_KEEP_RECORDINGS") else {
        return;
    };
    let dir = Path::new(&dir);
    std::fs::create_dir_all(dir).expect("keep dir");
    std::fs::copy(file, dir.join(format!("{name}.mcap"))).expect("copy recording");
    let text = serde_json::to_string_pretty(&expect).expect("json");
    std::fs::write(dir.join(format!("{name}.json")), text).expect("write expectations");
}
