// SPDX-License-Identifier: MIT OR Apache-2.0
//! Memory-mapped windows of physical memory: the only `unsafe` code of the crate.
//!
//! [`MmioRegion`] maps `len` bytes at `phys_offset` of a file that is indexed by physical
//! address: `/dev/mem`, the kmod's char device, or the twin's sparse `DEVROOT/mem` file. The same
//! code therefore runs on the board and against the twin.
//!
//! Rules (after vm-memory): no reference to mapped memory is ever created; every access goes
//! through `read_volatile`/`write_volatile` on a raw pointer obtained from `memmap2::MmapRaw`
//! after a bounds and alignment check. Accesses are 32-bit aligned (bulk copies too), because
//! ARMv7 faults on unaligned accesses to Device / Strongly-ordered memory, which is how
//! `/dev/mem` with `O_SYNC` maps the bridges. Volatile accesses are not synchronisation: code
//! that hands a buffer to a DMA master must add its own barriers / cache maintenance.
#![allow(unsafe_code)]

use std::fs::{File, OpenOptions};
use std::io;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use memmap2::{MmapOptions, MmapRaw};

use crate::bus::{check_access, BusError, RegisterBus};

/// Errors of mapping a physical window.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The device or file does not exist.
    ///
    /// On the board: `/dev/mem` is missing only on kernels without `CONFIG_DEVMEM`; the kmod's
    /// node appears once `uvdar_irq.ko` is loaded and the DT overlay applied. With the twin: the
    /// devroot was not created yet (start `uvdar-hps twin --devroot DIR` first).
    #[error("{} does not exist", path.display())]
    NotFound {
        /// The path opened.
        path: PathBuf,
    },
    /// Opening for read and write was refused.
    ///
    /// `/dev/mem` needs root or `CAP_SYS_RAWIO`; the kmod's node needs a udev rule granting the
    /// daemon's group access (e.g. `MODE="0660", GROUP="uvdar"`).
    #[error("permission denied opening {} read-write (needs root/CAP_SYS_RAWIO or a udev rule)", path.display())]
    PermissionDenied {
        /// The path opened.
        path: PathBuf,
    },
    /// Another error while opening.
    #[error("cannot open {}", path.display())]
    Open {
        /// The path opened.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// The window is empty, not 4-byte aligned, or its end overflows.
    #[error("invalid window of {len:#x} bytes at {phys_offset:#x} (must be non-empty and 4-byte aligned)")]
    BadWindow {
        /// Physical offset requested.
        phys_offset: u64,
        /// Length requested.
        len: usize,
    },
    /// A regular file (the twin's memory file) is shorter than the window; touching the missing
    /// part would raise SIGBUS. The twin sizes its file to cover every window it serves.
    #[error("{} is {size:#x} bytes, too short for a window ending at {end:#x}", path.display())]
    FileTooShort {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: u64,
        /// End of the requested window.
        end: u64,
    },
    /// The fpga-bridge class reports the bridge behind the window as not enabled.
    ///
    /// The bitstream may not be loaded yet, or the bridge was left in reset: enable it with
    /// U-Boot's `bridge enable`, a DT overlay with `fpga-bridges`, or `bridge-enable = <1>` in the
    /// bridge node (platform.md §A.5). Touching the window now would hang the bus.
    #[error("fpga bridge {bridge} is {state} ({}); load the bitstream and enable the bridge", path.display())]
    BridgeDisabled {
        /// Bridge name (`lwhps2fpga`, `hps2fpga`).
        bridge: String,
        /// The state read.
        state: String,
        /// The sysfs attribute read.
        path: PathBuf,
    },
    /// `mmap` failed.
    ///
    /// With `/dev/mem`: a kernel with `CONFIG_STRICT_DEVMEM`/`CONFIG_IO_STRICT_DEVMEM` refuses
    /// ranges claimed by drivers; a disabled or unconfigured FPGA bridge does not fail here but
    /// hangs or returns garbage on access, which [`crate::Fpga::check_design`] detects.
    #[error("cannot map {len:#x} bytes at {phys_offset:#x} of {}", path.display())]
    Map {
        /// The path mapped.
        path: PathBuf,
        /// Physical offset requested.
        phys_offset: u64,
        /// Length requested.
        len: usize,
        /// The OS error.
        source: io::Error,
    },
}

/// How [`MmioRegion::open_with`] opens the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Caching {
    /// `O_SYNC`: uncached mapping of `/dev/mem` (required for registers); u-dma-buf then follows
    /// its `sync_mode`.
    Uncached,
    /// No `O_SYNC`: cached mapping (u-dma-buf buffers with explicit sync, the twin's file).
    Cached,
}

/// A mapped window of physical memory.
#[derive(Debug)]
pub struct MmioRegion {
    map: MmapRaw,
    path: PathBuf,
    phys_offset: u64,
}

impl MmioRegion {
    /// Map `len` bytes at `phys_offset` of `path`, uncached (`O_SYNC`), read-write.
    pub fn open(path: impl AsRef<Path>, phys_offset: u64, len: usize) -> Result<Self, MapError> {
        Self::open_with(path, phys_offset, len, Caching::Uncached)
    }

    /// Map `len` bytes at `phys_offset` of `path` with the given caching.
    pub fn open_with(
        path: impl AsRef<Path>,
        phys_offset: u64,
        len: usize,
        caching: Caching,
    ) -> Result<Self, MapError> {
        let path = path.as_ref().to_path_buf();
        let end = phys_offset.checked_add(len as u64);
        if len == 0 || len % 4 != 0 || phys_offset % 4 != 0 || end.is_none() {
            return Err(MapError::BadWindow { phys_offset, len });
        }
        let file = open_file(&path, caching)?;
        check_file_size(&file, &path, end.unwrap_or(u64::MAX))?;
        let map = MmapOptions::new()
            .offset(phys_offset)
            .len(len)
            .map_raw(&file)
            .map_err(|source| MapError::Map {
                path: path.clone(),
                phys_offset,
                len,
                source,
            })?;
        Ok(Self {
            map,
            path,
            phys_offset,
        })
    }

    /// The file this window maps.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Physical address of byte 0 of the window.
    pub fn phys_offset(&self) -> u64 {
        self.phys_offset
    }

    /// Copy 32-bit words starting at `offset` into `out` (volatile, aligned).
    pub fn read_words(&self, offset: usize, out: &mut [u32]) -> Result<(), BusError> {
        let base = self.word_ptr(offset, out.len())?;
        for (i, w) in out.iter_mut().enumerate() {
            // SAFETY: word_ptr checked that `out.len()` aligned words from `base` lie inside the
            // live mapping, so `base.add(i)` is in bounds and aligned; no reference is created.
            *w = unsafe { base.add(i).read_volatile() };
        }
        Ok(())
    }

    /// Copy `words` into the window starting at `offset` (volatile, aligned).
    pub fn write_words(&self, offset: usize, words: &[u32]) -> Result<(), BusError> {
        let base = self.word_ptr(offset, words.len())?;
        for (i, &w) in words.iter().enumerate() {
            // SAFETY: as in read_words: bounds and alignment checked by word_ptr.
            unsafe { base.add(i).write_volatile(w) };
        }
        Ok(())
    }

    /// Copy bytes from `offset` (4-aligned) into `out`, whose length must be a multiple of 4,
    /// using 32-bit accesses only (frames: 752 × 480 is a multiple of 4).
    pub fn read_bytes(&self, offset: usize, out: &mut [u8]) -> Result<(), BusError> {
        let base = self.word_ptr(offset, out.len().div_ceil(4))?;
        if out.len() % 4 != 0 {
            return Err(BusError::Misaligned {
                offset: offset + out.len(),
            });
        }
        for (i, chunk) in out.chunks_exact_mut(4).enumerate() {
            // SAFETY: bounds and alignment of len/4 words checked by word_ptr.
            let w = unsafe { base.add(i).read_volatile() };
            chunk.copy_from_slice(&w.to_ne_bytes());
        }
        Ok(())
    }

    /// Copy `bytes` (length a multiple of 4) into the window at `offset` (4-aligned).
    pub fn write_bytes(&self, offset: usize, bytes: &[u8]) -> Result<(), BusError> {
        let base = self.word_ptr(offset, bytes.len().div_ceil(4))?;
        if bytes.len() % 4 != 0 {
            return Err(BusError::Misaligned {
                offset: offset + bytes.len(),
            });
        }
        for (i, chunk) in bytes.chunks_exact(4).enumerate() {
            let w = u32::from_ne_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
            // SAFETY: bounds and alignment of len/4 words checked by word_ptr.
            unsafe { base.add(i).write_volatile(w) };
        }
        Ok(())
    }

    /// Pointer to word-aligned `offset` after checking that `words` words fit the window.
    fn word_ptr(&self, offset: usize, words: usize) -> Result<*mut u32, BusError> {
        let len = self.map.len();
        if offset % 4 != 0 {
            return Err(BusError::Misaligned { offset });
        }
        let fits = words
            .checked_mul(4)
            .and_then(|b| b.checked_add(offset))
            .is_some_and(|e| e <= len);
        if !fits {
            return Err(BusError::OutOfBounds { offset, len });
        }
        // The mapping starts at a page boundary plus `phys_offset % page`, which open() required
        // to be a multiple of 4, so the pointer is 4-aligned. `wrapping_add` keeps this safe
        // code; the offset is within the mapping by the check above.
        Ok(self.map.as_mut_ptr().wrapping_add(offset).cast::<u32>())
    }
}

impl RegisterBus for MmioRegion {
    fn len(&self) -> usize {
        self.map.len()
    }

    fn read32(&self, offset: usize) -> Result<u32, BusError> {
        check_access(offset, self.map.len())?;
        let p = self.word_ptr(offset, 1)?;
        // SAFETY: check_access/word_ptr proved offset..offset+4 is inside the mapping, which lives
        // as long as `self`, and 4-aligned; the access is volatile through a raw pointer, so no
        // reference to device memory exists.
        Ok(unsafe { p.read_volatile() })
    }

    fn write32(&self, offset: usize, value: u32) -> Result<(), BusError> {
        check_access(offset, self.map.len())?;
        let p = self.word_ptr(offset, 1)?;
        // SAFETY: as in read32.
        unsafe { p.write_volatile(value) };
        Ok(())
    }
}

fn open_file(path: &Path, caching: Caching) -> Result<File, MapError> {
    let mut opts = OpenOptions::new();
    opts.read(true).write(true);
    if caching == Caching::Uncached {
        opts.custom_flags(libc::O_SYNC);
    }
    opts.open(path).map_err(|source| match source.kind() {
        io::ErrorKind::NotFound => MapError::NotFound {
            path: path.to_path_buf(),
        },
        io::ErrorKind::PermissionDenied => MapError::PermissionDenied {
            path: path.to_path_buf(),
        },
        _ => MapError::Open {
            path: path.to_path_buf(),
            source,
        },
    })
}

fn check_file_size(file: &File, path: &Path, end: u64) -> Result<(), MapError> {
    // Device nodes report size 0; only regular files can be checked.
    let meta = file.metadata().map_err(|source| MapError::Open {
        path: path.into(),
        source,
    })?;
    if meta.is_file() && meta.len() < end {
        return Err(MapError::FileTooShort {
            path: path.into(),
            size: meta.len(),
            end,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sparse_file(size: u64) -> (tempdir::Dir, PathBuf) {
        let dir = tempdir::Dir::new();
        let path = dir.0.join("mem");
        File::create(&path).unwrap().set_len(size).unwrap();
        (dir, path)
    }

    /// A throwaway directory without an extra dependency.
    mod tempdir {
        use std::path::PathBuf;
        pub struct Dir(pub PathBuf);
        impl Dir {
            pub fn new() -> Self {
                use std::sync::atomic::{AtomicU32, Ordering};
                static N: AtomicU32 = AtomicU32::new(0);
                let n = N.fetch_add(1, Ordering::Relaxed);
                let p =
                    std::env::temp_dir().join(format!("fpga-regs-mmio-{}-{n}", std::process::id()));
                std::fs::create_dir_all(&p).unwrap();
                Dir(p)
            }
        }
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    #[test]
    fn window_at_a_high_physical_offset_reads_and_writes_the_file() {
        let lw = crate::map::LW_BRIDGE;
        let (_d, path) = sparse_file(lw.base + 0x1000);
        let r = MmioRegion::open(&path, lw.base, 0x1000).unwrap();
        r.write32(0x10, 0xDEAD_BEEF).unwrap();
        assert_eq!(r.read32(0x10).unwrap(), 0xDEAD_BEEF);
        // A second, independent mapping of the same physical address sees the write.
        let r2 = MmioRegion::open_with(&path, lw.base + 0x10, 4, Caching::Cached).unwrap();
        assert_eq!(r2.read32(0).unwrap(), 0xDEAD_BEEF);
        assert_eq!(r2.phys_offset(), lw.base + 0x10);
    }

    #[test]
    fn unaligned_page_offset_is_handled() {
        let (_d, path) = sparse_file(0x3000);
        let a = MmioRegion::open_with(&path, 0x1234, 8, Caching::Cached).unwrap();
        a.write32(4, 7).unwrap();
        let b = MmioRegion::open_with(&path, 0x1000, 0x1000, Caching::Cached).unwrap();
        assert_eq!(b.read32(0x238).unwrap(), 7);
    }

    #[test]
    fn accesses_outside_the_window_are_errors() {
        let (_d, path) = sparse_file(0x1000);
        let r = MmioRegion::open_with(&path, 0, 0x100, Caching::Cached).unwrap();
        assert_eq!(
            r.read32(0x100),
            Err(BusError::OutOfBounds {
                offset: 0x100,
                len: 0x100
            })
        );
        assert_eq!(r.write32(0x2, 0), Err(BusError::Misaligned { offset: 2 }));
        assert!(r.read32(usize::MAX - 3).is_err());
        let mut buf = [0u32; 65];
        assert!(r.read_words(0, &mut buf).is_err());
        let mut bytes = [0u8; 6];
        assert!(r.read_bytes(0, &mut bytes).is_err());
    }

    #[test]
    fn bulk_copies_roundtrip() {
        let (_d, path) = sparse_file(0x2000);
        let r = MmioRegion::open_with(&path, 0x1000, 0x1000, Caching::Cached).unwrap();
        let bytes: Vec<u8> = (0..=255u8).cycle().take(1024).collect();
        r.write_bytes(0x40, &bytes).unwrap();
        let mut back = vec![0u8; 1024];
        r.read_bytes(0x40, &mut back).unwrap();
        assert_eq!(back, bytes);
        r.write_words(0x800, &[1, 2, 3]).unwrap();
        let mut w = [0u32; 3];
        r.read_words(0x800, &mut w).unwrap();
        assert_eq!(w, [1, 2, 3]);
    }

    #[test]
    fn open_errors_explain_themselves() {
        let (d, path) = sparse_file(0x100);
        let missing = d.0.join("nope");
        let e = MmioRegion::open(&missing, 0, 4).unwrap_err();
        assert!(matches!(e, MapError::NotFound { .. }), "{e}");
        let e = MmioRegion::open(&path, 0x80, 0x100).unwrap_err();
        assert!(
            matches!(
                e,
                MapError::FileTooShort {
                    size: 0x100,
                    end: 0x180,
                    ..
                }
            ),
            "{e}"
        );
        let e = MmioRegion::open(&path, 2, 4).unwrap_err();
        assert!(matches!(e, MapError::BadWindow { .. }), "{e}");
        let e = MmioRegion::open(&path, 0, 0).unwrap_err();
        assert!(matches!(e, MapError::BadWindow { .. }), "{e}");
        let e = MmioRegion::open(&path, u64::MAX - 3, 8).unwrap_err();
        assert!(matches!(e, MapError::BadWindow { .. }), "{e}");
        assert!(e.to_string().starts_with("invalid window"));
    }
}
