// SPDX-License-Identifier: MIT OR Apache-2.0
//! SIGKILL during recording: the file left behind recovers to everything but the last flush
//! interval (1 s) of frames.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use uvdar_record::read::Recording;
use uvdar_record::recover::recover;
use uvdar_record::{RecorderConfig, RecorderHandle};

const CHILD_ENV: &str = "UVDAR_RECORD_CRASH_CHILD_DIR";

/// Not a test by itself: the process the parent test kills. It records at 60 FPS with the
/// default settings and prints `sent N` after each frame is queued.
#[test]
#[ignore = "run by sigkill_during_recording_loses_at_most_one_flush_interval"]
fn crash_child_records_until_killed() {
    let dir = std::env::var_os(CHILD_ENV).expect("run by the parent test");
    let mut cfg = RecorderConfig::new(PathBuf::from(dir));
    cfg.free_space_floor = 0;
    let h = RecorderHandle::spawn(cfg, common::metadata()).expect("spawn");
    let start = Instant::now();
    let mut out = std::io::stdout().lock();
    // Stops by itself after 30 s should the parent be gone.
    for n in 0..1800u64 {
        let due = start + Duration::from_nanos(n * common::PERIOD_NS);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        if h.send(common::frame(n)).is_ok() {
            writeln!(out, "sent {n}").expect("stdout");
            out.flush().expect("stdout");
        }
    }
}

#[test]
fn sigkill_during_recording_loses_at_most_one_flush_interval() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut child = Command::new(std::env::current_exe().expect("test binary"))
        .args([
            "--exact",
            "crash_child_records_until_killed",
            "--ignored",
            "--nocapture",
        ])
        .env(CHILD_ENV, dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn child");
    let stdout = child.stdout.take().expect("piped");
    let mut last_sent = None;
    for line in BufReader::new(stdout).lines() {
        let line = line.expect("line");
        if let Some(n) = line
            .strip_prefix("sent ")
            .and_then(|n| n.parse::<u64>().ok())
        {
            last_sent = Some(n);
            if n >= 200 {
                break;
            }
        }
    }
    // std's kill is SIGKILL: no destructor, no finish, no flush.
    child.kill().expect("SIGKILL");
    child.wait().expect("reap");
    let last_sent = last_sent.expect("child recorded");
    let file = only_mcap(dir.path());
    let broken = std::fs::read(&file).expect("read");
    let fixed_path = dir.path().join("fixed.mcap.out");
    let out = std::fs::File::create(&fixed_path).expect("create");
    let report = recover(&file, &broken, std::io::BufWriter::new(out)).expect("recover");
    assert!(!report.clean, "a killed writer leaves no data-end record");
    let rec = Recording::open(&fixed_path).expect("recovered file opens");
    let mut numbers = Vec::new();
    rec.frames(|f| {
        numbers.push(f.number().expect("number"));
        Ok(())
    })
    .expect("recovered file reads");
    let got = numbers.len() as u64;
    assert_eq!(numbers, (0..got).collect::<Vec<_>>(), "a gap-free prefix");
    // 60 FPS and a 1 s flush: at most ~60 frames since the last flush, plus scheduling slack.
    eprintln!("recovered {got} frames, last sent {last_sent}, {report:?}");
    assert!(
        got + 90 >= last_sent,
        "recovered {got} frames of {last_sent} sent"
    );
    common::keep(
        &fixed_path,
        "sigkill_recovered",
        serde_json::json!({"frames_at_least": last_sent.saturating_sub(90), "first_frame": 0}),
    );
}

fn only_mcap(dir: &Path) -> PathBuf {
    let files: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    files.into_iter().next().expect("one file")
}
