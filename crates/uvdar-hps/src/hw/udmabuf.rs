// SPDX-License-Identifier: MIT OR Apache-2.0
//! The u-dma-buf region: attributes, the mapping, and the cache-sync protocol of platform.md §C.
//!
//! On the board the buffer is `/dev/udmabufN` mapped at offset 0 **without `O_SYNC`**, i.e.
//! cached (uncached reads are about 5× slower, platform.md §C). The DMA-330 and the FPGA are
//! not cache coherent, so every device transfer is bracketed:
//!
//! 1. `sync_for_device` on the range before the device writes it (ownership → device),
//! 2. the device writes; its completion interrupt arrives,
//! 3. `sync_for_cpu` on the range (cache invalidate), then the CPU reads.
//!
//! A sync is the u-dma-buf ioctl on the device fd; when the fd answers `ENOTTY` (not a u-dma-buf
//! node: the twin's `DEVROOT/mem`, or `/dev/mem`; `ENOSYS` under qemu-user) the same value goes as hex text to the
//! attribute file (`sync_for_cpu`/`sync_for_device`). `device.udmabuf_access = "mem"` selects
//! the bring-up fallback: the buffer mapped through `/dev/mem` at its physical address with
//! `O_SYNC` (uncached); syncs are then still issued but their failure is harmless.

use std::cell::Cell;
use std::fs::File;
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};

use fpga_regs::{Caching, MmioRegion};

use super::udmabuf_ioctl as ioctl;
use crate::daemon::backend::BackendError;

/// Read `phys_addr` and `size` from an attribute directory (read-only `/sys` is enough).
pub fn attributes(dir: &Path) -> Result<(u64, u64), BackendError> {
    let read = |name: &str| -> Result<u64, BackendError> {
        let p = dir.join(name);
        let text = std::fs::read_to_string(&p).map_err(|e| BackendError::Open {
            path: p.display().to_string(),
            reason: format!(
                "{e} (is the u-dma-buf module loaded?)",
                e = crate::error::chain(&e)
            ),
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

/// How the buffer is reached.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UdmabufMap {
    /// The u-dma-buf node (`/dev/udmabuf0`): offset 0 is the buffer's first byte; cached.
    Device(PathBuf),
    /// A file indexed by physical address mapped at `phys_addr`, cached: the twin's
    /// `DEVROOT/mem`. Syncs take the board's path (ioctl, `ENOTTY`, attribute file).
    PhysFile(PathBuf),
    /// `/dev/mem` at `phys_addr` with `O_SYNC` (uncached): the documented bring-up fallback.
    DevMem(PathBuf),
}

/// DMA direction (kernel `enum dma_data_direction` numbering).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// The CPU writes, the device reads (DMA microcode).
    ToDevice = 1,
    /// The device writes, the CPU reads (frames, detection words).
    FromDevice = 2,
}

/// Who owns the range after a sync.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SyncFor {
    /// `sync_for_cpu`.
    Cpu,
    /// `sync_for_device`.
    Device,
}

impl SyncFor {
    fn attribute(self) -> &'static str {
        match self {
            Self::Cpu => "sync_for_cpu",
            Self::Device => "sync_for_device",
        }
    }
}

/// Errors of u-dma-buf cache maintenance.
#[derive(Debug, thiserror::Error)]
pub enum SyncError {
    /// The range cannot be expressed in the inline value (offset above 4 GiB, size too large).
    #[error("sync range {offset:#x}+{len:#x} does not fit the inline u-dma-buf sync value")]
    Range {
        /// Byte offset in the buffer.
        offset: usize,
        /// Length in bytes.
        len: usize,
    },
    /// The ioctl failed with something other than `ENOTTY`/`ENOSYS`.
    #[error("u-dma-buf {what} ioctl on {path} failed: {errno}")]
    Ioctl {
        /// `sync_for_cpu` or `sync_for_device`.
        what: &'static str,
        /// The device.
        path: PathBuf,
        /// The error.
        errno: nix::errno::Errno,
    },
    /// Writing the attribute file failed (e.g. `/sys` read-only under `ProtectKernelTunables`).
    #[error("cannot write {path} (ioctl unsupported on this fd): {reason}")]
    Attribute {
        /// The attribute file.
        path: PathBuf,
        /// The I/O error.
        reason: String,
    },
}

/// The inline sync value: `offset << 32 | size & !0xF | dir << 2 | 1`.
///
/// The size is rounded up to the 16-byte granularity of the field, so the tail of a transfer
/// whose length is not a multiple of 16 is still covered (the ring's ranges start 16-aligned
/// and are padded, so the rounding never leaves the buffer).
pub fn sync_value(offset: usize, len: usize, dir: Direction) -> Result<u64, SyncError> {
    let bad = || SyncError::Range { offset, len };
    let off = u32::try_from(offset).map_err(|_| bad())?;
    let size = len
        .checked_next_multiple_of(16)
        .and_then(|n| u32::try_from(n).ok())
        .ok_or_else(bad)?;
    Ok(u64::from(off) << 32 | u64::from(size & 0xFFFF_FFF0) | (dir as u64 & 3) << 2 | 1)
}

/// Cache maintenance of buffer ranges (the real one, or a test's recording fake).
pub trait CacheSync: std::fmt::Debug + Send {
    /// Hand the range encoded in `value` (see [`sync_value`]) to `to`.
    fn sync(&self, to: SyncFor, value: u64) -> Result<(), SyncError>;
}

/// The ioctls on the buffer's fd, falling back to the attribute files after `ENOTTY`/`ENOSYS`.
#[derive(Debug)]
pub struct DeviceSync {
    file: File,
    path: PathBuf,
    attrs: PathBuf,
    use_attributes: Cell<bool>,
}

impl DeviceSync {
    /// Sync through `file` (opened from `path`), attribute files in `attrs`.
    pub fn new(file: File, path: PathBuf, attrs: PathBuf) -> Self {
        Self {
            file,
            path,
            attrs,
            use_attributes: Cell::new(false),
        }
    }

    /// The buffer's bus address as the driver reports it (`None`: not a u-dma-buf node).
    pub fn dma_addr(&self) -> Option<u64> {
        ioctl::dma_addr(self.file.as_fd()).ok()
    }
}

impl CacheSync for DeviceSync {
    fn sync(&self, to: SyncFor, value: u64) -> Result<(), SyncError> {
        if !self.use_attributes.get() {
            let r = match to {
                SyncFor::Cpu => ioctl::sync_for_cpu(self.file.as_fd(), value),
                SyncFor::Device => ioctl::sync_for_device(self.file.as_fd(), value),
            };
            match r {
                Ok(()) => return Ok(()),
                Err(errno) if ioctl::unsupported(errno) => {
                    tracing::info!(path = %self.path.display(), "no u-dma-buf ioctls on this fd, syncing through the attribute files");
                    self.use_attributes.set(true);
                }
                Err(errno) => {
                    return Err(SyncError::Ioctl {
                        what: to.attribute(),
                        path: self.path.clone(),
                        errno,
                    })
                }
            }
        }
        let path = self.attrs.join(to.attribute());
        std::fs::write(&path, format!("{value:#x}")).map_err(|e| SyncError::Attribute {
            path,
            reason: crate::error::chain(&e),
        })
    }
}

/// The mapped buffer.
#[derive(Debug)]
pub struct UdmaBuf {
    map: MmioRegion,
    phys: u64,
    /// Cached mapping: a failed sync is an error (stale data), not a shrug.
    cached: bool,
    sync: Box<dyn CacheSync>,
    sync_failed: Cell<bool>,
}

impl UdmaBuf {
    /// Map `len` bytes of the buffer (physical base `phys`) as `how` says; attribute files in
    /// `attrs`. A cached mapping must be able to sync: that is checked here.
    pub fn open(
        how: &UdmabufMap,
        attrs: &Path,
        phys: u64,
        len: usize,
    ) -> Result<Self, BackendError> {
        let (path, offset, caching) = match how {
            UdmabufMap::Device(p) => (p, 0, Caching::Cached),
            UdmabufMap::PhysFile(p) => (p, phys, Caching::Cached),
            UdmabufMap::DevMem(p) => (p, phys, Caching::Uncached),
        };
        let open_err = |reason: String| BackendError::Open {
            path: path.display().to_string(),
            reason,
        };
        let map = MmioRegion::open_with(path, offset, len, caching)
            .map_err(|e| open_err(crate::error::chain(&e)))?;
        // A second descriptor for the ioctls; the mapping does not keep its own.
        let file = File::open(path).map_err(|e| open_err(crate::error::chain(&e)))?;
        let sync = DeviceSync::new(file, path.clone(), attrs.to_owned());
        if let Some(addr) = sync.dma_addr().filter(|&a| a != phys) {
            tracing::warn!(
                ioctl = addr,
                sysfs = phys,
                "u-dma-buf bus address differs from phys_addr"
            );
        }
        let buf = Self::from_parts(map, phys, caching == Caching::Cached, Box::new(sync));
        // Probe the sync path once: the first frame must not be the one finding out.
        if let Err(e) = buf.take_for_cpu(0, 16, Direction::FromDevice) {
            return Err(open_err(format!(
                "{e} (set device.udmabuf_access = \"mem\" for the uncached bring-up mapping)",
                e = crate::error::chain(&e)
            )));
        }
        Ok(buf)
    }

    /// Assemble a buffer from a mapping and a sync implementation.
    pub fn from_parts(map: MmioRegion, phys: u64, cached: bool, sync: Box<dyn CacheSync>) -> Self {
        Self {
            map,
            phys,
            cached,
            sync,
            sync_failed: Cell::new(false),
        }
    }

    fn sync(&self, to: SyncFor, off: usize, len: usize, dir: Direction) -> Result<(), SyncError> {
        if len == 0 {
            return Ok(());
        }
        match sync_value(off, len, dir).and_then(|v| self.sync.sync(to, v)) {
            Err(e) if !self.cached => {
                // Uncached: the data is right anyway; say so once.
                if !self.sync_failed.replace(true) {
                    tracing::debug!(error = %e, "u-dma-buf sync failed (uncached mapping, ignored)");
                }
                Ok(())
            }
            r => r,
        }
    }

    /// Hand `[off, off+len)` to the device (step 1 of the protocol; `ToDevice` after the CPU
    /// wrote data the device will read, e.g. DMA microcode).
    pub fn give_to_device(&self, off: usize, len: usize, dir: Direction) -> Result<(), SyncError> {
        self.sync(SyncFor::Device, off, len, dir)
    }

    /// Hand `[off, off+len)` back to the CPU after the device wrote it (step 3).
    pub fn take_for_cpu(&self, off: usize, len: usize, dir: Direction) -> Result<(), SyncError> {
        self.sync(SyncFor::Cpu, off, len, dir)
    }

    /// Give `[off, off+len)` to the device, then run `start` (which starts the transfer).
    pub fn device_write<R>(
        &self,
        off: usize,
        len: usize,
        start: impl FnOnce() -> R,
    ) -> Result<R, SyncError> {
        self.give_to_device(off, len, Direction::FromDevice)?;
        Ok(start())
    }

    /// After the device finished writing: sync for the CPU, then read bytes at `off`.
    pub fn read_bytes_after_device(&self, off: usize, out: &mut [u8]) -> Result<(), BackendError> {
        self.take_for_cpu(off, out.len(), Direction::FromDevice)
            .map_err(BackendError::Dma)?;
        self.read_bytes(off, out)
    }

    /// After the device finished writing: sync for the CPU, then read words at `off`.
    pub fn read_words_after_device(&self, off: usize, out: &mut [u32]) -> Result<(), BackendError> {
        self.take_for_cpu(off, out.len() * 4, Direction::FromDevice)
            .map_err(BackendError::Dma)?;
        self.read_words(off, out)
    }

    /// The mapping as a register bus (for writing DMA microcode).
    pub fn bus(&self) -> &dyn fpga_regs::RegisterBus {
        &self.map
    }

    /// Physical address of byte 0.
    pub fn phys(&self) -> u64 {
        self.phys
    }

    /// Whether the mapping is cached (syncs are needed for correctness).
    pub fn cached(&self) -> bool {
        self.cached
    }

    /// Read words at byte offset `off` (no sync: the CPU owns the range).
    pub fn read_words(&self, off: usize, out: &mut [u32]) -> Result<(), BackendError> {
        self.map.read_words(off, out).map_err(BackendError::Window)
    }

    /// Read bytes at `off` (no sync: the CPU owns the range).
    pub fn read_bytes(&self, off: usize, out: &mut [u8]) -> Result<(), BackendError> {
        self.map.read_bytes(off, out).map_err(BackendError::Window)
    }

    /// Write bytes at `off`.
    pub fn write(&self, off: usize, bytes: &[u8]) -> Result<(), BackendError> {
        self.map
            .write_bytes(off, bytes)
            .map_err(BackendError::Window)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A non-coherent cache in miniature: what the "device" writes becomes visible in the
    /// mapping only at a `sync_for_cpu` covering it, and a device write into a range the CPU
    /// still owns is recorded as a violation. Every call is journaled.
    #[derive(Debug, Clone)]
    struct FakeCache(Arc<Mutex<State>>);

    #[derive(Debug)]
    struct State {
        journal: Vec<String>,
        device_owned: Vec<(usize, usize)>,
        staged: Vec<(usize, Vec<u8>)>,
        violations: Vec<String>,
        memory: MmioRegion,
    }

    fn decode(v: u64) -> (usize, usize, u64) {
        assert_eq!(v & 1, 1, "inline value without its valid bit: {v:#x}");
        ((v >> 32) as usize, (v & 0xFFFF_FFF0) as usize, (v >> 2) & 3)
    }

    impl CacheSync for FakeCache {
        fn sync(&self, to: SyncFor, value: u64) -> Result<(), SyncError> {
            let mut s = self.0.lock().unwrap();
            let (off, len, dir) = decode(value);
            s.journal
                .push(format!("{to:?} {off:#x}+{len:#x} dir {dir}"));
            match to {
                SyncFor::Device => s.device_owned.push((off, off + len)),
                SyncFor::Cpu => {
                    s.device_owned.retain(|&(a, b)| b <= off || a >= off + len);
                    let (visible, kept) = std::mem::take(&mut s.staged)
                        .into_iter()
                        .partition(|(a, d)| *a >= off && a + d.len() <= off + len);
                    s.staged = kept;
                    for (a, d) in visible {
                        s.memory.write_bytes(a, &d).unwrap();
                    }
                }
            }
            Ok(())
        }
    }

    impl FakeCache {
        fn device_writes(&self, off: usize, data: &[u8]) {
            let mut s = self.0.lock().unwrap();
            s.journal
                .push(format!("device writes {off:#x}+{:#x}", data.len()));
            let end = off + data.len();
            if !s.device_owned.iter().any(|&(a, b)| a <= off && end <= b) {
                s.violations.push(format!(
                    "{off:#x}+{:#x} written while CPU-owned",
                    data.len()
                ));
            }
            s.staged.push((off, data.to_vec()));
        }

        fn journal(&self) -> Vec<String> {
            self.0.lock().unwrap().journal.clone()
        }

        fn violations(&self) -> Vec<String> {
            self.0.lock().unwrap().violations.clone()
        }
    }

    fn cached_buffer(len: usize) -> (UdmaBuf, FakeCache, tempfile::NamedTempFile) {
        let file = tempfile::NamedTempFile::new().unwrap();
        file.as_file().set_len(len as u64).unwrap();
        let map = MmioRegion::open_with(file.path(), 0, len, Caching::Cached).unwrap();
        let memory = MmioRegion::open_with(file.path(), 0, len, Caching::Cached).unwrap();
        let fake = FakeCache(Arc::new(Mutex::new(State {
            journal: Vec::new(),
            device_owned: Vec::new(),
            staged: Vec::new(),
            violations: Vec::new(),
            memory,
        })));
        let buf = UdmaBuf::from_parts(map, 0x3000_0000, true, Box::new(fake.clone()));
        (buf, fake, file)
    }

    #[test]
    fn numbers_parse_like_udmabuf_prints_them() {
        assert_eq!(parse_number("0x30000000"), Some(0x3000_0000));
        assert_eq!(parse_number("33554432"), Some(32 << 20));
        assert_eq!(parse_number("zz"), None);
    }

    #[test]
    fn sync_value_packs_offset_size_and_direction() {
        let v = sync_value(0x5_9000, 360_960, Direction::FromDevice).unwrap();
        assert_eq!(v, 0x0005_9000_0005_8200 | 2 << 2 | 1);
        assert_eq!(v >> 32, 0x5_9000);
        assert_eq!(v & 0xFFFF_FFF0, 360_960);
        assert_eq!((v >> 2) & 3, 2);
        let to_dev = sync_value(0x1000, 4096, Direction::ToDevice).unwrap();
        assert_eq!(to_dev, 0x1000_u64 << 32 | 0x1000 | 1 << 2 | 1);
    }

    #[test]
    fn sync_sizes_round_up_to_16_bytes() {
        for (len, field) in [(1, 16), (5, 16), (16, 16), (17, 32), (4 * 37, 160)] {
            let v = sync_value(0, len, Direction::FromDevice).unwrap();
            assert_eq!(v & 0xFFFF_FFF0, field, "len {len}");
            // The size never spills into the direction and valid bits.
            assert_eq!(v & 0xF, 2 << 2 | 1, "len {len}");
        }
    }

    #[test]
    fn sync_ranges_outside_the_inline_fields_are_refused() {
        // Offsets above 4 GiB exist only where usize is 64-bit.
        if let Ok(big) = usize::try_from(1u64 << 32) {
            let e = sync_value(big, 16, Direction::FromDevice).unwrap_err();
            assert!(
                matches!(e, SyncError::Range { offset, .. } if offset == big),
                "{e}",
                e = crate::error::chain(&e)
            );
        }
        // Rounding up would overflow the 32-bit size field (and a 32-bit usize): no panic.
        assert!(sync_value(0, 0xFFFF_FFF1, Direction::FromDevice).is_err());
        assert!(sync_value(0, usize::MAX, Direction::FromDevice).is_err());
        assert!(sync_value(0xFFFF_FFFF, 0xFFFF_FFF0, Direction::ToDevice).is_ok());
    }

    #[test]
    fn a_dma_is_bracketed_by_sync_for_device_and_sync_for_cpu() {
        let (buf, fake, _file) = cached_buffer(64 << 10);
        let frame: Vec<u8> = (0..4096u32).map(|i| (i * 7 % 251) as u8).collect();
        let started = buf
            .device_write(0x2000, frame.len(), || {
                fake.device_writes(0x2000, &frame);
                true
            })
            .unwrap();
        assert!(started);
        let mut out = vec![0u8; frame.len()];
        buf.read_bytes_after_device(0x2000, &mut out).unwrap();
        assert_eq!(out, frame, "read before the sync for the CPU");
        assert_eq!(
            fake.journal(),
            [
                "Device 0x2000+0x1000 dir 2",
                "device writes 0x2000+0x1000",
                "Cpu 0x2000+0x1000 dir 2",
            ]
        );
        assert!(fake.violations().is_empty(), "{:?}", fake.violations());
    }

    #[test]
    fn the_fake_catches_a_missing_sync() {
        // The fake must be able to fail the protocol test: without the syncs the device's
        // data stays invisible and the write is flagged.
        let (buf, fake, _file) = cached_buffer(64 << 10);
        fake.device_writes(0x100, &[9; 64]);
        let mut out = [0u8; 64];
        buf.read_bytes(0x100, &mut out).unwrap();
        assert_eq!(out, [0; 64]);
        assert_eq!(fake.violations().len(), 1);
    }

    #[test]
    fn detection_words_are_read_after_sync_for_cpu() {
        let (buf, fake, _file) = cached_buffer(64 << 10);
        buf.give_to_device(0x8000, 0x4000, Direction::FromDevice)
            .unwrap();
        let words: Vec<u8> = [0x1234_5678u32, 0x9abc_def0, 0]
            .iter()
            .flat_map(|w| w.to_ne_bytes())
            .collect();
        fake.device_writes(0x8000, &words);
        let mut out = [0u32; 3];
        buf.read_words_after_device(0x8000, &mut out).unwrap();
        assert_eq!(out, [0x1234_5678, 0x9abc_def0, 0]);
        assert_eq!(fake.journal()[2], "Cpu 0x8000+0x10 dir 2");
        assert!(fake.violations().is_empty());
    }

    #[test]
    fn regular_files_sync_through_the_attribute_files() {
        // The twin's path: DEVROOT/mem answers ENOTTY, the value lands in the attribute file.
        let dir = tempfile::tempdir().unwrap();
        let mem = dir.path().join("mem");
        let file = File::create(&mem).unwrap();
        file.set_len(1 << 20).unwrap();
        std::fs::write(dir.path().join("phys_addr"), "0x40000\n").unwrap();
        std::fs::write(dir.path().join("size"), "65536\n").unwrap();
        let (phys, size) = attributes(dir.path()).unwrap();
        let how = UdmabufMap::PhysFile(mem);
        let buf = UdmaBuf::open(&how, dir.path(), phys, size as usize).unwrap();
        assert!(buf.cached());
        buf.give_to_device(0x1000, 360_960, Direction::FromDevice)
            .unwrap();
        let read = |n: &str| std::fs::read_to_string(dir.path().join(n)).unwrap();
        assert_eq!(read("sync_for_device"), "0x100000058209");
        // The probe at open.
        assert_eq!(read("sync_for_cpu"), "0x19");
    }

    #[test]
    fn a_cached_buffer_that_cannot_sync_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let mem = dir.path().join("mem");
        File::create(&mem).unwrap().set_len(1 << 20).unwrap();
        // No attribute files and no ioctls: stale cache lines would go unnoticed.
        let attrs = dir.path().join("missing");
        let e = UdmaBuf::open(&UdmabufMap::PhysFile(mem.clone()), &attrs, 0, 4096).unwrap_err();
        assert!(
            crate::error::chain(&e).contains("sync_for_cpu"),
            "{e}",
            e = crate::error::chain(&e)
        );
        assert!(
            crate::error::chain(&e).contains("udmabuf_access"),
            "{e}",
            e = crate::error::chain(&e)
        );
        // Uncached (the /dev/mem fallback) does not depend on syncs.
        UdmaBuf::open(&UdmabufMap::DevMem(mem), &attrs, 0, 4096).unwrap();
    }

    #[test]
    fn missing_attributes_name_the_file() {
        let e = attributes(Path::new("/nonexistent/udmabuf0")).unwrap_err();
        assert!(
            crate::error::chain(&e).contains("/nonexistent/udmabuf0/phys_addr"),
            "{e}",
            e = crate::error::chain(&e)
        );
    }
}
