// SPDX-License-Identifier: MIT OR Apache-2.0
//! Where the hardware backend finds its devices: the board's nodes or a twin devroot.

use std::path::{Path, PathBuf};

/// Where the backend finds its devices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DevicePaths {
    /// Interrupt endpoint: the char device, or the twin's socket.
    pub irq: PathBuf,
    /// Physical memory (registers, frame BRAM, and the u-dma-buf when `udmabuf_dev` is None).
    pub mem: PathBuf,
    /// u-dma-buf attribute directory (`phys_addr`, `size`, `sync_*`).
    pub udmabuf_attrs: PathBuf,
    /// The camera's I²C bus: the i2c-dev node, or the twin's socket.
    pub i2c: PathBuf,
    /// True on the twin (the name reported by `status`).
    pub twin: bool,
}

impl DevicePaths {
    /// The board's devices as configured.
    pub fn board(c: &crate::config::DeviceConfig) -> Self {
        Self {
            irq: c.irq.clone(),
            mem: c.mem.clone(),
            udmabuf_attrs: Path::new("/sys/class/u-dma-buf").join(&c.udmabuf),
            i2c: c.i2c.clone(),
            twin: false,
        }
    }

    /// A twin devroot's files.
    pub fn devroot(root: &Path) -> Self {
        Self {
            irq: root.join("uvdar-irq.sock"),
            mem: root.join("mem"),
            udmabuf_attrs: root.join("udmabuf0"),
            i2c: root.join("i2c-1.sock"),
            twin: true,
        }
    }
}
