// SPDX-License-Identifier: MIT OR Apache-2.0
//! Synthetic frames whose content is a function of the frame number, so a client can check
//! every decoded message (also described in tests/live/README.md for the node and Python
//! clients).

use uvdar_record::{
    BlinkerRecord, BlinkerSource, DetectionWord, EmitterRecord, FrameRecord, Image, Pixel,
    StatusRecord,
};

/// Log time of frame 0.
pub const BASE_NS: u64 = 1_700_000_000_000_000_000;
/// Frame period (60 FPS).
pub const FRAME_NS: u64 = 16_666_667;

/// Pixel `i` of every image is `(i * 7) % 251`, except the first 8 bytes: the frame number
/// (u64 little-endian).
pub fn template() -> Image {
    let mut img = Image::zeroed(752, 480);
    for (i, p) in img.pixels_mut().iter_mut().enumerate() {
        *p = ((i * 7) % 251) as u8;
    }
    img
}

/// Frame `n`.
pub fn frame(n: u64, template: &Image) -> FrameRecord {
    let mut img = template.clone();
    img.pixels_mut()[..8].copy_from_slice(&n.to_le_bytes());
    let x = (n % 700) as i32;
    let signal = (0..8).map(|k| (n >> k) & 1 == 1).collect();
    FrameRecord {
        frame: n,
        log_time_ns: BASE_NS + n * FRAME_NS,
        image: Some(img),
        words: vec![DetectionWord::new(x as u16, 240, true, false)],
        markers: vec![Pixel { x, y: 240 }],
        sun_points: if n % 10 == 0 {
            vec![Pixel { x: 5, y: 5 }]
        } else {
            Vec::new()
        },
        blinkers: Some(vec![BlinkerRecord {
            x,
            y: 240,
            id: (n % 7) as i32 - 1,
            signal,
            yaw: Some(n as f64 * 0.001),
            pitch: None,
            source: if n % 2 == 0 {
                BlinkerSource::Visible
            } else {
                BlinkerSource::Hough
            },
        }]),
        truth: Some(vec![EmitterRecord {
            id: 3,
            x: n as f64 + 0.5,
            y: 2.25,
            visible: n % 2 == 0,
        }]),
        status: (n % 60 == 0).then(|| StatusRecord {
            state: "running".into(),
            fps: 60.0,
            frames: n,
            ..Default::default()
        }),
    }
}
