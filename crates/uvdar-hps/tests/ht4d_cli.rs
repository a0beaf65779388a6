// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps ht4d replay|bench` at the process boundary, against the shared vectors.
// Integration-test crates are test-only by construction.
#![allow(clippy::tests_outside_test_module)]

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn scene(name: &str) -> PathBuf {
    test_vectors::dir(&format!("ht4d/{name}"))
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uvdar-hps"))
        .args(args)
        .output()
        .expect("run uvdar-hps")
}

fn replay(dir: &std::path::Path, stream: &std::path::Path, extra: &[&str]) -> Output {
    let (c, s) = (dir.join("config.json"), dir.join("sequences.txt"));
    replay_files(&c, &s, stream, extra)
}

/// `ht4d replay` with an explicit config, sequence file and stream.
fn replay_files(
    config: &std::path::Path,
    sequences: &std::path::Path,
    stream: &std::path::Path,
    extra: &[&str],
) -> Output {
    let mut args = vec!["ht4d", "replay", "--config", config.to_str().unwrap()];
    args.extend(["--sequences", sequences.to_str().unwrap()]);
    args.extend(extra);
    args.push(stream.to_str().unwrap());
    run(&args)
}

fn parse_lines(text: &str) -> Vec<Value> {
    text.lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect()
}

fn replay_matches_expected(name: &str) {
    let dir = scene(name);
    let out = replay(&dir, &dir.join("stream.jsonl"), &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = parse_lines(&String::from_utf8(out.stdout).unwrap());
    let want = parse_lines(&std::fs::read_to_string(dir.join("expected.jsonl")).unwrap());
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g, w, "{name} line {}", k + 1);
    }
}

#[test]
fn replay_s01_static_single() {
    replay_matches_expected("s01_static_single");
}

#[test]
fn replay_s06_stress30_with_all_culled_case() {
    replay_matches_expected("s06_stress30");
}

#[test]
fn replay_s07_default_params() {
    replay_matches_expected("s07_default_params");
}

#[test]
fn replay_s08_frame_gaps() {
    replay_matches_expected("s08_frame_gaps");
}

#[test]
fn replay_reference_engine_prefix_is_byte_identical() {
    let dir = scene("s02_moving3");
    let out = replay(
        &dir,
        &dir.join("stream.jsonl"),
        &["--engine", "reference", "--frames", "20"],
    );
    assert!(out.status.success());
    let want = std::fs::read_to_string(dir.join("expected.jsonl")).unwrap();
    let want: Vec<&str> = want.lines().take(20).collect();
    assert_eq!(
        String::from_utf8(out.stdout)
            .unwrap()
            .lines()
            .collect::<Vec<_>>(),
        want
    );
}

fn tmp(name: &str, text: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("ht4d-cli-{}-{name}", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn malformed_stream_line_names_file_and_line() {
    let dir = scene("s01_static_single");
    let good = r#"{"t": 1000.0, "points": [[1, 2]]}"#;
    let bad = tmp(
        "bad.jsonl",
        &format!("{good}\n{good}\n{{\"t\": 1000.1, \"points\": [[1]]}}\n"),
    );
    let out = replay(&dir, &bad, &[]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{}:3:", bad.display())), "{err}");
    // The whole stream is validated before anything is printed.
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 0);
}

#[test]
fn point_outside_the_image_is_bad_data() {
    let dir = scene("s01_static_single");
    let bad = tmp("outside.jsonl", "{\"t\": 1000.0, \"points\": [[752, 0]]}\n");
    let out = replay(&dir, &bad, &[]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(":1:") && err.contains("outside"), "{err}");
}

#[test]
fn invalid_config_is_bad_data() {
    let dir = scene("s01_static_single");
    let cfg = tmp("cfg.json", "{\"pitch_steps\": 32}");
    let (s, st) = (dir.join("sequences.txt"), dir.join("stream.jsonl"));
    let out = replay_files(&cfg, &s, &st, &[]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("pitch_steps"));
    let cfg = tmp("cfg2.json", "{\n\"accumulator_length\": 14,\n\"typo\": 1}");
    let out = replay_files(&cfg, &s, &st, &[]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{}:3:", cfg.display())), "{err}");
}

#[test]
fn bad_sequence_file_names_the_line() {
    let dir = scene("s01_static_single");
    let seq = tmp("seq.txt", "0,1,1,0,1,0,0,1,1,0,1,0,0,1\n0,1\n");
    let (c, st) = (dir.join("config.json"), dir.join("stream.jsonl"));
    let out = replay_files(&c, &seq, &st, &[]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 2"));
}

#[test]
fn missing_stream_is_a_failure() {
    let dir = scene("s01_static_single");
    let out = replay(&dir, &dir.join("no-such-stream.jsonl"), &[]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn bench_json_last_line() {
    let dir = scene("s06_stress30");
    let (c, s, st) = (
        dir.join("config.json"),
        dir.join("sequences.txt"),
        dir.join("stream.jsonl"),
    );
    let out = run(&[
        "ht4d",
        "bench",
        "--engine",
        "fast",
        "--frames",
        "12",
        "--json",
        "--config",
        c.to_str().unwrap(),
        "--sequences",
        s.to_str().unwrap(),
        st.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let last: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    let keys: Vec<&str> = last
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut sorted = keys.clone();
    sorted.sort_unstable();
    assert_eq!(
        sorted,
        ["engine", "exact", "median_ms", "p99_ms", "peak_bytes"]
    );
    assert_eq!(last["engine"], "fast");
    assert_eq!(last["exact"], true);
    assert!(last["median_ms"].as_f64().unwrap() > 0.0);
    assert!(last["peak_bytes"].as_u64().unwrap() < 8 << 20);
}
