// SPDX-License-Identifier: MIT OR Apache-2.0
//! The recorder thread end to end: what goes in comes out of the file, per channel.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

mod common;

use std::collections::BTreeMap;

use mcap::MessageStream;
use uvdar_record::{Compression, RecorderConfig, RecorderHandle, RecorderState, StopReason};

fn counts(bytes: &[u8]) -> BTreeMap<String, u64> {
    let mut m = BTreeMap::new();
    for msg in MessageStream::new(bytes).expect("valid mcap") {
        let msg = msg.expect("message");
        *m.entry(msg.channel.topic.clone()).or_insert(0) += 1;
    }
    m
}

#[test]
fn handle_records_every_channel_and_finishes_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RecorderConfig::new(dir.path());
    cfg.writer.image_every = 3;
    cfg.free_space_floor = 0;
    cfg.queue_depth = 1000;
    let h = RecorderHandle::spawn(cfg, common::metadata()).expect("spawn");
    assert!(matches!(h.state(), RecorderState::Recording { .. }));
    for n in 0..120 {
        h.send(common::frame(n)).expect("queue has room");
    }
    let summary = h.stop().expect("stop");
    assert_eq!(summary.reason, StopReason::Requested);
    assert_eq!(
        (summary.frames, summary.images, summary.dropped),
        (120, 40, 0)
    );
    assert_eq!(summary.files.len(), 1);
    let bytes = std::fs::read(&summary.files[0]).expect("read");
    let c = counts(&bytes);
    assert_eq!(c["/camera/image"], 40);
    for t in [
        "/uvdar/annotations",
        "/uvdar/detections",
        "/uvdar/blinkers",
        "/twin/truth",
    ] {
        assert_eq!(c[t], 120, "{t}");
    }
    assert_eq!(c["/uvdar/status"], 2);
    common::keep(
        &summary.files[0],
        "handle_lz4",
        serde_json::json!({"frames": 120, "counts": c, "first_frame": 0}),
    );
}

#[test]
fn zstd_and_uncompressed_files_are_readable_too() {
    for (comp, name) in [(Compression::Zstd, "zstd"), (Compression::None, "none")] {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut cfg = RecorderConfig::new(dir.path());
        cfg.writer.compression = comp;
        cfg.writer.image_every = 1;
        cfg.free_space_floor = 0;
        cfg.queue_depth = 100;
        let h = RecorderHandle::spawn(cfg, common::metadata()).expect("spawn");
        for n in 0..30 {
            h.send(common::frame(n)).expect("room");
        }
        let s = h.stop().expect("stop");
        let bytes = std::fs::read(&s.files[0]).expect("read");
        let c = counts(&bytes);
        assert_eq!(c["/camera/image"], 30, "{name}");
        common::keep(
            &s.files[0],
            &format!("handle_{name}"),
            serde_json::json!({"frames": 30, "counts": c, "first_frame": 0}),
        );
    }
}

#[test]
fn rotation_by_duration_splits_into_readable_parts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RecorderConfig::new(dir.path());
    cfg.writer.image_every = 30;
    cfg.free_space_floor = 0;
    cfg.queue_depth = 1000;
    cfg.rotate_bytes = None;
    cfg.rotate_duration = Some(std::time::Duration::from_secs(1));
    let h = RecorderHandle::spawn(cfg, common::metadata()).expect("spawn");
    for n in 0..150 {
        h.send(common::frame(n)).expect("room");
    }
    let s = h.stop().expect("stop");
    // 150 frames at 60 FPS = 2.5 s of log time: parts of 1 s, 1 s and 0.5 s.
    assert_eq!(s.files.len(), 3, "{:?}", s.files);
    let mut frames = Vec::new();
    for (k, f) in s.files.iter().enumerate() {
        let name = f.file_name().and_then(|n| n.to_str()).expect("name");
        assert!(
            name.starts_with("uvdar-") && name.ends_with(&format!("-{k:03}.mcap")),
            "{name}"
        );
        let rec = uvdar_record::read::Recording::open(f).expect("part opens");
        let mut part = None;
        rec.scan(|ev| {
            if let uvdar_record::read::Event::Metadata { name: "uvdar", map } = ev {
                part = map.get("part").cloned();
            }
            Ok(())
        })
        .expect("part reads");
        assert_eq!(part, Some(k.to_string()));
        let info = uvdar_record::info::Info::of(&rec).expect("info");
        let want = if k < 2 {
            "rotated"
        } else {
            "stopped on request"
        };
        assert_eq!(info.ended.as_deref(), Some(want));
        let first = frames.len() as u64;
        common::keep(
            f,
            &format!("rotated_part{k}"),
            serde_json::json!({"first_frame": first}),
        );
        rec.frames(|fr| {
            frames.push(fr.number().expect("number"));
            Ok(())
        })
        .expect("frames");
    }
    assert_eq!(
        frames,
        (0..150).collect::<Vec<u64>>(),
        "every frame in exactly one part"
    );
}

#[test]
fn rotation_by_size_starts_a_new_file_past_the_limit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = RecorderConfig::new(dir.path());
    cfg.writer.image_every = 1;
    cfg.free_space_floor = 0;
    cfg.queue_depth = 1000;
    cfg.rotate_duration = None;
    cfg.rotate_bytes = Some(16 << 20);
    let h = RecorderHandle::spawn(cfg, common::metadata()).expect("spawn");
    for n in 0..120 {
        h.send(common::frame(n)).expect("room");
    }
    let s = h.stop().expect("stop");
    assert!(s.files.len() >= 2, "{:?}", s.files);
    for f in &s.files[..s.files.len() - 1] {
        let len = std::fs::metadata(f).expect("meta").len();
        // A file rotates at the first frame after the limit, flushed (size checked per frame).
        assert!(
            (16 << 20..(16 << 20) + (4 << 20)).contains(&len),
            "{} bytes",
            len
        );
    }
    assert_eq!(s.frames, 120);
}
