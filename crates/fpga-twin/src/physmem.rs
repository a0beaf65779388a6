// SPDX-License-Identifier: MIT OR Apache-2.0
//! Bulk access to the twin's physical memory (`DEVROOT/mem`).
//!
//! Registers are accessed through `fpga_regs::MmioRegion` (single aligned 32-bit volatile
//! accesses, like the daemon's). Frames, detection slots and the DMA-330's transfers go through
//! [`PhysMem`]: mapped windows for the hot ranges (the u-dma-buf region and the frame BRAM,
//! where a DMA frame copy makes ~10^5 small accesses that would cost a system call each) and
//! `pread`/`pwrite` on the same file for the rest of DDR. Both reach the page-cache pages the
//! daemon has mapped. Only DDR (the first GiB, the DE10-Nano's SDRAM) and the frame BRAM are
//! backed: a DMA transfer elsewhere fails like an AXI decode error.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::Path;
use std::sync::Arc;

use dma330::interp::{Memory, MemoryError};
use fpga_regs::{map, Caching, MapError, MmioRegion};

/// DE10-Nano SDRAM: 1 GiB at physical 0.
pub const DDR_SIZE: u64 = 1 << 30;

/// The backed ranges of physical memory, over the shared `mem` file (or, in guest mode, over
/// mapped windows only).
#[derive(Debug, Clone)]
pub struct PhysMem {
    /// `DEVROOT/mem` for the ranges no window maps; `None` in guest mode (no fallback).
    file: Option<Arc<File>>,
    /// Mapped windows and the physical address of each one's byte 0.
    windows: Arc<Vec<(u64, MmioRegion)>>,
}

impl PhysMem {
    /// Physical memory over an open `DEVROOT/mem` (`path`), with the `(base, len)` ranges mapped
    /// for speed (bases and lengths multiples of 4).
    pub fn new(file: Arc<File>, path: &Path, mapped: &[(u64, usize)]) -> Result<Self, MapError> {
        let windows = mapped
            .iter()
            .map(|&(base, len)| {
                MmioRegion::open_with(path, base, len, Caching::Cached).map(|w| (base, w))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            file: Some(file),
            windows: Arc::new(windows),
        })
    }

    /// Physical memory made of mapped windows only, each `(phys, region)` standing for the
    /// physical range `[phys, phys + region length)` whatever the region's file offset (guest
    /// mode: the module's windows at their physical addresses, the u-dma-buf stand-in file
    /// from offset 0). An access no window holds fails like an AXI decode error.
    pub fn from_windows(windows: Vec<(u64, MmioRegion)>) -> Self {
        Self {
            file: None,
            windows: Arc::new(windows),
        }
    }

    /// Whether `[addr, addr + len)` lies in DDR or in the frame BRAM.
    pub fn is_backed(addr: u64, len: usize) -> bool {
        let len = len as u64;
        let in_ddr = addr.checked_add(len).is_some_and(|end| end <= DDR_SIZE);
        in_ddr || map::FRAME_BRAM.contains(addr, len)
    }

    /// The mapped window holding `[addr, addr + len)` and the offset of `addr` in it.
    fn window(&self, addr: u64, len: usize) -> Option<(&MmioRegion, usize)> {
        self.windows.iter().find_map(|(phys, w)| {
            let off = usize::try_from(addr.checked_sub(*phys)?).ok()?;
            (off.checked_add(len)? <= w_len(w)).then_some((w, off))
        })
    }

    /// Read bytes at a physical address.
    pub fn read(&self, addr: u64, buf: &mut [u8]) -> std::io::Result<()> {
        self.check(addr, buf.len())?;
        if let Some((w, off)) = self.window(addr, buf.len()) {
            // Mapped windows only do aligned 32-bit accesses: read the covering words.
            let (lo, hi) = (off & !3, (off + buf.len() + 3) & !3);
            if lo == off && hi == off + buf.len() {
                return w.read_bytes(off, buf).map_err(bus_err);
            }
            let mut tmp = vec![0u8; hi - lo];
            if hi <= w_len(w) {
                w.read_bytes(lo, &mut tmp).map_err(bus_err)?;
                buf.copy_from_slice(&tmp[off - lo..off - lo + buf.len()]);
                return Ok(());
            }
        }
        self.file()?.read_exact_at(buf, addr)
    }

    /// Write bytes at a physical address.
    pub fn write(&self, addr: u64, data: &[u8]) -> std::io::Result<()> {
        self.check(addr, data.len())?;
        if let Some((w, off)) = self.window(addr, data.len()) {
            let (lo, hi) = (off & !3, (off + data.len() + 3) & !3);
            if lo == off && hi == off + data.len() {
                return w.write_bytes(off, data).map_err(bus_err);
            }
            if hi <= w_len(w) {
                // Read-modify-write of the covering words (the DMAC's byte lanes).
                let mut tmp = vec![0u8; hi - lo];
                w.read_bytes(lo, &mut tmp).map_err(bus_err)?;
                tmp[off - lo..off - lo + data.len()].copy_from_slice(data);
                return w.write_bytes(lo, &tmp).map_err(bus_err);
            }
        }
        self.file()?.write_all_at(data, addr)
    }

    /// The fallback file, or the error of an access outside every window in guest mode.
    fn file(&self) -> std::io::Result<&File> {
        self.file.as_deref().ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "no mapped window holds this range",
            )
        })
    }

    fn check(&self, addr: u64, len: usize) -> std::io::Result<()> {
        if Self::is_backed(addr, len) {
            Ok(())
        } else {
            Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("no twin memory at {addr:#x} (+{len} bytes)"),
            ))
        }
    }
}

fn w_len(w: &MmioRegion) -> usize {
    fpga_regs::RegisterBus::len(w)
}

fn bus_err(e: fpga_regs::BusError) -> std::io::Error {
    std::io::Error::other(e)
}

impl Memory for PhysMem {
    fn read(&mut self, addr: u32, buf: &mut [u8]) -> Result<(), MemoryError> {
        PhysMem::read(self, u64::from(addr), buf).map_err(|_| MemoryError::Unmapped {
            addr,
            len: buf.len(),
        })
    }

    fn write(&mut self, addr: u32, data: &[u8]) -> Result<(), MemoryError> {
        PhysMem::write(self, u64::from(addr), data).map_err(|_| MemoryError::Unmapped {
            addr,
            len: data.len(),
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A fresh sparse memory file of `len` bytes for a test (`tag` keeps tests apart).
    pub(crate) fn temp_mem_file(tag: &str, len: u64) -> (std::path::PathBuf, Arc<File>) {
        let dir = std::env::temp_dir().join(format!("twin-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("mem");
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .unwrap();
        file.set_len(len).unwrap();
        (path, Arc::new(file))
    }

    #[test]
    fn mapped_and_file_paths_agree_for_unaligned_accesses() {
        let (path, file) = temp_mem_file("physmem", 0x3100_0000);
        let dir = path.parent().unwrap().to_path_buf();
        let mapped = PhysMem::new(file.clone(), &path, &[(0x3000_0000, 0x1000)]).unwrap();
        let plain = PhysMem::new(file, &path, &[]).unwrap();
        mapped.write(0x3000_0001, &[1, 2, 3, 4, 5]).unwrap();
        mapped.write(0x3000_0008, &[9; 8]).unwrap();
        let mut a = [0u8; 16];
        plain.read(0x3000_0000, &mut a).unwrap();
        assert_eq!(a, [0, 1, 2, 3, 4, 5, 0, 0, 9, 9, 9, 9, 9, 9, 9, 9]);
        let mut b = [0u8; 3];
        mapped.read(0x3000_0003, &mut b).unwrap();
        assert_eq!(b, [3, 4, 5]);
        // Beyond the window the file is used.
        mapped.write(0x3000_2001, &[7]).unwrap();
        plain.read(0x3000_2001, &mut b[..1]).unwrap();
        assert_eq!(b[0], 7);
        assert!(mapped.write(0xFF20_0000, &[1]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn guest_windows_translate_physical_addresses_and_nothing_else_is_backed() {
        let dir = std::env::temp_dir().join(format!("twin-physmem-g-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("udmabuf0");
        std::fs::write(&path, vec![0u8; 0x2000]).unwrap();
        // The u-dma-buf stand-in: file offset 0 is physical 0x3000_0000.
        let ub = MmioRegion::open_with(&path, 0, 0x2000, Caching::Cached).unwrap();
        let mem = PhysMem::from_windows(vec![(0x3000_0000, ub)]);
        mem.write(0x3000_0011, &[1, 2, 3]).unwrap();
        mem.write(0x3000_1ffc, &[9; 4]).unwrap();
        let on_disk = std::fs::read(&path).unwrap();
        assert_eq!(&on_disk[0x10..0x15], &[0, 1, 2, 3, 0]);
        assert_eq!(&on_disk[0x1ffc..], &[9; 4]);
        let mut b = [0u8; 2];
        mem.read(0x3000_0012, &mut b).unwrap();
        assert_eq!(b, [2, 3]);
        // DDR but outside every window: no file to fall back on.
        assert!(mem.read(0x3000_2000, &mut b).is_err());
        assert!(mem.write(0x2fff_fffe, &[1, 2, 3, 4]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_ddr_and_bram_are_backed() {
        assert!(PhysMem::is_backed(0x3000_0000, 4096));
        assert!(PhysMem::is_backed(0xC000_0000, 360_960));
        assert!(!PhysMem::is_backed(0xC000_0000, 360_961));
        assert!(!PhysMem::is_backed(0x3FFF_FFFF, 2));
        assert!(!PhysMem::is_backed(0xFF20_0000, 4));
        assert!(!PhysMem::is_backed(u64::MAX, 1));
    }
}
