// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps review …` at the process boundary: outputs, files written and exit codes.
#![allow(clippy::tests_outside_test_module)] // an integration-test crate is all test code

use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use uvdar_record::{
    BlinkerRecord, BlinkerSource, DetectionWord, FrameRecord, Image, Pixel, RecordingMetadata,
    RecordingWriter, WriterSettings, FRAME_HEIGHT, FRAME_WIDTH,
};

const FRAMES: u64 = 40;

fn uvdar(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uvdar-hps"))
        .args(args)
        .output()
        .expect("runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A recording: grey frames with one marker at (100 + n, 200); blinker id 2 on frames 10..30.
fn make(dir: &Path) -> PathBuf {
    let settings = WriterSettings {
        sync_on_flush: false,
        image_every: 2,
        ..Default::default()
    };
    let meta = RecordingMetadata {
        daemon_version: "test".into(),
        ..Default::default()
    };
    let mut w = RecordingWriter::new(Cursor::new(Vec::new()), &settings, &meta).expect("writer");
    for n in 0..FRAMES {
        let mut img = Image::zeroed(FRAME_WIDTH, FRAME_HEIGHT);
        img.pixels_mut().fill(40);
        let m = Pixel {
            x: 100 + n as i32,
            y: 200,
        };
        let blinkers = (10..30).contains(&n).then(|| {
            vec![BlinkerRecord {
                x: m.x,
                y: m.y,
                id: 2,
                signal: vec![true, false, true],
                yaw: Some(0.1),
                pitch: Some(0.0),
                source: BlinkerSource::Visible,
            }]
        });
        let mut rec = FrameRecord {
            frame: n,
            log_time_ns: 1_000_000_000 + n * 16_666_667,
            image: Some(img),
            words: vec![DetectionWord::new(m.x as u16, 200, true, false)],
            markers: vec![m],
            blinkers,
            ..Default::default()
        };
        w.write_frame(&mut rec, 0, "").expect("frame");
    }
    let path = dir.join("rec.mcap");
    std::fs::write(&path, w.finish().expect("finish").into_inner()).expect("write");
    path
}

#[test]
fn info_reports_counts_ids_and_tracks() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = make(dir.path());
    let o = uvdar(&["review", "info", f.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("frames     40"), "{t}");
    assert!(t.contains("ids seen   2"), "{t}");
    assert!(
        t.contains("/camera/image") && t.contains("foxglove.RawImage"),
        "{t}"
    );
    let o = uvdar(&["review", "info", "--json", f.to_str().expect("utf-8")]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["frames"], 40);
    assert_eq!(v["channels"]["/camera/image"], 20);
    assert_eq!(v["tracks"]["2"]["frames"], 20);
    assert_eq!(v["tracks"]["2"]["longest_run"], 20);
    assert!((v["duration_s"].as_f64().expect("f64") - 39.0 / 60.0).abs() < 1e-3);
}

#[test]
fn export_writes_annotated_pngs_and_sheet_a_grid() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = make(dir.path());
    let out = dir.path().join("png");
    let o = uvdar(&[
        "review",
        "export",
        f.to_str().expect("p"),
        "--png",
        out.to_str().expect("p"),
        "--every",
        "5",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    // Images on even frames (every 2nd kept); every 5th of those: frames 0, 10, 20, 30.
    assert_eq!(
        names,
        [
            "frame_000000.png",
            "frame_000010.png",
            "frame_000020.png",
            "frame_000030.png"
        ]
    );
    let img = image::open(out.join("frame_000020.png"))
        .expect("png")
        .to_rgb8();
    assert_eq!(img.dimensions(), (752, 480));
    assert_eq!(img.get_pixel(120 + 4, 200).0, [50, 255, 50], "marker ring");
    assert_eq!(
        img.get_pixel(300, 300).0,
        [40, 40, 40],
        "background untouched"
    );
    let sheet = dir.path().join("sheet.png");
    let o = uvdar(&[
        "review",
        "sheet",
        f.to_str().expect("p"),
        sheet.to_str().expect("p"),
        "--count",
        "6",
        "--columns",
        "3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let s = image::open(&sheet).expect("png");
    assert_eq!(
        (s.width(), s.height()),
        (3 * (376 + 4) + 4, 2 * (240 + 4) + 4)
    );
}

#[test]
fn recover_repairs_a_cut_file_that_info_refuses() {
    let dir = tempfile::tempdir().expect("tempdir");
    let f = make(dir.path());
    let bytes = std::fs::read(&f).expect("read");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 4]).expect("write");
    let o = uvdar(&["review", "info", cut.to_str().expect("p")]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("review recover"), "{}", text(&o));
    let fixed = dir.path().join("fixed.mcap");
    let o = uvdar(&[
        "review",
        "recover",
        cut.to_str().expect("p"),
        fixed.to_str().expect("p"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("dropped the last"), "{}", text(&o));
    let o = uvdar(&["review", "info", "--json", fixed.to_str().expect("p")]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(v["frames"].as_u64().expect("n") > 0);
}

#[test]
fn foreign_and_missing_files_give_clear_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let png = dir.path().join("x.png");
    image::RgbImage::new(4, 4).save(&png).expect("png");
    for sub in ["info", "export", "sheet", "recover"] {
        let mut args = vec!["review", sub, png.to_str().expect("p")];
        let out = dir.path().join("out");
        match sub {
            "export" => args.extend(["--png", out.to_str().expect("p")]),
            "sheet" | "recover" => args.push(out.to_str().expect("p")),
            _ => {}
        }
        let o = uvdar(&args);
        assert_eq!(o.status.code(), Some(3), "{sub}: {}", text(&o));
        assert!(text(&o).contains("not an mcap file"), "{sub}: {}", text(&o));
    }
    let o = uvdar(&[
        "review",
        "info",
        dir.path().join("missing.mcap").to_str().expect("p"),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let o = uvdar(&["review", "export", "x.mcap", "--png", "d", "--every", "0"]);
    assert_eq!(o.status.code(), Some(2), "usage error: {}", text(&o));
}
