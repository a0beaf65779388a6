// SPDX-License-Identifier: MIT OR Apache-2.0
//! The DMA-330 DDR→DDR loopback and the u-dma-buf cache-sync round trip.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use dma330::driver::Driver;
use dma330::gen::{self, CopyOptions};
use dma330::{regs, Channel, Event};
use fpga_regs::{Caching, MmioRegion};
use uvdar_irq::IrqDevice;

use super::{fnv1a, Check, Paths, Platform, Status};
use crate::fill::Fill;

/// Bytes the loopback copies.
const LOOP_BYTES: u32 = 64 << 10;
/// [`LOOP_BYTES`] as a length in memory.
const LOOP_LEN: usize = LOOP_BYTES as usize;
/// Bytes the sync round trip uses.
const SYNC_LEN: usize = 4096;

fn read_number(path: &Path) -> Result<u64, String> {
    let t = fs::read_to_string(path)
        .map_err(|e| format!("{}: {e}", path.display(), e = error_report::chain(&e)))?;
    let t = t.trim();
    let v = match t.strip_prefix("0x") {
        Some(h) => u64::from_str_radix(h, 16),
        None => t.parse(),
    };
    v.map_err(|_| format!("{}: not a number: {t:?}", path.display()))
}

/// A DMA-able buffer: (file to map, physical address, size, where it came from).
fn dma_buffer(
    paths: &Paths,
    dev: Option<&IrqDevice>,
) -> Result<Option<(PathBuf, u64, u64, String)>, String> {
    if paths.udmabuf_attrs.is_dir() {
        let phys = read_number(&paths.udmabuf_attrs.join("phys_addr"))?;
        let size = read_number(&paths.udmabuf_attrs.join("size"))?;
        return Ok(Some((paths.mem.clone(), phys, size, "u-dma-buf".into())));
    }
    let win = dev.and_then(|d| d.windows().iter().find(|w| w.name == "ddr"));
    Ok(win.map(|w| {
        (
            paths.irq.clone(),
            w.phys,
            w.size,
            "uvdar-irq ddr window".into(),
        )
    }))
}

pub(super) fn loopback(p: Platform, paths: &Paths) -> Check {
    const NAME: &str = "dma-loopback";
    let Some(dmac) = p.dmac() else {
        return Check::new(NAME, Status::Skip, "no DMA-330 on this machine");
    };
    let dev = IrqDevice::open(&paths.irq).ok();
    let buf = match dma_buffer(paths, dev.as_ref()) {
        Ok(Some(b)) => b,
        Ok(None) => {
            // On the board the daemon needs the u-dma-buf anyway; in QEMU it is optional.
            let status = if p.has_fpga() {
                Status::Fail
            } else {
                Status::Skip
            };
            return Check::new(
                NAME,
                status,
                "no DMA buffer: neither u-dma-buf nor a uvdar-irq ddr window",
            );
        }
        Err(e) => return Check::new(NAME, Status::Fail, e),
    };
    // The module's dmac window if the device tree gives one, else /dev/mem.
    let regs_file = match dev
        .as_ref()
        .map(|d| d.windows().iter().any(|w| w.name == "dmac"))
    {
        Some(true) => paths.irq.clone(),
        _ => paths.mem.clone(),
    };
    Check::from_result(NAME, run_loopback(&regs_file, dmac, &buf))
}

fn run_loopback(
    regs_file: &Path,
    dmac: u64,
    buf: &(PathBuf, u64, u64, String),
) -> Result<String, String> {
    let (file, phys, size, what) = buf;
    let need = 2 * LOOP_LEN + 4096;
    if usize::try_from(*size).is_ok_and(|s| s < need) {
        return Err(format!(
            "{what} has {size} bytes, the loopback needs {need}"
        ));
    }
    let phys32 =
        u32::try_from(*phys).map_err(|_| format!("{what} at {phys:#x} is beyond 4 GiB"))?;
    let mem = MmioRegion::open(file, *phys, need).map_err(|e| error_report::chain(&e))?;
    let regs =
        MmioRegion::open(regs_file, dmac, regs::FRAME_LEN).map_err(|e| error_report::chain(&e))?;
    let drv = Driver::probe(&regs).map_err(|e| error_report::chain(&e))?;
    let (src, dst, prog) = (phys32, phys32 + LOOP_BYTES, phys32 + 2 * LOOP_BYTES);
    let (ch, ev) = (
        Channel::new(7).map_err(|e| error_report::chain(&e))?,
        Event::new(7).map_err(|e| error_report::chain(&e))?,
    );
    let opts = CopyOptions {
        event: Some(ev),
        ..CopyOptions::default()
    };
    let mut code = gen::copy(src, dst, LOOP_BYTES, &opts).map_err(|e| error_report::chain(&e))?;
    code.resize(code.len().next_multiple_of(4), 0);
    if code.len() > 4096 {
        return Err(format!("loopback program of {} bytes", code.len()));
    }
    let pattern = Fill::Random(0x5e1f_7e57).bytes(LOOP_LEN);
    let io = |e: fpga_regs::BusError| error_report::chain(&e);
    mem.write_bytes(0, &pattern).map_err(io)?;
    mem.write_bytes(LOOP_LEN, &vec![0; LOOP_LEN]).map_err(io)?;
    mem.write_bytes(2 * LOOP_LEN, &code).map_err(io)?;
    drv.recover(ch).map_err(|e| error_report::chain(&e))?;
    let t = Instant::now();
    crate::sys::start(&drv, ch, prog, Some(ev)).map_err(|e| error_report::chain(&e))?;
    let done = drv.wait_polling(ch, ev, Duration::from_micros(100), Duration::from_secs(2));
    let us = t.elapsed().as_micros();
    if let Err(e) = done {
        let _ = drv.recover(ch);
        return Err(error_report::chain(&e));
    }
    let mut back = vec![0; LOOP_LEN];
    mem.read_bytes(LOOP_LEN, &mut back).map_err(io)?;
    let (want, got) = (fnv1a(&pattern), fnv1a(&back));
    if want == got && back == pattern {
        Ok(format!(
            "{LOOP_LEN} bytes {what} -> {what} in {us} us, checksum {got:#010x}"
        ))
    } else {
        Err(format!("checksum {got:#010x}, expected {want:#010x}"))
    }
}

pub(super) fn udmabuf_sync(p: Platform, paths: &Paths) -> Check {
    const NAME: &str = "udmabuf-sync";
    if !paths.udmabuf_attrs.is_dir() {
        let status = if p.has_fpga() {
            Status::Fail
        } else {
            Status::Skip
        };
        let why = format!(
            "{} missing (u-dma-buf module not loaded)",
            paths.udmabuf_attrs.display()
        );
        return Check::new(NAME, status, why);
    }
    Check::from_result(NAME, sync_round_trip(paths))
}

/// Cached write → sync_for_device → the uncached view sees it; uncached write →
/// sync_for_cpu → the cached view sees it; `sync_owner` follows.
fn sync_round_trip(paths: &Paths) -> Result<String, String> {
    let a = &paths.udmabuf_attrs;
    let phys = read_number(&a.join("phys_addr"))?;
    let cached = MmioRegion::open_with(&paths.udmabuf_dev, 0, SYNC_LEN, Caching::Cached)
        .map_err(|e| error_report::chain(&e))?;
    let raw = MmioRegion::open(&paths.mem, phys, SYNC_LEN).map_err(|e| error_report::chain(&e))?;
    let set = |name: &str, v: &str| {
        fs::write(a.join(name), v).map_err(|e| format!("{name}: {e}", e = error_report::chain(&e)))
    };
    let owner = || read_number(&a.join("sync_owner"));
    set("sync_offset", "0")?;
    set("sync_size", &SYNC_LEN.to_string())?;
    set("sync_direction", "0")?;
    let io = |e: fpga_regs::BusError| error_report::chain(&e);
    let one = Fill::Random(0x0dd).bytes(SYNC_LEN);
    cached.write_bytes(0, &one).map_err(io)?;
    set("sync_for_device", "1")?;
    let dev_owned = owner()?;
    let mut seen = vec![0; SYNC_LEN];
    raw.read_bytes(0, &mut seen).map_err(io)?;
    if seen != one {
        return Err("after sync_for_device the device view differs from the cpu's writes".into());
    }
    let two = Fill::Random(0xbee).bytes(SYNC_LEN);
    raw.write_bytes(0, &two).map_err(io)?;
    set("sync_for_cpu", "1")?;
    let cpu_owned = owner()?;
    cached.read_bytes(0, &mut seen).map_err(io)?;
    if seen != two {
        return Err("after sync_for_cpu the cpu view misses the device's writes".into());
    }
    if (dev_owned, cpu_owned) != (1, 0) {
        return Err(format!(
            "sync_owner {dev_owned} after sync_for_device, {cpu_owned} after sync_for_cpu"
        ));
    }
    Ok(format!(
        "{SYNC_LEN} bytes at {phys:#x}: cpu->device and device->cpu, sync_owner 1/0"
    ))
}
