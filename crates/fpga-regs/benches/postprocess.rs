// SPDX-License-Identifier: MIT OR Apache-2.0
//! Per-slot time of the daemon's detection post-processing with the default parameters.
//!
//! `cargo bench -p fpga-regs --bench postprocess` prints the median and 90th percentile of one
//! `process_into` call for three synthetic slots: a typical frame (20 LEDs, each reported as 3
//! nearby marker words), a sun frame (the same plus a 5000-pixel sun disc) and the worst case
//! the limits allow (256 distinct clusters against 6000 sun words).

use std::time::Instant;

use fpga_regs::detection::Detection;
use fpga_regs::postprocess::{PostConfig, PostOutput, PostProcessor};

fn leds(n: u16) -> Vec<u32> {
    (0..n)
        .flat_map(|i| {
            let (x, y) = (20 + (i % 16) * 45, 20 + (i / 16) * 40);
            [(x, y), (x + 1, y), (x, y + 2)]
        })
        .map(|(x, y)| Detection::marker(x, y).encode().expect("in range"))
        .collect()
}

fn sun(n: usize, cx: u16, cy: u16) -> Vec<u32> {
    let side = (n as f64).sqrt().ceil() as u16;
    (0..n)
        .map(|k| {
            let (dx, dy) = (k as u16 % side, k as u16 / side);
            Detection::sun(cx - side / 2 + dx, cy - side / 2 + dy)
                .encode()
                .expect("in range")
        })
        .collect()
}

fn bench(name: &str, words: &[u32]) {
    let mut pp = PostProcessor::new(PostConfig::default()).expect("default config");
    let mut out = PostOutput::default();
    for _ in 0..10 {
        pp.process_into(words, &mut out);
    }
    let mut t: Vec<f64> = (0..200)
        .map(|_| {
            let s = Instant::now();
            pp.process_into(words, &mut out);
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    println!(
        "{name:<22} {:>6} words {:>9.4} ms median {:>9.4} ms p90  -> {} markers, {} sun points",
        words.len(),
        t[t.len() / 2],
        t[t.len() * 9 / 10],
        out.markers.len(),
        out.sun_points.len()
    );
}

fn main() {
    println!("fpga-regs post-processing per slot (defaults: merge 5 px, sun 8 px, 30 markers)");
    let mut typical = leds(20);
    typical.push(0);
    bench("typical (20 LEDs x3)", &typical);
    let mut sunny = leds(20);
    sunny.extend(sun(5000, 600, 400));
    sunny.push(0);
    bench("sun disc (5000 px)", &sunny);
    let mut worst: Vec<u32> = (0..256u16)
        .map(|i| {
            Detection::marker(10 + (i % 32) * 20, 10 + (i / 32) * 20)
                .encode()
                .expect("ok")
        })
        .collect();
    worst.extend(sun(6000, 500, 380));
    worst.push(0);
    bench("worst (256 cl., 6000 sun)", &worst);
}
