// SPDX-License-Identifier: MIT OR Apache-2.0
//! Prints program sizes of the generators and the interpreter's copy throughput.
//!
//! `cargo run --release -p dma330 --example figures`

use std::time::Instant;

use dma330::gen::{self, CopyOptions, FRAME_BYTES};
use dma330::interp::{self, Config, Memory, Stop, VecMemory};

const BASE: u32 = 0x3000_0000;

fn main() {
    let opts = CopyOptions {
        event: Some(dma330::Event::new(0).expect("figures")),
        ..CopyOptions::default()
    };
    let cases = [
        ("frame 752x480, aligned", 0u32, 0u32, FRAME_BYTES),
        ("1 MiB, aligned", 0, 0, 1 << 20),
        ("1 MiB, src+1 dst+3 (2-byte beats)", 1, 3, 1 << 20),
        ("1 MiB, src+1 dst+0 (byte beats)", 1, 0, 1 << 20),
        ("8 MiB, aligned", 0, 0, 8 << 20),
    ];
    println!(
        "{:<36} {:>10} {:>9} {:>12} {:>10}",
        "copy", "bytes", "program", "interp ms", "MiB/s"
    );
    for (name, so, doff, len) in cases {
        let (src, dst) = (BASE + 0x1000 + so, BASE + 0x1000 + 0x80_0000 + doff + 0x10);
        let code = gen::copy(src, dst, len, &opts).expect("figures");
        let mut mem = VecMemory::new(BASE, 0x200_0000);
        mem.write(BASE, &code).expect("figures");
        let t = Instant::now();
        let (_, stop, _) = interp::run_program(BASE, &Config::cyclone_v(), &mut mem);
        let secs = t.elapsed().as_secs_f64();
        assert_eq!(stop, Stop::Stopped, "{name}");
        let mib = f64::from(len) / (1 << 20) as f64;
        println!(
            "{name:<36} {len:>10} {:>8}B {:>12.2} {:>10.0}",
            code.len(),
            secs * 1e3,
            mib / secs
        );
    }
}
