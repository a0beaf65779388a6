// SPDX-License-Identifier: MIT OR Apache-2.0
//! `uvdar-hps twin --devroot DIR`: run the FPGA twin as its own process.
//!
//! The twin creates `DIR/mem` (sparse physical memory), `DIR/udmabuf0/` and
//! `DIR/uvdar-irq.sock`, then models the FPGA at a real-time frame clock until SIGINT/SIGTERM
//! (or `--frames`). A daemon started with `run --devroot DIR` drives it exactly as it drives
//! the board. The camera is a synthetic scene (seeded; the built-in sequence set unless
//! `--sequences` is given), a folder of PNG frames (`--pngs`) or the images of an MCAP
//! recording (`--mcap`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use fpga_twin::guest::GuestConfig;
use fpga_twin::{Clock, FrameSource, Scene, SceneConfig, Sequences, SunSpec, Twin, TwinConfig};

use crate::error::{CliError, CliResult};

/// Arguments of `uvdar-hps twin`.
#[derive(Debug, clap::Args)]
pub struct TwinArgs {
    /// Device root to create (mem, udmabuf0/, uvdar-irq.sock).
    #[arg(long, value_name = "DIR")]
    pub devroot: PathBuf,
    /// Scene seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Blink sequences (upstream file format); default: the built-in set the daemon also uses.
    #[arg(long, value_name = "FILE")]
    pub sequences: Option<PathBuf>,
    /// Read the sequence file with Manchester coding (each token two bits).
    #[arg(long)]
    pub manchester: bool,
    /// Drones in the scene.
    #[arg(long, default_value_t = 3)]
    pub drones: usize,
    /// UV LEDs per drone.
    #[arg(long, default_value_t = 3)]
    pub leds: usize,
    /// A sun disc: centre x, centre y and radius in pixels.
    #[arg(long, value_name = "X,Y,R", value_parser = parse_sun)]
    pub sun: Option<SunArg>,
    /// Replay the PNG frames of this folder (752×480 grey, name order, looping) as the camera.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["sequences", "sun"])]
    pub pngs: Option<PathBuf>,
    /// Replay the image channel of an MCAP recording (uvdar-record's) as the camera.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["pngs", "sequences", "sun"])]
    pub mcap: Option<PathBuf>,
    /// With --mcap: images kept in memory (360 960 bytes each); later ones are ignored.
    #[arg(long, value_name = "N", default_value_t = 600)]
    pub mcap_frames: usize,
    /// Frame clock in frames per second.
    #[arg(long, default_value_t = 60.0)]
    pub fps: f64,
    /// Stop after this many frame-clock ticks (0: run until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0)]
    pub frames: u64,
    /// Physical address of the u-dma-buf region.
    #[arg(long, value_name = "ADDR", default_value = "0x30000000", value_parser = parse_u64)]
    pub udmabuf_phys: u64,
    /// Size of the u-dma-buf region in bytes.
    #[arg(long, value_name = "BYTES", default_value = "33554432", value_parser = parse_u64)]
    pub udmabuf_size: u64,
    /// Guest mode (QEMU guest tests, run as root): be the FPGA behind the real uvdar_irq module
    /// at this device instead of serving a devroot. Its windows are the FPGA's registers, DMAC
    /// and frame BRAM; `--devroot` then only holds the camera's socket `i2c-1.sock`.
    #[arg(long, value_name = "DEV", requires_all = ["guest_udmabuf", "gicd", "intid_base"])]
    pub guest_irq: Option<PathBuf>,
    /// Guest mode: the file standing in for the u-dma-buf (byte 0 = `--udmabuf-phys`).
    #[arg(long, value_name = "FILE", requires = "guest_irq")]
    pub guest_udmabuf: Option<PathBuf>,
    /// Guest mode: physical address of the GIC distributor, mapped from `--guest-mem` to pend
    /// the lines (`-M virt`: 0x08000000).
    #[arg(long, value_name = "ADDR", value_parser = parse_u64, requires = "guest_irq")]
    pub gicd: Option<u64>,
    /// Guest mode: GIC interrupt ID of the module's line 0 (line n is this + n).
    #[arg(long, value_name = "N", requires = "guest_irq")]
    pub intid_base: Option<u32>,
    /// Guest mode: physical memory device, for the GIC distributor only.
    #[arg(long, value_name = "FILE", default_value = "/dev/mem")]
    pub guest_mem: PathBuf,
}

/// `--sun X,Y,R`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunArg {
    /// Centre x (pixels).
    pub x: f64,
    /// Centre y (pixels).
    pub y: f64,
    /// Radius (pixels).
    pub r: f64,
}

fn parse_sun(s: &str) -> Result<SunArg, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}", e = crate::error::chain(&e)))?;
    match v[..] {
        [x, y, r] if v.iter().all(|c| c.is_finite()) && r > 0.0 => Ok(SunArg { x, y, r }),
        _ => Err(format!("{s:?} is not X,Y,R with a positive radius")),
    }
}

fn parse_u64(s: &str) -> Result<u64, String> {
    let r = match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) => u64::from_str_radix(hex, 16),
        None => s.parse(),
    };
    r.map_err(|e| format!("{s:?} is not a number: {e}", e = crate::error::chain(&e)))
}

fn source(args: &TwinArgs) -> Result<FrameSource, CliError> {
    if let Some(file) = &args.mcap {
        return FrameSource::mcap(file, args.mcap_frames)
            .map_err(|e| CliError::bad_data(chain(&e)));
    }
    if let Some(dir) = &args.pngs {
        return FrameSource::png_folder(dir).map_err(|e| CliError::bad_data(chain(&e)));
    }
    let seqs = match &args.sequences {
        Some(p) => Sequences::load(p, args.manchester),
        None => Sequences::parse(&crate::sequences::text(), false),
    }
    .map_err(|e| CliError::bad_data(chain(&e)))?;
    let mut cfg = SceneConfig::new(args.seed, seqs);
    cfg.drones = args.drones;
    cfg.leds_per_drone = args.leds;
    if let Some(s) = args.sun {
        cfg.sun = Some(SunSpec {
            x: s.x,
            y: s.y,
            radius: s.r,
            edge: 6.0,
            drift: (0.0, 0.0),
        });
    }
    let scene = Scene::new(cfg).map_err(|e| CliError::usage(chain(&e)))?;
    Ok(FrameSource::Scene(Box::new(scene)))
}

fn chain(e: &dyn std::error::Error) -> String {
    let mut msg = crate::error::chain(&e);
    let mut src = e.source();
    while let Some(s) = src {
        msg = format!("{msg}: {s}");
        src = s.source();
    }
    msg
}

/// The guest-mode settings, when `--guest-irq` is given (clap makes the others required).
fn guest_config(args: &TwinArgs) -> Option<GuestConfig> {
    Some(GuestConfig {
        device: args.guest_irq.clone()?,
        udmabuf: args.guest_udmabuf.clone()?,
        mem: args.guest_mem.clone(),
        gicd: args.gicd?,
        intid_base: args.intid_base?,
    })
}

/// Run the twin until a signal or `--frames`.
pub fn run(args: TwinArgs) -> CliResult {
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0) {
        return Err(CliError::usage(format!(
            "--fps {} must be within (0, 1000]",
            args.fps
        )));
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).map_err(|e| {
            CliError::failure(format!(
                "cannot install a signal handler: {e}",
                e = crate::error::chain(&e)
            ))
        })?;
    }
    let mut cfg = TwinConfig::new(&args.devroot, source(&args)?);
    cfg.clock = Clock::RealTime { fps: args.fps };
    cfg.udmabuf_phys = args.udmabuf_phys;
    cfg.udmabuf_size = args.udmabuf_size;
    let twin = match guest_config(&args) {
        Some(g) => {
            // Register polling at 1 ms: under TCG a tighter loop only takes CPU from the daemon.
            cfg.poll_interval = Duration::from_millis(1);
            // A twin slower than its clock (TCG) still leaves the daemon half a second per
            // frame to answer it, polling registers and the DMAC all the while.
            cfg.min_gap = Duration::from_millis(500);
            let twin = Twin::start_guest(cfg, &g).map_err(|e| CliError::failure(chain(&e)))?;
            eprintln!(
                "uvdar-hps twin: guest mode on {} (u-dma-buf {}, GICD {:#x}, INTID {}+), camera {}/i2c-1.sock, {} FPS",
                g.device.display(),
                g.udmabuf.display(),
                g.gicd,
                g.intid_base,
                args.devroot.display(),
                args.fps
            );
            twin
        }
        None => {
            let twin = Twin::start(cfg).map_err(|e| CliError::failure(chain(&e)))?;
            eprintln!(
                "uvdar-hps twin: devroot {} ready (mem, udmabuf0/, uvdar-irq.sock), {} FPS",
                args.devroot.display(),
                args.fps
            );
            twin
        }
    };
    while !stop.load(Ordering::Relaxed) {
        if let Some(why) = twin.failure() {
            return Err(CliError::failure(format!("twin stopped: {why}")));
        }
        if args.frames > 0 && twin.stats().ticks >= args.frames {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let s = twin.stats();
    twin.stop().map_err(|e| CliError::failure(chain(&e)))?;
    println!(
        "twin: {} ticks, {} frames processed, {} dropped, {} stalled, {} truncated slots, {} interrupt records sent",
        s.ticks, s.frames, s.dropped, s.stalled, s.truncated, s.irq.sent
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct T {
        #[command(flatten)]
        a: TwinArgs,
    }

    #[test]
    fn arguments_parse_and_bad_values_are_usage_errors() {
        let t = T::try_parse_from([
            "t",
            "--devroot",
            "/tmp/x",
            "--sun",
            "100,120,30",
            "--udmabuf-phys",
            "0x20000000",
        ])
        .unwrap();
        assert_eq!(
            t.a.sun,
            Some(SunArg {
                x: 100.0,
                y: 120.0,
                r: 30.0
            })
        );
        assert!(T::try_parse_from(["t", "--devroot", "d", "--sun", "1,2"]).is_err());
        assert!(guest_config(&t.a).is_none(), "no guest mode unless asked");
        // Guest mode needs all of its settings, and they mean nothing without it.
        assert!(
            T::try_parse_from(["t", "--devroot", "d", "--guest-irq", "/dev/uvdar-irq"]).is_err()
        );
        assert!(T::try_parse_from(["t", "--devroot", "d", "--gicd", "0x8000000"]).is_err());
        let g = T::try_parse_from([
            "t",
            "--devroot",
            "d",
            "--guest-irq",
            "/dev/uvdar-irq",
            "--guest-udmabuf",
            "/dev/udmabuf0",
            "--gicd",
            "0x08000000",
            "--intid-base",
            "144",
        ])
        .unwrap();
        let g = guest_config(&g.a).unwrap();
        assert_eq!((g.gicd, g.intid_base), (0x0800_0000, 144));
        assert_eq!(g.mem, PathBuf::from("/dev/mem"));
        assert!(T::try_parse_from(["t", "--devroot", "d", "--sun", "1,2,-3"]).is_err());
        assert_eq!(t.a.udmabuf_phys, 0x2000_0000);
        assert!(T::try_parse_from(["t"]).is_err());
        assert!(
            T::try_parse_from(["t", "--devroot", "d", "--pngs", "p", "--sun", "1,2,3"]).is_err()
        );
        let mut bad = t.a;
        bad.fps = 0.0;
        assert_eq!(run(bad).unwrap_err().exit, crate::error::Exit::Usage);
    }

    #[test]
    fn runs_a_few_frames_and_stops() {
        let dir = tempfile::tempdir().unwrap();
        let t = T::try_parse_from([
            "t",
            "--devroot",
            dir.path().join("d").to_str().unwrap(),
            "--fps",
            "200",
            "--frames",
            "5",
        ])
        .unwrap();
        run(t.a).unwrap();
        assert!(dir.path().join("d/mem").exists());
        assert!(
            !dir.path().join("d/uvdar-irq.sock").exists(),
            "socket removed on exit"
        );
    }
}
