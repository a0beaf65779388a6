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
