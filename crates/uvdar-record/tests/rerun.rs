// SPDX-License-Identifier: MIT OR Apache-2.0
//! `rerun` against a shared HT4D reference vector: a recording whose detections are the
//! vector's input stream, rerun with the vector's configuration, must carry exactly the
//! reference's results on `/uvdar/blinkers`.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

mod common;

use std::io::Cursor;
use std::path::{Path, PathBuf};

use serde_json::Value;
use uvdar_record::read::{Payload, Recording};
use uvdar_record::rerun::{rerun, RerunConfig};
use uvdar_record::{DetectionWord, FrameRecord, Pixel, RecordingWriter, Topic, WriterSettings};

/// Frames of the scene checked (the whole scene is covered by the ht4d crate's own tests).
const FRAMES: usize = 160;

fn scene() -> PathBuf {
    test_vectors::dir("ht4d/s02_moving3")
}

fn lines(path: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(path).expect("vector file");
    text.lines()
        .take(FRAMES)
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect()
}

/// A recording with the stream's points as markers (and words) and no blinkers.
fn recording_of_stream(stream: &[Value]) -> Vec<u8> {
    let settings = WriterSettings {
        sync_on_flush: false,
        ..WriterSettings::default()
    };
    let mut w = RecordingWriter::new(Cursor::new(Vec::new()), &settings, &common::metadata())
        .expect("writer");
    for (n, line) in stream.iter().enumerate() {
        let t = line["t"].as_f64().expect("t");
        let markers: Vec<Pixel> = line["points"]
            .as_array()
            .expect("points")
            .iter()
            .map(|p| Pixel {
                x: p[0].as_i64().expect("x") as i32,
                y: p[1].as_i64().expect("y") as i32,
            })
            .collect();
        let mut rec = FrameRecord {
            frame: n as u64,
            log_time_ns: (t * 1e9).round() as u64,
            words: markers
                .iter()
                .map(|p| DetectionWord::new(p.x as u16, p.y as u16, true, false))
                .collect(),
            markers,
            ..Default::default()
        };
        w.write_frame(&mut rec, 0, "").expect("frame");
    }
    w.finish().expect("finish").into_inner()
}

#[test]
fn rerun_reproduces_the_reference_results() {
    let dir = scene();
    let stream = lines(&dir.join("stream.jsonl"));
    let expected = lines(&dir.join("expected.jsonl"));
    let cfg_dir = tempfile::tempdir().expect("tempdir");
    let cfg_path = cfg_dir.path().join("rerun.toml");
    let seq = dir.join("sequences.txt");
    let toml = format!(
        "[tracker]\naccumulator_length = 14\npitch_steps = 16\nyaw_steps = 16\nmax_pixel_shift = 4\n\
         nullify_radius = 5\nreasonable_radius = 6\nallowed_ber_per_seq = 0\n\
         sequence_file = {:?}\n[recording]\nignored = true\n",
        seq.display().to_string()
    );
    std::fs::write(&cfg_path, toml).expect("config");
    let config = RerunConfig::load(&cfg_path).expect("valid config");
    let input =
        Recording::from_bytes(Path::new("in.mcap"), recording_of_stream(&stream)).expect("in");
    let mut out = Cursor::new(Vec::new());
    let report = rerun(&input, &config, &mut out).expect("rerun");
    assert_eq!(
        (report.frames, report.computations),
        (FRAMES as u64, FRAMES as u64)
    );
    let output = Recording::from_bytes(Path::new("out.mcap"), out.into_inner()).expect("out");
    let kept = cfg_dir.path().join("rerun.mcap");
    std::fs::write(&kept, output.bytes()).expect("write");
    common::keep(
        &kept,
        "rerun_s02",
        serde_json::json!({"frames": FRAMES, "first_frame": 0, "blinkers_every_frame": true}),
    );
    let mut k = 0;
    let mut matched = 0;
    output
        .scan(|ev| {
            let uvdar_record::read::Event::Message {
                topic: Topic::Blinkers,
                sequence,
                data,
                ..
            } = ev
            else {
                return Ok(());
            };
            let Payload::Blinkers(b) = output.decode(Topic::Blinkers, sequence, data)? else {
                unreachable!("blinkers topic decodes to blinkers")
            };
            let want = expected[k]["results"].as_array().expect("results");
            assert_eq!(b.blinkers.len(), want.len(), "frame {k}: result count");
            for (got, want) in b.blinkers.iter().zip(want) {
                assert_eq!(
                    i64::from(got.x),
                    want["x"].as_i64().expect("x"),
                    "frame {k}"
                );
                assert_eq!(
                    i64::from(got.y),
                    want["y"].as_i64().expect("y"),
                    "frame {k}"
                );
                assert_eq!(
                    i64::from(got.id),
                    want["id"].as_i64().expect("id"),
                    "frame {k}"
                );
                assert_eq!(
                    got.signal,
                    want["signal"].as_str().expect("signal"),
                    "frame {k}"
                );
                assert_eq!(got.source, want["src"].as_str().expect("src"), "frame {k}");
                matched += usize::from(got.id >= 0);
            }
            k += 1;
            Ok(())
        })
        .expect("output reads");
    assert_eq!(k, FRAMES);
    assert!(matched > 0, "the scene identifies its emitters");
}

#[test]
fn bad_rerun_configs_are_refused_with_the_file_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("c.toml");
    for (text, want) in [
        ("[tracker\n", "c.toml"),
        ("[other]\n", "missing [tracker]"),
        ("[tracker]\nsequence_file = \"nope.txt\"\n", "nope.txt"),
        ("[tracker]\nsequence_file = \"s.txt\"\nbogus = 1\n", "bogus"),
        (
            "[tracker]\nsequence_file = \"s.txt\"\npitch_steps = 0\n",
            "pitch_steps",
        ),
    ] {
        std::fs::write(dir.path().join("s.txt"), "1,0,1,1\n").expect("seq");
        std::fs::write(&p, text).expect("write");
        let err = RerunConfig::load(&p).expect_err(text);
        let message = error_report::chain(&err);
        assert!(message.contains(want), "{text:?}: {message}");
    }
}
