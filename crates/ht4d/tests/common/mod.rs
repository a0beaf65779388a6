// SPDX-License-Identifier: MIT OR Apache-2.0
//! Shared helpers of the integration tests: load a shared vector scene, replay it through an
//! engine and compare every line with `expected.jsonl`.
#![allow(dead_code, missing_docs)]

use std::path::PathBuf;

use ht4d::{
    parse_sequences, seconds_to_ns, Config, Engine, Params, Point, SequenceFormat, TimingFeeder,
};
use serde_json::Value;

/// `$UVDAR_VECTORS/ht4d` or the repository's copy (`crates/test-vectors/data/ht4d`).
pub fn vectors_dir() -> PathBuf {
    test_vectors::dir("ht4d")
}

pub const SCENES: [&str; 8] = [
    "s01_static_single",
    "s02_moving3",
    "s03_dropout10",
    "s04_reflections",
    "s05_enter_leave",
    "s06_stress30",
    "s07_default_params",
    "s08_frame_gaps",
];

pub struct Scene {
    pub name: String,
    pub config: Config,
    pub emulate_timing: bool,
    /// (t seconds, points)
    pub stream: Vec<(f64, Vec<Point>)>,
    pub expected: Vec<Value>,
}

fn u(v: &Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or_else(|| panic!("config key {k}"))
}

pub fn load_scene(name: &str) -> Scene {
    let dir = vectors_dir().join(name);
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).expect(f);
    let c: Value = serde_json::from_str(&read("config.json")).unwrap();
    let params = Params {
        accumulator_length: u(&c, "accumulator_length") as usize,
        pitch_steps: u(&c, "pitch_steps") as usize,
        yaw_steps: u(&c, "yaw_steps") as usize,
        max_pixel_shift: u(&c, "max_pixel_shift") as u32,
        nullify_radius: u(&c, "nullify_radius") as u32,
        reasonable_radius: u(&c, "reasonable_radius") as u32,
        allowed_ber_per_seq: u(&c, "allowed_BER_per_seq") as u32,
        image_width: u(&c, "image_width") as u32,
        image_height: u(&c, "image_height") as u32,
        constructor_framerate: c["constructor_framerate"].as_f64().unwrap(),
    };
    let format = SequenceFormat {
        manchester: c["manchester_code"].as_bool().unwrap(),
        strict: false,
    };
    let sequences = parse_sequences(&read("sequences.txt"), format).unwrap();
    let config = Config::new(params, sequences).unwrap();
    let stream = read("stream.jsonl")
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).unwrap();
            let pts = v["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| Point::new(p[0].as_i64().unwrap() as i32, p[1].as_i64().unwrap() as i32))
                .collect();
            (v["t"].as_f64().unwrap(), pts)
        })
        .collect();
    let expected = read("expected.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    Scene {
        name: name.into(),
        config,
        emulate_timing: c["emulate_timing"].as_bool().unwrap(),
        stream,
        expected,
    }
}

fn opt_f64(v: &Value) -> Option<f64> {
    if v.is_null() {
        None
    } else {
        Some(v.as_f64().unwrap())
    }
}

/// Replay the first `max_frames` lines of `scene` through `engine`, comparing every must-match
/// field and (if `diag`) the diagnostics. Returns the number of lines compared.
pub fn replay<E: Engine>(engine: &mut E, scene: &Scene, max_frames: usize, diag: bool) -> usize {
    let mut feeder = TimingFeeder::new();
    let mut n = 0;
    for (k, ((t, pts), exp)) in scene
        .stream
        .iter()
        .zip(&scene.expected)
        .enumerate()
        .take(max_frames)
    {
        let ctx = format!("{} frame {k}", scene.name);
        let gaps = if scene.emulate_timing {
            feeder.on_message(seconds_to_ns(*t).unwrap())
        } else {
            0
        };
        assert_eq!(
            gaps,
            exp["empty_frames_inserted"].as_u64().unwrap(),
            "{ctx}: gaps"
        );
        engine.insert_empty_frames(gaps);
        engine.insert_frame(pts).unwrap();
        let res = engine.compute();
        assert_eq!(
            res.diag.acc_size as u64,
            exp["acc_size"].as_u64().unwrap(),
            "{ctx}: acc_size"
        );
        assert_eq!(
            res.diag.expected_matches as u64,
            exp["expected_matches"].as_u64().unwrap(),
            "{ctx}: expected_matches"
        );
        let er = exp["results"].as_array().unwrap();
        assert_eq!(res.tracks.len(), er.len(), "{ctx}: result count");
        for (i, (tr, e)) in res.tracks.iter().zip(er).enumerate() {
            let c = format!("{ctx} result {i}");
            assert_eq!(i64::from(tr.x), e["x"].as_i64().unwrap(), "{c}: x");
            assert_eq!(i64::from(tr.y), e["y"].as_i64().unwrap(), "{c}: y");
            assert_eq!(tr.id_raw(), e["id"].as_i64().unwrap(), "{c}: id");
            assert_eq!(tr.source.as_str(), e["src"].as_str().unwrap(), "{c}: src");
            assert_eq!(
                tr.signal.to_string(),
                e["signal"].as_str().unwrap(),
                "{c}: signal"
            );
            let culled = e
                .get("all_culled")
                .and_then(Value::as_bool)
                .unwrap_or(false);
            assert_eq!(tr.all_culled, culled, "{c}: all_culled");
            assert_eq!(tr.yaw, opt_f64(&e["yaw"]), "{c}: yaw");
            assert_eq!(tr.pitch, opt_f64(&e["pitch"]), "{c}: pitch");
            assert_eq!(
                u64::from(tr.index),
                e["index"].as_u64().unwrap(),
                "{c}: index"
            );
            assert_eq!(
                tr.peak_value.map(u64::from),
                e.get("peak_value").and_then(Value::as_u64),
                "{c}: peak"
            );
        }
        if diag {
            let d = &exp["diag"];
            let f = res.diag.flat.expect("flat stats enabled");
            assert_eq!(f.touched, d["touched"].as_u64().unwrap(), "{ctx}: touched");
            assert_eq!(
                f.maxima_sum,
                d["maxima_sum"].as_u64().unwrap(),
                "{ctx}: maxima_sum"
            );
            assert_eq!(
                u64::from(f.maxima_max),
                d["maxima_max"].as_u64().unwrap(),
                "{ctx}: maxima_max"
            );
            assert_eq!(
                format!("{:016x}", f.flat_hash),
                d["flat_hash"].as_str().unwrap(),
                "{ctx}: hash"
            );
        }
        n += 1;
    }
    n
}
