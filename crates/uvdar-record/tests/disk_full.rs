// SPDX-License-Identifier: MIT OR Apache-2.0
//! A filling disk: the free-space floor stops recording cleanly, a hard ENOSPC stops it with
//! the reason in the state, and the daemon-facing handle keeps answering.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

mod common;

use std::io::{self, Cursor, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use uvdar_record::read::{Event, Recording};
use uvdar_record::recover::recover;
use uvdar_record::{
    DropReason, RecorderConfig, RecorderHandle, RecorderState, Sink, StopReason, Storage,
};

/// A file system with `quota` bytes: writes past it fail with ENOSPC.
#[derive(Clone)]
struct Quota {
    quota: u64,
    file: Arc<Mutex<Cursor<Vec<u8>>>>,
}

impl Quota {
    fn new(quota: u64) -> Self {
        Self {
            quota,
            file: Arc::new(Mutex::new(Cursor::new(Vec::new()))),
        }
    }
    fn bytes(&self) -> Vec<u8> {
        self.file
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get_ref()
            .clone()
    }
}

struct QuotaFile(Quota);

impl Write for QuotaFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let mut f = self.0.file.lock().unwrap_or_else(PoisonError::into_inner);
        let room = self.0.quota.saturating_sub(f.position()) as usize;
        if room == 0 {
            return Err(io::Error::from_raw_os_error(28)); // ENOSPC
        }
        f.write(&buf[..buf.len().min(room)])
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for QuotaFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.0
            .file
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .seek(pos)
    }
}

impl Storage for Quota {
    fn create(&mut self, _name: &str) -> io::Result<Box<dyn Sink>> {
        *self.file.lock().unwrap_or_else(PoisonError::into_inner) = Cursor::new(Vec::new());
        Ok(Box::new(QuotaFile(self.clone())))
    }
    fn free_bytes(&self) -> io::Result<u64> {
        let used = self
            .file
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get_ref()
            .len() as u64;
        Ok(self.quota.saturating_sub(used))
    }
    fn path_of(&self, name: &str) -> PathBuf {
        PathBuf::from("/quota").join(name)
    }
}

fn config() -> RecorderConfig {
    let mut cfg = RecorderConfig::new("/quota");
    cfg.writer.image_every = 1;
    cfg.writer.chunk_size = 1 << 20;
    cfg.writer.flush_interval = Duration::from_millis(100);
    cfg.queue_depth = 1000;
    cfg.rotate_bytes = None;
    cfg
}

/// Sends frames until the recorder refuses them as not recording; returns how many were taken.
fn feed_until_stopped(h: &RecorderHandle) -> u64 {
    for n in 0..2000u64 {
        match h.send(common::frame(n)) {
            Ok(()) => std::thread::sleep(Duration::from_millis(2)),
            Err(e) if e.reason == DropReason::NotRecording => return n,
            Err(e) => panic!("unexpected drop {e}"),
        }
    }
    panic!("the recorder never stopped");
}

#[test]
fn free_space_floor_stops_cleanly_with_a_complete_file() {
    let storage = Quota::new(24 << 20);
    let mut cfg = config();
    cfg.free_space_floor = 16 << 20;
    let h = RecorderHandle::spawn_with(cfg, storage.clone(), common::metadata()).expect("spawn");
    let taken = feed_until_stopped(&h);
    let RecorderState::Stopped { reason } = h.state() else {
        panic!("still recording")
    };
    assert!(
        matches!(reason, StopReason::FreeSpace { floor, .. } if floor == 16 << 20),
        "{reason:?}"
    );
    let summary = h.stop().expect("a floor stop is not an error");
    assert!(summary.frames > 0 && summary.frames <= taken);
    let bytes = storage.bytes();
    assert!(
        (bytes.len() as u64) < 24 << 20,
        "stopped before the disk was full"
    );
    // The file is complete (summary, footer): it reads without recovery and says why it ended.
    let rec = Recording::from_bytes(Path::new("floor.mcap"), bytes).expect("mcap");
    let mut end = None;
    let mut logs = 0;
    rec.scan(|ev| {
        match ev {
            Event::Metadata {
                name: "uvdar.recorder",
                map,
            } => end = map.get("end").cloned(),
            Event::Message {
                topic: uvdar_record::Topic::Log,
                ..
            } => logs += 1,
            _ => {}
        }
        Ok(())
    })
    .expect("complete file");
    assert!(end.is_some_and(|e| e.contains("below the floor")));
    assert_eq!(logs, 1, "the stop is logged on /log");
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("floor.mcap");
    std::fs::write(&p, rec.bytes()).expect("write");
    common::keep(
        &p,
        "free_space_floor",
        serde_json::json!({"frames": summary.frames, "first_frame": 0, "logs": 1}),
    );
}

#[test]
fn enospc_stops_recording_and_the_torn_file_recovers() {
    let storage = Quota::new(6 << 20);
    let mut cfg = config();
    cfg.free_space_floor = 0;
    let h = RecorderHandle::spawn_with(cfg, storage.clone(), common::metadata()).expect("spawn");
    feed_until_stopped(&h);
    let RecorderState::Stopped { reason } = h.state() else {
        panic!("still recording")
    };
    let StopReason::WriteFailed { message } = &reason else {
        panic!("{reason:?}")
    };
    assert!(message.contains("/quota/"), "names the file: {message}");
    // Further frames are refused without blocking or counting as queue drops.
    assert_eq!(
        h.send(common::frame(9999)).map_err(|e| e.reason),
        Err(DropReason::NotRecording)
    );
    assert_eq!(h.dropped(), 0);
    let summary = h.stop().expect("stop after failure reports a summary");
    assert_eq!(summary.reason, reason);
    let torn = storage.bytes();
    let mut fixed = Cursor::new(Vec::new());
    let report = recover(Path::new("torn"), &torn, &mut fixed).expect("recover");
    assert!(report.chunks >= 2 && report.messages > 0, "{report:?}");
    let rec = Recording::from_bytes(Path::new("fixed"), fixed.into_inner()).expect("valid");
    let mut n = 0u64;
    rec.frames(|f| {
        assert_eq!(f.number(), Some(n), "gap-free");
        n += 1;
        Ok(())
    })
    .expect("reads");
    assert!(n > 0 && n <= summary.frames);
}

#[test]
fn start_below_the_floor_is_refused() {
    let mut cfg = config();
    cfg.free_space_floor = 1 << 30;
    let err = RecorderHandle::spawn_with(cfg, Quota::new(1 << 20), common::metadata())
        .expect_err("refused");
    assert!(err.to_string().contains("below the floor"), "{err}");
}
