// SPDX-License-Identifier: MIT OR Apache-2.0
//! Crash safety: a recording cut at any byte recovers every complete chunk before the cut.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

mod common;

use std::io::Cursor;
use std::path::Path;
use std::time::Duration;

use mcap::read::Summary;
use uvdar_record::read::{Event, Recording};
use uvdar_record::recover::recover;
use uvdar_record::{RecordingWriter, WriterSettings};

type Msg = (String, u64, Vec<u8>);

/// A finished recording of `frames` frames, chunks closed by size (1 MiB) and by a 250 ms
/// log-time flush interval.
fn recording(frames: u64) -> Vec<u8> {
    recording_with(frames, WriterSettings::default().chunk_crcs)
}

fn recording_with(frames: u64, chunk_crcs: bool) -> Vec<u8> {
    let settings = WriterSettings {
        chunk_crcs,
        chunk_size: 1 << 20,
        flush_interval: Duration::from_millis(250),
        image_every: 4,
        sync_on_flush: false,
        ..WriterSettings::default()
    };
    let mut w = RecordingWriter::new(Cursor::new(Vec::new()), &settings, &common::metadata())
        .expect("writer");
    for n in 0..frames {
        w.write_frame(&mut common::frame(n), 0, "").expect("frame");
    }
    w.finish().expect("finish").into_inner()
}

fn messages(rec: &Recording) -> Vec<Msg> {
    let mut out = Vec::new();
    rec.scan(|ev| {
        if let Event::Message {
            topic,
            log_time,
            data,
            ..
        } = ev
        {
            out.push((topic.name().to_owned(), log_time, data.to_vec()));
        }
        Ok(())
    })
    .expect("scan");
    out
}

/// Per chunk of the original (from its chunk index, independently of the recovery code's own
/// walk): where it ends and how many messages it holds.
fn chunk_ends(original: &[u8], summary: &Summary) -> Vec<(u64, usize)> {
    summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let n = summary.stream_chunk(original, ci).expect("chunk").count();
            (ci.chunk_start_offset + ci.chunk_length, n)
        })
        .collect()
}

/// How many messages lie in chunks wholly before `cut`.
fn expected_before(chunks: &[(u64, usize)], cut: u64) -> usize {
    chunks
        .iter()
        .take_while(|(end, _)| *end <= cut)
        .map(|(_, n)| n)
        .sum()
}

#[test]
fn cut_at_many_offsets_recovers_every_complete_chunk() {
    cut_at_many_offsets(recording_with(90, true));
}

/// `chunk_crcs = false` (the lever when the board's CPU is short): a torn chunk is still found
/// (its placeholder header's length runs past the end of the file), so the recovery is the same.
#[test]
fn cut_at_many_offsets_without_chunk_crcs_recovers_every_complete_chunk() {
    let original = recording_with(90, false);
    let crcs: Vec<u32> = mcap::read::LinearReader::new(&original)
        .expect("reader")
        .filter_map(|r| match r.expect("record") {
            mcap::records::Record::Chunk { header, .. } => Some(header.uncompressed_crc),
            _ => None,
        })
        .collect();
    assert!(
        crcs.len() >= 5 && crcs.iter().all(|&c| c == 0),
        "chunks without CRCs: {crcs:?}"
    );
    cut_at_many_offsets(original);
}

fn cut_at_many_offsets(original: Vec<u8>) {
    let summary = Summary::read(&original)
        .expect("summary")
        .expect("has summary");
    assert!(summary.chunk_indexes.len() >= 5, "want several chunks");
    let len = original.len() as u64;
    // Evenly spread cuts plus the bytes around every chunk boundary.
    let mut cuts: Vec<u64> = (1..41).map(|k| len * k / 41).collect();
    for ci in &summary.chunk_indexes {
        let end = ci.chunk_start_offset + ci.chunk_length;
        cuts.extend([end - 1, end, end + 1, ci.chunk_start_offset + 20]);
    }
    cuts.extend([8, 9, 30, len - 1, len]);
    let all = messages(&Recording::from_bytes(Path::new("orig"), original.clone()).expect("open"));
    let chunks = chunk_ends(&original, &summary);
    for cut in cuts {
        let broken = &original[..cut as usize];
        let mut fixed = Cursor::new(Vec::new());
        let report = recover(Path::new("cut"), broken, &mut fixed).expect("recover");
        let fixed = fixed.into_inner();
        let rec = Recording::from_bytes(Path::new("fixed"), fixed).expect("valid mcap");
        let got = if report.messages == 0 {
            Vec::new()
        } else {
            messages(&rec)
        };
        let want = expected_before(&chunks, cut);
        assert_eq!(
            got.len(),
            want,
            "cut at {cut}: messages of the complete chunks before it"
        );
        assert!(
            got[..] == all[..want],
            "cut at {cut}: recovered messages are not the prefix"
        );
        assert_eq!(report.messages as usize, got.len());
        assert!(report.good_bytes <= cut);
        if cut == len {
            assert!(
                report.clean && got.len() == all.len(),
                "the whole file is kept"
            );
        }
    }
}

#[test]
fn recovered_file_keeps_metadata_and_frames_in_order() {
    let original = recording(60);
    let cut = original.len() * 2 / 3;
    let mut fixed = Cursor::new(Vec::new());
    let report = recover(Path::new("cut"), &original[..cut], &mut fixed).expect("recover");
    assert!(!report.clean && report.stopped_because.is_some());
    assert_eq!(report.metadata, 1, "the start-of-file uvdar record");
    let rec = Recording::from_bytes(Path::new("fixed"), fixed.into_inner()).expect("valid");
    let mut seeds = Vec::new();
    let mut numbers = Vec::new();
    rec.scan(|ev| {
        if let Event::Metadata { name: "uvdar", map } = ev {
            seeds.push(map.get("scene_seed").cloned());
        }
        Ok(())
    })
    .expect("scan");
    rec.frames(|f| {
        numbers.push(f.number().expect("frame number"));
        Ok(())
    })
    .expect("frames");
    assert_eq!(seeds, [Some("7".to_owned())]);
    assert!(!numbers.is_empty());
    let expect: Vec<u64> = (0..numbers.len() as u64).collect();
    assert_eq!(numbers, expect, "frames are a gap-free prefix");
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("recovered.mcap");
    std::fs::write(&p, rec.bytes()).expect("write");
    common::keep(
        &p,
        "recovered_cut",
        serde_json::json!({"frames_at_least": 1, "first_frame": 0}),
    );
}

#[test]
fn garbage_and_foreign_files_are_refused_with_errors() {
    let mut out = Cursor::new(Vec::new());
    assert!(recover(Path::new("junk"), b"hello world, not mcap", &mut out).is_err());
    assert!(Recording::from_bytes(Path::new("junk"), b"junk".to_vec()).is_err());
    // A valid MCAP file without any of our channels.
    let mut w = mcap::Writer::new(Cursor::new(Vec::new())).expect("writer");
    let ch = w
        .add_channel(0, "/other", "json", &Default::default())
        .expect("channel");
    let header = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 1,
        log_time: 1,
        publish_time: 1,
    };
    w.write_to_known_channel(&header, b"{}").expect("write");
    w.finish().expect("finish");
    let bytes = w.into_inner().into_inner();
    let rec = Recording::from_bytes(Path::new("other.mcap"), bytes).expect("is mcap");
    let err = rec.scan(|_| Ok(())).expect_err("foreign");
    assert!(err.to_string().contains("not a uvdar recording"), "{err}");
    // A truncated recording read directly (without recover) is reported as damaged.
    let original = recording(20);
    let cut = Recording::from_bytes(
        Path::new("cut.mcap"),
        original[..original.len() / 2].to_vec(),
    )
    .expect("magic present");
    let err = cut.frames(|_| Ok(())).expect_err("damaged");
    assert!(err.to_string().contains("review recover"), "{err}");
}

#[test]
fn corrupted_bytes_give_errors_or_partial_recoveries_never_panics() {
    let original = recording(12);
    let mut s: u64 = 0x2545_f491_4f6c_dd1d;
    for round in 0..150 {
        let mut bytes = original.clone();
        for _ in 0..1 + round % 4 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let at = (s % bytes.len() as u64) as usize;
            bytes[at] ^= 1 << (s >> 60 & 7);
        }
        let mut fixed = Cursor::new(Vec::new());
        if recover(Path::new("bad"), &bytes, &mut fixed).is_ok() {
            let rec = Recording::from_bytes(Path::new("fixed"), fixed.into_inner()).expect("mcap");
            // Whatever was salvaged reads back (or is reported as foreign when nothing was).
            let _ = rec.frames(|_| Ok(()));
        }
        if let Ok(rec) = Recording::from_bytes(Path::new("bad"), bytes) {
            let _ = rec.frames(|_| Ok(()));
            let _ = uvdar_record::info::Info::of(&rec);
        }
    }
}
