// SPDX-License-Identifier: MIT OR Apache-2.0
//! Bulk access to the twin's physical memory (`DEVROOT/mem`) with positioned reads and writes.
//!
//! Registers are accessed through `fpga_regs::MmioRegion` (single aligned 32-bit volatile
//! accesses, like the daemon's); frames, detection slots and the DMA-330's transfers go
//! through `pread`/`pwrite` on the same file, which reach the same page-cache pages the
//! daemon has mapped. Only DDR (the first GiB, the DE10-Nano's SDRAM) and the frame BRAM are
//! backed: a DMA transfer elsewhere fails with an AXI-style decode error.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::sync::Arc;

use dma330::interp::{Memory, MemoryError};
use fpga_regs::map;

/// DE10-Nano SDRAM: 1 GiB at physical 0.
pub const DDR_SIZE: u64 = 1 << 30;

/// The backed ranges of physical memory, over the shared `mem` file.
#[derive(Debug, Clone)]
pub struct PhysMem {
    file: Arc<File>,
}

impl PhysMem {
    /// Physical memory over an open `DEVROOT/mem`.
    pub fn new(file: Arc<File>) -> Self {
        Self { file }
    }

    /// Whether `[addr, addr + len)` lies in DDR or in the frame BRAM.
    pub fn is_backed(addr: u64, len: usize) -> bool {
        let len = len as u64;
        let in_ddr = addr.checked_add(len).is_some_and(|end| end <= DDR_SIZE);
        in_ddr || map::FRAME_BRAM.contains(addr, len)
    }

    /// Read bytes at a physical address.
    pub fn read(&self, addr: u64, buf: &mut [u8]) -> std::io::Result<()> {
        self.check(addr, buf.len())?;
        self.file.read_exact_at(buf, addr)
    }

    /// Write bytes at a physical address.
    pub fn write(&self, addr: u64, data: &[u8]) -> std::io::Result<()> {
        self.check(addr, data.len())?;
        self.file.write_all_at(data, addr)
    }

    /// Write little-endian 32-bit words at a physical address.
    pub fn write_words(&self, addr: u64, words: &[u32]) -> std::io::Result<()> {
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        self.write(addr, &bytes)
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
mod tests {
    use super::*;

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
