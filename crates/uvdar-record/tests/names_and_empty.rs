// SPDX-License-Identifier: MIT OR Apache-2.0
//! Recordings started within one second get distinct files and never overwrite one another; a
//! recording stopped before its first frame is a valid, empty recording (issue 17, items 10, 11).
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

mod common;

use uvdar_record::info::Info;
use uvdar_record::read::Recording;
use uvdar_record::{RecorderConfig, RecorderHandle};

fn config(dir: &std::path::Path) -> RecorderConfig {
    let mut cfg = RecorderConfig::new(dir);
    cfg.free_space_floor = 0;
    cfg.queue_depth = 100;
    cfg
}

#[test]
fn recordings_started_in_the_same_second_get_distinct_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut files = Vec::new();
    for n in 0..3 {
        let h = RecorderHandle::spawn(config(dir.path()), common::metadata()).expect("spawn");
        h.send(common::frame(n)).expect("queue");
        files.extend(h.stop().expect("stop").files);
    }
    let mut unique = files.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), 3, "{files:?}");
    // Every file still holds its own frame: nothing was truncated by a later start.
    for f in &files {
        let info = Info::of(&Recording::open(f).expect("open")).expect("info");
        assert_eq!(info.frames, 1, "{}", f.display());
    }
}

#[test]
fn an_existing_file_is_never_overwritten() {
    let dir = tempfile::tempdir().expect("tempdir");
    let h = RecorderHandle::spawn(config(dir.path()), common::metadata()).expect("spawn");
    let first = h.stop().expect("stop").files[0].clone();
    std::fs::write(&first, b"precious").expect("write");
    let h = RecorderHandle::spawn(config(dir.path()), common::metadata()).expect("spawn");
    let second = h.stop().expect("stop").files[0].clone();
    assert_ne!(first, second);
    assert_eq!(std::fs::read(&first).expect("read"), b"precious");
}

#[test]
fn a_recording_without_frames_is_valid_and_empty() {
    let dir = tempfile::tempdir().expect("tempdir");
    let h = RecorderHandle::spawn(config(dir.path()), common::metadata()).expect("spawn");
    let files = h.stop().expect("stop").files;
    let info = Info::of(&Recording::open(&files[0]).expect("open")).expect("an empty recording");
    assert_eq!(info.frames, 0);
    assert!(!info.metadata.is_empty(), "the uvdar metadata is there");
}
