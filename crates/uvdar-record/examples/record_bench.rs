// SPDX-License-Identifier: MIT OR Apache-2.0
//! Recorder throughput on a typical twin scene: CPU per frame and bytes per second.
//!
//! ```text
//! cargo run --release -p uvdar-record --example record_bench -- [--frames N]
//!     [--compression lz4|zstd|none] [--lz4-acceleration A] [--no-crc] [--image-every K]
//!     [--dir DIR]
//! ```
//! Frames (three drones × three LEDs, reflections, sensor noise; fpga-twin's scene generator)
//! are rendered before timing starts; the timed part is `RecordingWriter::write_frame`
//! (protobuf encoding, chunk compression, CRCs, buffered writes to a file; no fsync, so the
//! figure is CPU, not the medium). With `--frames 0` only the setup runs: under qemu-arm with
//! the instruction-counting plugin, the difference between two runs gives instructions per frame
//! (see docs/performance.md).
#![allow(missing_docs)]

use std::path::PathBuf;
use std::time::Instant;

use fpga_twin::{Scene, SceneConfig, Sequences};
use uvdar_record::{
    BlinkerRecord, BlinkerSource, Compression, DetectionWord, EmitterRecord, FrameRecord, Image,
    Pixel, RecordingMetadata, RecordingWriter, StatusRecord, WriterSettings,
};

/// Our own 14-bit blink sequences for the bench scene (ids 0..8).
const SEQUENCES: &str = "1,1,1,0,1,0,0,1,0,1,1,0,0,0\n1,0,1,1,0,0,1,1,1,0,0,1,0,0\n\
1,1,0,0,1,0,1,0,0,0,1,1,1,0\n1,0,0,1,1,1,0,1,0,1,0,0,0,1\n0,1,1,1,0,1,1,0,0,0,1,0,1,0\n\
1,1,0,1,0,0,0,1,1,0,1,0,1,0\n0,1,0,1,1,0,1,1,0,1,0,0,1,1\n1,0,1,0,0,1,1,0,1,1,1,0,0,0\n\
0,0,1,1,0,1,0,1,1,1,0,1,0,0\n";

/// Distinct frames rendered (and cycled through); LZ4's 64 KiB window never spans two frames.
const DISTINCT: u64 = 120;

struct Args {
    frames: u64,
    compression: Compression,
    lz4_acceleration: u32,
    chunk_crcs: bool,
    image_every: u32,
    dir: PathBuf,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        frames: 600,
        compression: Compression::Lz4,
        lz4_acceleration: 1,
        chunk_crcs: true,
        image_every: 1,
        dir: std::env::temp_dir(),
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--frames" => a.frames = value()?.parse().map_err(|e| format!("--frames: {e}"))?,
            "--image-every" => {
                a.image_every = value()?
                    .parse()
                    .map_err(|e| format!("--image-every: {e}"))?
            }
            "--compression" => {
                let v = value()?;
                a.compression = Compression::parse(&v).ok_or(format!("unknown compression {v}"))?;
            }
            "--lz4-acceleration" => {
                a.lz4_acceleration = value()?
                    .parse()
                    .map_err(|e| format!("--lz4-acceleration: {e}"))?
            }
            "--no-crc" => a.chunk_crcs = false,
            "--dir" => a.dir = PathBuf::from(value()?),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(a)
}

fn frame_record(scene: &Scene, n: u64) -> FrameRecord {
    let (frame, truth) = scene.render(n % DISTINCT);
    let visible: Vec<_> = truth.emitters.iter().filter(|e| e.visible()).collect();
    let markers: Vec<Pixel> = visible
        .iter()
        .map(|e| Pixel {
            x: e.x.round() as i32,
            y: e.y.round() as i32,
        })
        .collect();
    FrameRecord {
        frame: n,
        log_time_ns: 1_000_000_000 + n * 16_666_667,
        image: Image::from_pixels(752, 480, frame.pixels()),
        words: markers
            .iter()
            .map(|p| DetectionWord::new(p.x as u16, p.y as u16, true, false))
            .collect(),
        blinkers: Some(
            visible
                .iter()
                .zip(&markers)
                .map(|(e, p)| BlinkerRecord {
                    x: p.x,
                    y: p.y,
                    id: e.id as i32,
                    signal: (0..14).map(|b| (b + e.id) % 3 == 0).collect(),
                    yaw: Some(0.01),
                    pitch: Some(-0.02),
                    source: BlinkerSource::Visible,
                })
                .collect(),
        ),
        truth: Some(
            truth
                .emitters
                .iter()
                .map(|e| EmitterRecord {
                    id: e.id as i32,
                    x: e.x,
                    y: e.y,
                    visible: e.visible(),
                })
                .collect(),
        ),
        status: (n % 60 == 0).then(StatusRecord::default),
        markers,
        sun_points: Vec::new(),
    }
}

/// User + system CPU seconds of this process (Linux `/proc/self/stat`, clock ticks of 10 ms):
/// unlike wall time, not inflated by other processes on a shared machine.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() -> Result<(), String> {
    let args = parse()?;
    let sequences = Sequences::parse(SEQUENCES, false).map_err(|e| e.to_string())?;
    let scene = Scene::new(SceneConfig::new(3, sequences)).map_err(|e| e.to_string())?;
    let mut records: Vec<FrameRecord> = (0..DISTINCT).map(|n| frame_record(&scene, n)).collect();
    if args.frames == 0 {
        println!("setup only ({} frames rendered)", records.len());
        return Ok(());
    }
    let settings = WriterSettings {
        compression: args.compression,
        lz4_acceleration: args.lz4_acceleration,
        chunk_crcs: args.chunk_crcs,
        image_every: args.image_every,
        sync_on_flush: false,
        ..WriterSettings::default()
    };
    settings.validate().map_err(|e| e.to_string())?;
    let path = args
        .dir
        .join(format!("record_bench_{}.mcap", std::process::id()));
    let file = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let sink = std::io::BufWriter::with_capacity(256 << 10, file);
    let mut w = RecordingWriter::new(sink, &settings, &RecordingMetadata::default())
        .map_err(|e| e.to_string())?;
    let mut times = Vec::with_capacity(args.frames as usize);
    let cpu0 = cpu_seconds();
    let start = Instant::now();
    for n in 0..args.frames {
        // Each frame needs its own image buffer (the encoder writes its header in place).
        let slot = (n % DISTINCT) as usize;
        let mut rec = records[slot].clone();
        rec.frame = n;
        rec.log_time_ns = 1_000_000_000 + n * 16_666_667;
        let t = Instant::now();
        w.write_frame(&mut rec, 0, "").map_err(|e| e.to_string())?;
        times.push(t.elapsed().as_secs_f64() * 1e6);
        records[slot] = rec;
    }
    w.finish().map_err(|e| e.to_string())?;
    let wall = start.elapsed().as_secs_f64();
    let cpu = cpu_seconds()
        .zip(cpu0)
        .map(|(b, a)| (b - a) / args.frames as f64 * 1e3);
    let bytes = std::fs::metadata(&path).map_err(|e| e.to_string())?.len();
    let _ = std::fs::remove_file(&path);
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| times[((times.len() - 1) as f64 * p) as usize];
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let images = args.frames.div_ceil(u64::from(args.image_every));
    let raw = images * 360_960;
    let seconds = args.frames as f64 / 60.0;
    println!(
        "compression={:?} lz4_acceleration={} chunk_crcs={} image_every={} frames={} images={}",
        args.compression,
        args.lz4_acceleration,
        args.chunk_crcs,
        args.image_every,
        args.frames,
        images
    );
    println!(
        "write_frame_us mean={mean:.1} p50={:.1} p99={:.1} max={:.1} (wall {wall:.2} s)",
        pct(0.5),
        pct(0.99),
        pct(1.0)
    );
    if let Some(cpu) = cpu {
        println!("process_cpu_ms_per_frame={cpu:.3} (user+sys, /proc/self/stat)");
    }
    println!(
        "file_bytes={bytes} bytes_per_s_at_60fps={:.2} MB/s raw_image_MB/s={:.2} ratio={:.2}",
        bytes as f64 / seconds / 1e6,
        raw as f64 / seconds / 1e6,
        raw as f64 / bytes as f64
    );
    Ok(())
}
