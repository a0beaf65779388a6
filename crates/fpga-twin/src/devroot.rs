// SPDX-License-Identifier: MIT OR Apache-2.0
//! The twin's device root: the files the daemon's hardware backend opens instead of the board's
//! devices.
//!
//! - `mem`: a sparse file of 4 GiB whose offset is the physical address (like `/dev/mem`); the
//!   twin and the daemon both map windows of it (`fpga_regs::MmioRegion`), so plain loads and
//!   stores reach the other side through the shared page cache.
//! - `udmabuf0/`: text files mirroring u-dma-buf's sysfs attributes (`phys_addr`, `size`,
//!   `sync_mode`, `sync_offset`, `sync_size`, `sync_direction`, `sync_owner`, `sync_for_cpu`,
//!   `sync_for_device`, `dma_coherent`), formatted as u-dma-buf prints them.
//! - `uvdar-irq.sock`: the interrupt endpoint (see [`crate::irq`]).

use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

/// Size of `DEVROOT/mem`: the whole 32-bit physical address space.
pub const MEM_SIZE: u64 = 1 << 32;
/// Name of the physical-memory file.
pub const MEM_FILE: &str = "mem";
/// Name of the u-dma-buf attribute directory.
pub const UDMABUF_DIR: &str = "udmabuf0";
/// Name of the interrupt endpoint.
pub const IRQ_SOCKET: &str = "uvdar-irq.sock";

/// Errors of creating the device root.
#[derive(Debug, thiserror::Error)]
pub enum DevrootError {
    /// A file or directory of the device root could not be created.
    ///
    /// Check that the directory is writable and on a file system with sparse files (tmpfs,
    /// ext4, xfs, btrfs); `mem` takes 4 GiB of address space but only the pages written.
    #[error("cannot create {path}")]
    Create {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The u-dma-buf region does not fit below 4 GiB or is not page aligned.
    #[error("u-dma-buf region {phys:#x}+{size:#x} must be page aligned and below 4 GiB")]
    BadUdmabuf {
        /// Physical base.
        phys: u64,
        /// Size.
        size: u64,
    },
}

/// Paths of a created device root.
#[derive(Debug, Clone)]
pub struct Devroot {
    root: PathBuf,
}

impl Devroot {
    /// Create (or refresh) the device root in `root`: a zeroed sparse `mem`, the u-dma-buf
    /// attributes for `udmabuf_phys`/`udmabuf_size`, and no socket yet (a stale one is
    /// removed). Returns the open `mem` file.
    pub fn create(
        root: &Path,
        udmabuf_phys: u64,
        udmabuf_size: u64,
    ) -> Result<(Self, File), DevrootError> {
        let page = 4096;
        let fits = udmabuf_phys
            .checked_add(udmabuf_size)
            .is_some_and(|end| end <= MEM_SIZE);
        if !fits || udmabuf_phys % page != 0 || udmabuf_size % page != 0 || udmabuf_size == 0 {
            return Err(DevrootError::BadUdmabuf {
                phys: udmabuf_phys,
                size: udmabuf_size,
            });
        }
        let err = |path: &Path| {
            let path = path.to_owned();
            move |source| DevrootError::Create { path, source }
        };
        std::fs::create_dir_all(root).map_err(err(root))?;
        let dev = Self {
            root: root.to_owned(),
        };
        let mem = dev.mem_path();
        // Truncating to 0 first drops every page of a previous run: the twin starts from
        // reset like a freshly configured FPGA and an empty DDR.
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&mem)
            .map_err(err(&mem))?;
        file.set_len(MEM_SIZE).map_err(err(&mem))?;
        let dir = root.join(UDMABUF_DIR);
        std::fs::create_dir_all(&dir).map_err(err(&dir))?;
        let attrs = [
            ("phys_addr", format!("{udmabuf_phys:#x}\n")),
            ("size", format!("{udmabuf_size}\n")),
            ("sync_mode", "1\n".to_owned()),
            ("sync_offset", "0\n".to_owned()),
            ("sync_size", format!("{udmabuf_size}\n")),
            ("sync_direction", "0\n".to_owned()),
            ("sync_owner", "0\n".to_owned()),
            ("sync_for_cpu", "0\n".to_owned()),
            ("sync_for_device", "0\n".to_owned()),
            ("dma_coherent", "0\n".to_owned()),
        ];
        for (name, value) in attrs {
            let p = dir.join(name);
            std::fs::write(&p, value).map_err(err(&p))?;
        }
        let sock = dev.irq_socket_path();
        match std::fs::remove_file(&sock) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(err(&sock)(e)),
            _ => {}
        }
        Ok((dev, file))
    }

    /// A device root that only holds sockets (guest mode: the camera's I²C socket), created
    /// if missing; no `mem` and no u-dma-buf attributes.
    pub fn sockets_only(root: &Path) -> Result<Self, DevrootError> {
        std::fs::create_dir_all(root).map_err(|source| DevrootError::Create {
            path: root.to_owned(),
            source,
        })?;
        Ok(Self {
            root: root.to_owned(),
        })
    }

    /// The directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `DEVROOT/mem`.
    pub fn mem_path(&self) -> PathBuf {
        self.root.join(MEM_FILE)
    }

    /// `DEVROOT/udmabuf0`.
    pub fn udmabuf_dir(&self) -> PathBuf {
        self.root.join(UDMABUF_DIR)
    }

    /// `DEVROOT/uvdar-irq.sock`.
    pub fn irq_socket_path(&self) -> PathBuf {
        self.root.join(IRQ_SOCKET)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::MetadataExt;

    #[test]
    fn creates_a_sparse_mem_and_udmabuf_attributes() {
        let root = std::env::temp_dir().join(format!("twin-devroot-{}", std::process::id()));
        let (dev, _file) = Devroot::create(&root, 0x3000_0000, 32 << 20).unwrap();
        let meta = std::fs::metadata(dev.mem_path()).unwrap();
        assert_eq!(meta.len(), MEM_SIZE);
        assert!(
            meta.blocks() < 1024,
            "mem must be sparse, has {} blocks",
            meta.blocks()
        );
        let read = |n: &str| std::fs::read_to_string(dev.udmabuf_dir().join(n)).unwrap();
        assert_eq!(read("phys_addr"), "0x30000000\n");
        assert_eq!(read("size"), "33554432\n");
        std::fs::write(dev.irq_socket_path(), "stale").unwrap();
        Devroot::create(&root, 0x3000_0000, 32 << 20).unwrap();
        assert!(!dev.irq_socket_path().exists());
        assert!(matches!(
            Devroot::create(&root, 0xFFFF_F000, 0x2000),
            Err(DevrootError::BadUdmabuf { .. })
        ));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
