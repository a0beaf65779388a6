// SPDX-License-Identifier: MIT OR Apache-2.0
//! The generated Hough masks against the reference dumps in `vectors/ht4d/masks/`.
// Integration-test crates are test-only by construction.
#![allow(clippy::tests_outside_test_module)]

mod common;

use std::io::Read;

use ht4d::mask::Masks;
use ht4d::tables::Tables;
use ht4d::{Config, Params};

/// One layer's `(dx, dy, z)` entries.
type Layer = Vec<(i16, i16, u8)>;

/// Parse a dump: per layer, the sorted `(dx, dy, z)` entries, plus the header comment values.
fn read_dump(name: &str) -> (String, Vec<Layer>) {
    let path = common::vectors_dir().join("masks").join(name);
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(&path).expect("mask dump"))
        .read_to_string(&mut text)
        .unwrap();
    let mut header = String::new();
    let mut layers: Vec<Layer> = Vec::new();
    let mut remaining = 0usize;
    for line in text.lines() {
        if let Some(c) = line.strip_prefix('#') {
            header.push_str(c);
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        if f[0] == "layer" {
            assert_eq!(remaining, 0, "short layer before {line}");
            assert_eq!(f[1].parse::<usize>().unwrap(), layers.len());
            remaining = f[2].parse().unwrap();
            layers.push(Vec::with_capacity(remaining));
        } else {
            let e = (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            );
            layers.last_mut().unwrap().push(e);
            remaining -= 1;
        }
    }
    assert_eq!(remaining, 0);
    (header, layers)
}

fn check(p: Params, seq_len: usize, dump: &str) {
    let config = Config::new(p, vec![vec![false; seq_len]]).unwrap();
    let tables = Tables::new(&config);
    let masks = Masks::new(&config, &tables);
    let (header, want) = read_dump(dump);
    let expect_header = format!(
        "frame_scale {} mask_width {} hough_thresh {}",
        config.frame_scale(),
        tables.mask_width,
        config.hough_thresh()
    );
    assert!(
        header.contains(&expect_header),
        "{header:?} lacks {expect_header:?}"
    );
    assert_eq!(masks.len(), want.len());
    for (t, want_layer) in want.iter().enumerate() {
        let mut got: Vec<(i16, i16, u8)> =
            masks.layer(t).iter().map(|e| (e.dx, e.dy, e.z)).collect();
        got.sort_unstable();
        assert_eq!(got.len(), want_layer.len(), "layer {t} size");
        assert!(got == *want_layer, "layer {t} entries differ");
    }
}

#[test]
fn fpga_masks_match_the_dump() {
    check(Params::default(), 14, "masks_acc14_p16_y16_mps4.txt.gz");
}

#[test]
fn default_masks_match_the_dump() {
    let p = Params {
        accumulator_length: 23,
        yaw_steps: 8,
        max_pixel_shift: 1,
        ..Params::default()
    };
    check(p, 24, "masks_acc23_p16_y8_mps1.txt.gz");
}
