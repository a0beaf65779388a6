// SPDX-License-Identifier: MIT OR Apache-2.0
//! The u-dma-buf region: attributes from sysfs (or the twin's copies), the mapping, and the
//! cache-sync protocol of platform.md §C.
//!
//! The buffer is mapped through `/dev/mem` at its physical address, uncached (`O_SYNC`), so no
//! cache maintenance is needed for correctness; the `sync_for_cpu` write is still issued (as a
//! hex `offset<<32 | size | dir<<2 | 1` value) so that a cached mapping can replace this one
//! without changing the callers. On the twin the attribute files are plain files.

use std::path::{Path, PathBuf};

use fpga_regs::MmioRegion;

use crate::daemon::backend::BackendError;

/// Read `phys_addr` and `size` from an attribute directory.
pub fn attributes(dir: &Path) -> Result<(u64, u64), BackendError> {
    let read = |name: &str| -> Result<u64, BackendError> {
        let p = dir.join(name);
        let text = std::fs::read_to_string(&p).map_err(|e| BackendError::Open {
            path: p.display().to_string(),
            reason: format!("{e} (is the u-dma-buf module loaded?)"),
        })?;
        parse_number(text.trim()).ok_or_else(|| BackendError::Open {
            path: p.display().to_string(),
            reason: format!("not a number: {:?}", text.trim()),
        })
    };
    Ok((read("phys_addr")?, read("size")?))
}

/// Parse a decimal or `0x` hexadecimal number as u-dma-buf prints them.
pub fn parse_number(s: &str) -> Option<u64> {
    match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(hex) => u64::from_str_radix(hex, 16).ok(),
        None => s.parse().ok(),
    }
}

/// The mapped buffer.
#[derive(Debug)]
pub struct UdmaBuf {
    map: MmioRegion,
    phys: u64,
    sync_for_cpu: PathBuf,
    sync_writable: bool,
}

impl UdmaBuf {
    /// Map `len` bytes of the buffer at `phys` through `mem`.
    pub fn open(mem: &Path, attrs: &Path, phys: u64, len: usize) -> Result<Self, BackendError> {
        let map = MmioRegion::open(mem, phys, len).map_err(|e| BackendError::Open {
            path: mem.display().to_string(),
            reason: e.to_string(),
        })?;
        let sync_for_cpu = attrs.join("sync_for_cpu");
        let sync_writable = std::fs::OpenOptions::new()
            .write(true)
            .open(&sync_for_cpu)
            .is_ok();
        Ok(Self {
            map,
            phys,
            sync_for_cpu,
            sync_writable,
        })
    }

    /// The mapping as a register bus (for writing DMA microcode).
    pub fn bus(&self) -> &dyn fpga_regs::RegisterBus {
        &self.map
    }

    /// Physical address of byte 0.
    pub fn phys(&self) -> u64 {
        self.phys
    }

    /// Hand `[off, off+len)` to the CPU after a device write (platform.md §C step 3).
    pub fn sync_for_cpu(&self, off: usize, len: usize) {
        if !self.sync_writable || len == 0 {
            return;
        }
        let value = sync_value(off, len, 2);
        if std::fs::write(&self.sync_for_cpu, format!("{value:#x}")).is_err() {
            tracing::debug!("u-dma-buf sync_for_cpu write failed");
        }
    }

    /// Read words at byte offset `off`.
    pub fn read_words(&self, off: usize, out: &mut [u32]) -> Result<(), BackendError> {
        self.map
            .read_words(off, out)
            .map_err(|e| BackendError::Bus(e.to_string()))
    }

    /// Read bytes at `off`.
    pub fn read_bytes(&self, off: usize, out: &mut [u8]) -> Result<(), BackendError> {
        self.map
            .read_bytes(off, out)
            .map_err(|e| BackendError::Bus(e.to_string()))
    }

    /// Write bytes at `off`.
    pub fn write(&self, off: usize, bytes: &[u8]) -> Result<(), BackendError> {
        self.map
            .write_bytes(off, bytes)
            .map_err(|e| BackendError::Bus(e.to_string()))
    }
}

/// The inline sync value: `offset << 32 | size & !0xF | dir << 2 | 1`.
pub fn sync_value(off: usize, len: usize, dir: u64) -> u64 {
    ((off as u64 & 0xFFFF_FFFF) << 32)
        | (len.next_multiple_of(16) as u64 & 0xFFFF_FFF0)
        | (dir & 3) << 2
        | 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_parse_like_udmabuf_prints_them() {
        assert_eq!(parse_number("0x30000000"), Some(0x3000_0000));
        assert_eq!(parse_number("33554432"), Some(32 << 20));
        assert_eq!(parse_number("zz"), None);
    }

    #[test]
    fn sync_value_packs_offset_size_and_direction() {
        assert_eq!(
            sync_value(0x1000, 360_960, 2),
            0x1000 << 32 | 360_960 | 2 << 2 | 1
        );
        // Sizes round up to the 16-byte granularity of the inline form.
        assert_eq!(sync_value(0, 5, 2) & 0xFFFF_FFF0, 16);
    }

    #[test]
    fn missing_attributes_name_the_file() {
        let e = attributes(Path::new("/nonexistent/udmabuf0")).unwrap_err();
        assert!(
            e.to_string().contains("/nonexistent/udmabuf0/phys_addr"),
            "{e}"
        );
    }
}
